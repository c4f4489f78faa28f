// The Pinocchio calls the loop makes, behind an interface that sees Eigen only (pimpl): the plant, the laws
// and the loop never parse Pinocchio's headers, and every algorithm is libpinocchio_default's own explicit
// instantiation (dynamics.cpp calls each with exactly the argument types it was instantiated for).
#pragma once

#include <Eigen/Core>

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace defic {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using Mat6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using CRef = Eigen::Ref<const Eigen::VectorXd>;

struct DynImpl;  // pinocchio::Model + Data + buffers typed as the instantiations want (dynamics.cpp)

// One pinocchio::Model (handed over as Pinocchio's binary archive of the reduced model) and its own Data.
// Data is scratch: nothing that a caller needs survives in it from one call to the next.
class Dyn {
 public:
  explicit Dyn(const std::string& binary_archive);
  Dyn(const Dyn& other);  // a deep copy: own Model and Data (one per thread)
  Dyn& operator=(const Dyn&) = delete;
  ~Dyn();

  int nq() const;
  int nv() const;
  int nframes() const;
  int njoints() const;
  std::string name() const;
  int frame_id(const std::string& name) const;  // -1 if absent
  bool vector_space() const { return nq() == nv(); }

  // computeJointJacobians(q), then getFrameJacobian(frame, LOCAL_WORLD_ALIGNED) into J (zeroed first) and
  // updateFramePlacement(frame): what defic_arm.simulator's _contact_state calls.
  void frame_state(const CRef& q, int frame);
  // computeFrameJacobian(q, frame, LOCAL_WORLD_ALIGNED), libpinocchio_default's own (frame_jacobian.cpp): what
  // the Python laws call. J(), R() and p() then hold the frame's Jacobian and placement.
  void frame_jacobian(const CRef& q, int frame);
  const Mat6x& J() const;
  const Mat3& R() const;  // the frame's rotation_frame_to_world after frame_state
  const Vec3& p() const;  // its position

  const Vec& gravity(const CRef& q);                           // computeGeneralizedGravity
  const Mat& crba(const CRef& q);                              // both triangles filled, as pin 4.1's binding
  const Mat& coriolis(const CRef& q, const CRef& v);           // computeCoriolisMatrix
  const Vec& aba(const CRef& q, const CRef& v, const CRef& tau);  // LOCAL convention, as pin.aba
  void integrate(const CRef& q, const CRef& v, Vec& out);      // q (+) v
  void difference(const CRef& q0, const CRef& q1, Vec& out);   // q1 (-) q0

  // Median microseconds per call of each Pinocchio call of a tick, timed here (n_batches batches of batch
  // calls each, on this object's Data).
  std::map<std::string, double> time_calls(const CRef& q, const CRef& v, const CRef& tau, int frame, int n_batches,
                                           int batch);

 private:
  std::unique_ptr<DynImpl> p_;
};

Vec3 log3(const Mat3& R);  // pinocchio::log3

}  // namespace defic
