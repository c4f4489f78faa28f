// Every shipped law of defic_arm.controllers in one class: fic and fic_ad (fic.py), defic and defic_aux
// (defic.py: momentum paper/exact, inertia full/diagonal, coriolis on/off), defic_ad in joint or task space
// (defic_ad.py), none (none.py), the motion task's target dynamics (motion.py) with the references laid out by
// defic_arm.targets.task (passed as arrays), the force profile (sampled at the control instants), the torque
// limit fixed when the law is built and back-calculation anti-windup (base.py).
//
// The law is also what a robot's 1 kHz loop calls: torque(q, v, wrench, period) reads nothing but its inputs
// and its own state (Pinocchio's Data is scratch), integrates over the measured period, and can subtract the
// tool's estimated weight from the wrench itself (the controller's side of the sensor).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <limits>
#include <string>
#include <vector>

#include "dynamics.hpp"
#include "surfaces.hpp"

namespace defic {

enum class LawKind { None = 0, FIC = 1, DEFIC = 2, DEFICAD = 3 };

struct MotionSpec {
  bool present = false;
  bool full = false;              // the motion task (else only the approach's damper along the normal)
  bool hold_orientation = false;
  int rows = 3;                   // 6 or 3
  Vec kp, kd;                     // (rows,)
  double max_acceleration = 0.0, max_angular_acceleration = 0.0;
  bool has_integral = false;
  Mat3 K_i = Mat3::Zero();
  double integral_limit = 1.0, leak = 1.0, integral_time = 0.0;
  double b_n = 0.0;
  bool use_posture = false;
  Vec K_N, D_N, q_posture;
  double threshold = 0.5;
  long dwell_ticks = 0;
  // the task's references (TaskReference): R rows, A alignment rows
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> position, velocity, angular_velocity, alignment_w;
  std::vector<Mat3> rotation, alignment;
};

struct LawSpec {
  LawKind kind = LawKind::None;
  int frame = 0;
  double dt = 1e-3;
  double K_I = 0.0;
  double gain = 0.0;  // the gain of the force integral (DEFIC: K_I, or K_I + 1/gamma^2)
  bool has_limit = false;
  Vec limit;
  bool anti_windup = false;
  // what the law regulates
  bool tau_des_const = false;  // a joint-torque target
  Vec tau_des_value;
  Vec6 f_des = Vec6::Zero();  // a fixed target's wrench (zeros for a torque target)
  bool has_profile = false;   // a surface task: f(t) along the normal of the law's surface model
  Vec profile;                // f(t_k) at k = 0, 1, ... (held past its end)
  SurfacePtr surface;
  // fic / fic_ad
  int kv_mode = 0;  // 0: none, 1: scalar, 2: matrix
  double kv_scalar = 0.0;
  Mat kv_matrix;
  // defic family
  bool exact = false, diagonal = false, use_h = false;
  // defic_ad
  bool ad_joint = true;
  Mat B;                         // (nv, nv) joint damping
  Eigen::Matrix<double, 6, 6> B_x = Eigen::Matrix<double, 6, 6>::Zero();  // task space
  Vec q0;                        // the reset configuration (joint-space damping's b_hat (x - x0))
  MotionSpec motion;
  // the controller's side of the sensor: the tool's estimated weight subtracted from the input wrench
  bool compensate_tool = false;
  double tool_mass = 0.0;
  Vec3 tool_com = Vec3::Zero(), gravity = Vec3(0.0, 0.0, -9.81);
  // the clock: ticks (simulation, period == dt) or the sum of the measured periods (a robot's loop)
  bool measured_clock = false;
};

struct LawState {  // the integrators and the clock, as the Python law keeps them
  Vec z_force, z_momentum, z_motion, z_damping;
  Vec3 z_path = Vec3::Zero();
  long k = 0;
  double t = 0.0;
  long touch = -1, path_start = -1;  // -1: has not happened
  Vec6 f_des = Vec6::Zero();
  Vec3 normal = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  long last_row = -1;
};

class Law {
 public:
  Law(const Dyn& model, const LawSpec& spec);  // copies the model: own Data
  Law(const Law& other);                       // own Data, same spec and state

  void torque(const Vec& q, const Vec& v, const Vec6& wrench, double period, Vec& tau);

  int nv() const { return nv_; }
  const LawSpec& spec() const { return spec_; }
  LawState& state() { return st_; }
  const LawState& state() const { return st_; }
  std::vector<std::string> state_names() const;  // the order of Controller.state_views()
  void write_states(double* out) const;          // each (nv,), in that order
  Vec3 reference_position() const;               // NaN without a motion task
  Dyn& dyn() { return dyn_; }

 private:
  long clock_index() const;
  void momentum(const Vec& q, const Vec& v, double period);  // s_ = M v - z_h; advances z_h
  bool motion_torque(const Vec& q, const Vec& v, const Mat6x& J, double period);  // T_
  void motion_wrench(long k, const Vec3& p, const Mat3& R, const Vec6& twist, const Vec3& n, double period);
  long row(long k) const;

  Dyn dyn_;
  LawSpec spec_;
  LawState st_;
  int nv_;
  // scratch, preallocated
  Vec g_, tau_des_, eps_, s_, T_, Bv_, work_, work2_, tau0_, diff_, Mdiag_;
  Mat M_, C_, X_, A_, Lam_, CC_;
  Vec accel_, out_;  // (rows,)
  Mat Jc_;
  Eigen::LLT<Mat> llt_;                  // M_hat = L L^T: X = M_hat^-1 J_c^T
  Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt6_;
  Eigen::LLT<Eigen::Matrix<double, 3, 3>> llt3_;
  Eigen::SelfAdjointEigenSolver<Mat> eig_;  // Lambda where J_c M^-1 J_c^T is near singular (np.linalg.pinv)
  void inertia_at_frame();                 // Lam_ = (J_c X)^+ (pinv, rcond 1e-8)
};

}  // namespace defic
