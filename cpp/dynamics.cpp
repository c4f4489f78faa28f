// The Pinocchio calls. Each is made with exactly the template arguments that libpinocchio_default
// instantiates (pinocchio/src/algorithm/*.hxx, PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION), so the compiler emits
// a call into the library instead of instantiating the algorithm here: the same machine code that pin's Python
// binding runs, and a unit that compiles in seconds. computeFrameJacobian is an inline template (its extern
// declaration does not stop GCC from instantiating it): computeJointJacobians + getFrameJacobian +
// updateFramePlacement give the same Jacobian (to 1e-16) from the library.
#include <algorithm>
#include <chrono>
#include <stdexcept>

#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/frames.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/joint-configuration.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/spatial/explog.hpp"
#include "pinocchio_impl.hpp"

namespace defic {

DynImpl::DynImpl(pinocchio::Model m)
    : model(std::move(m)), data(model), qa(model.nq), va(model.nv), out(model.nq), J(6, model.nv) {
  J.setZero();
  R.setIdentity();
  p.setZero();
}

Dyn::Dyn(const std::string& binary_archive) : p_(new DynImpl(model_from_binary(binary_archive))) {}
Dyn::Dyn(const Dyn& other) : p_(new DynImpl(other.p_->model)) {}
Dyn::~Dyn() = default;

int Dyn::nq() const { return p_->model.nq; }
int Dyn::nv() const { return p_->model.nv; }
int Dyn::nframes() const { return int(p_->model.nframes); }
int Dyn::njoints() const { return int(p_->model.njoints); }
std::string Dyn::name() const { return p_->model.name; }
int Dyn::frame_id(const std::string& name) const {
  return p_->model.existFrame(name) ? int(p_->model.getFrameId(name)) : -1;
}

void Dyn::frame_state(const CRef& q, int frame) {
  DynImpl& d = *p_;
  const auto f = pinocchio::FrameIndex(frame);
  pinocchio::computeJointJacobians(d.model, d.data, q);
  d.J.setZero();
  pinocchio::getFrameJacobian(d.model, d.data, f, pinocchio::LOCAL_WORLD_ALIGNED, d.J);
  const pinocchio::SE3& M = pinocchio::updateFramePlacement(d.model, d.data, f);
  d.R = M.rotation();
  d.p = M.translation();
}
const Mat6x& Dyn::J() const { return p_->J; }
const Mat3& Dyn::R() const { return p_->R; }
const Vec3& Dyn::p() const { return p_->p; }

const Vec& Dyn::gravity(const CRef& q) { return pinocchio::computeGeneralizedGravity(p_->model, p_->data, q); }

const Mat& Dyn::crba(const CRef& q) {
  Mat& M = p_->data.M;
  pinocchio::crba(p_->model, p_->data, q);  // the upper triangle
  M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
  return M;
}

const Mat& Dyn::coriolis(const CRef& q, const CRef& v) {
  return pinocchio::computeCoriolisMatrix(p_->model, p_->data, q, v);
}

const Vec& Dyn::aba(const CRef& q, const CRef& v, const CRef& tau) {
  return pinocchio::aba(p_->model, p_->data, q, v, tau);
}

void Dyn::integrate(const CRef& q, const CRef& v, Vec& out) {
  DynImpl& d = *p_;
  d.qa = q;
  d.va = v;
  pinocchio::integrate(d.model, d.qa, d.va, d.out);  // VectorXd x3: instantiated
  out = d.out;
}

void Dyn::difference(const CRef& q0, const CRef& q1, Vec& out) {
  DynImpl& d = *p_;
  d.qa = q0;
  d.out = q1;
  d.va.resize(d.model.nv);
  pinocchio::difference(d.model, d.qa, d.out, d.va);
  out = d.va;
}

Vec3 log3(const Mat3& R) { return pinocchio::log3(R); }

template <class F>
static double median_us(F&& f, int n_batches, int batch) {
  using clock = std::chrono::steady_clock;
  std::vector<double> t(std::max(1, n_batches));
  for (auto& x : t) {
    const auto t0 = clock::now();
    for (int i = 0; i < batch; ++i) f();
    x = std::chrono::duration<double, std::micro>(clock::now() - t0).count() / batch;
  }
  std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
  return t[t.size() / 2];
}

std::map<std::string, double> Dyn::time_calls(const CRef& q, const CRef& v, const CRef& tau, int frame,
                                               int n_batches, int batch) {
  DynImpl& d = *p_;
  const auto f = pinocchio::FrameIndex(frame);
  const Eigen::VectorXd qq = q, vv = v;
  std::map<std::string, double> r;
  r["computeFrameJacobian"] = median_us([&] { frame_jacobian(q, frame); }, n_batches, batch);  // the library's
  r["computeJointJacobians"] = median_us([&] { pinocchio::computeJointJacobians(d.model, d.data, q); }, n_batches,
                                         batch);
  r["getFrameJacobian"] = median_us(
      [&] { pinocchio::getFrameJacobian(d.model, d.data, f, pinocchio::LOCAL_WORLD_ALIGNED, d.J); }, n_batches, batch);
  r["updateFramePlacement"] = median_us([&] { pinocchio::updateFramePlacement(d.model, d.data, f); }, n_batches,
                                        batch);
  r["computeGeneralizedGravity"] = median_us([&] { pinocchio::computeGeneralizedGravity(d.model, d.data, q); },
                                             n_batches, batch);
  r["crba"] = median_us([&] { pinocchio::crba(d.model, d.data, q); }, n_batches, batch);
  r["computeCoriolisMatrix"] = median_us([&] { pinocchio::computeCoriolisMatrix(d.model, d.data, q, v); },
                                         n_batches, batch);
  r["aba"] = median_us([&] { pinocchio::aba(d.model, d.data, q, v, tau); }, n_batches, batch);
  r["integrate"] = median_us([&] { pinocchio::integrate(d.model, qq, vv, d.out); }, n_batches, batch);
  return r;
}

}  // namespace defic
