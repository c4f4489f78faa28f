// The laws: defic_arm/controllers/{base,fic,defic,defic_ad,none,motion}.py in their order of operations.
#include "laws.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "ordered.hpp"
#include "plant.hpp"  // tool_gravity_wrench

namespace defic {

namespace {

using SmallVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 6, 1>;  // rows <= 6, on the stack

// y = A x, each entry summed over the columns in order
template <class MA, class VX, class VY>
inline void mat_vec(const MA& A, const VX& x, VY& y) {
  const Eigen::Index m = A.rows(), n = A.cols();
  for (Eigen::Index i = 0; i < m; ++i) {
    double s = A(i, 0) * x[0];
    for (Eigen::Index j = 1; j < n; ++j) s += A(i, j) * x[j];
    y[i] = s;
  }
}

// y = A^T x
template <class MA, class VX, class VY>
inline void mat_t_vec(const MA& A, const VX& x, VY& y) {
  const Eigen::Index m = A.rows(), n = A.cols();
  for (Eigen::Index j = 0; j < n; ++j) {
    double s = A(0, j) * x[0];
    for (Eigen::Index i = 1; i < m; ++i) s += A(i, j) * x[i];
    y[j] = s;
  }
}

// motion.py's _saturate: scale a[start:start+3] down to a norm of at most bound
inline void saturate(Vec& a, int start, double bound) {
  if (bound <= 0.0) return;
  const double size = std::sqrt(a[start] * a[start] + a[start + 1] * a[start + 1] + a[start + 2] * a[start + 2]);
  if (size > bound) {
    const double f = bound / size;
    for (int i = 0; i < 3; ++i) a[start + i] *= f;
  }
}

}  // namespace

Law::Law(const Dyn& model, const LawSpec& spec) : dyn_(model), spec_(spec) {
  nv_ = dyn_.nv();
  const int nv = nv_;
  auto zeros = [nv]() { return Vec::Zero(nv); };
  g_ = zeros();
  tau_des_ = zeros();
  eps_ = zeros();
  s_ = zeros();
  T_ = zeros();
  Bv_ = zeros();
  work_ = zeros();
  work2_ = zeros();
  tau0_ = zeros();
  diff_ = zeros();
  Mdiag_ = zeros();
  M_ = Mat::Zero(nv, nv);
  C_ = Mat::Zero(nv, nv);
  CC_ = Mat::Zero(nv, nv);
  const int rows = spec_.motion.present ? spec_.motion.rows : 3;
  X_ = Mat::Zero(nv, rows);
  A_ = Mat::Zero(rows, rows);
  Lam_ = Mat::Zero(rows, rows);
  Jc_ = Mat::Zero(rows, nv);
  accel_ = Vec::Zero(rows);
  out_ = Vec::Zero(rows);
  llt_ = Eigen::LLT<Mat>(nv);
  eig_ = Eigen::SelfAdjointEigenSolver<Mat>(rows);
  st_.z_force = zeros();
  st_.z_momentum = zeros();
  st_.z_motion = zeros();
  st_.z_damping = zeros();
  st_.f_des = spec_.f_des;
  if (spec_.has_limit && spec_.limit.size() != nv) throw std::invalid_argument("torque limit: size != nv");
  if (spec_.tau_des_const && spec_.tau_des_value.size() != nv) throw std::invalid_argument("tau_des: size != nv");
  if (spec_.has_profile && (!spec_.surface || spec_.profile.size() == 0))
    throw std::invalid_argument("a surface task needs the law's surface and its force profile");
  if (spec_.kind == LawKind::DEFICAD && spec_.ad_joint && (spec_.B.rows() != nv || spec_.B.cols() != nv))
    throw std::invalid_argument("joint damping B: shape != (nv, nv)");
  if (spec_.kind == LawKind::DEFICAD && spec_.ad_joint && spec_.q0.size() != dyn_.nq())
    throw std::invalid_argument("q0: size != nq");
  if (spec_.kv_mode == 2 && (spec_.kv_matrix.rows() != nv || spec_.kv_matrix.cols() != nv))
    throw std::invalid_argument("K_V: shape != (nv, nv)");
  const MotionSpec& m = spec_.motion;
  if (m.present) {
    if (m.rows != 3 && m.rows != 6) throw std::invalid_argument("motion rows must be 3 or 6");
    if (m.kp.size() != m.rows || m.kd.size() != m.rows) throw std::invalid_argument("motion gains: size != rows");
    if (m.position.rows() < 1 || m.velocity.rows() != m.position.rows() ||
        long(m.rotation.size()) != m.position.rows() || m.angular_velocity.rows() != m.position.rows())
      throw std::invalid_argument("motion references: inconsistent rows");
    if (long(m.alignment.size()) != m.alignment_w.rows()) throw std::invalid_argument("alignment: inconsistent");
    if (m.use_posture && (m.K_N.size() != nv || m.D_N.size() != nv || m.q_posture.size() != dyn_.nq()))
      throw std::invalid_argument("posture: wrong sizes");
    if (!spec_.has_profile) throw std::invalid_argument("a motion task needs a surface task");
  }
}

Law::Law(const Law& o) : Law(o.dyn_, o.spec_) { st_ = o.st_; }

std::vector<std::string> Law::state_names() const {
  switch (spec_.kind) {
    case LawKind::None:
    case LawKind::FIC:
      return {"z_force"};
    case LawKind::DEFIC:
      if (spec_.motion.present) return {"z_force", "z_momentum", "z_motion"};
      return {"z_force", "z_momentum"};
    case LawKind::DEFICAD:
      if (spec_.motion.present) return {"z_force", "z_momentum", "z_motion", "z_damping"};
      return {"z_force", "z_momentum", "z_damping"};
  }
  return {};
}

void Law::write_states(double* out) const {
  const int nv = nv_;
  auto put = [&](const Vec& x) {
    std::copy(x.data(), x.data() + nv, out);
    out += nv;
  };
  put(st_.z_force);
  if (spec_.kind == LawKind::DEFIC || spec_.kind == LawKind::DEFICAD) {
    put(st_.z_momentum);
    if (spec_.motion.present) put(st_.z_motion);
    if (spec_.kind == LawKind::DEFICAD) put(st_.z_damping);
  }
}

Vec3 Law::reference_position() const {
  if (!spec_.motion.present || st_.last_row < 0) return Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  return spec_.motion.position.row(st_.last_row).transpose();
}

long Law::clock_index() const {
  if (!spec_.measured_clock) return st_.k;
  return std::lround(st_.t / spec_.dt);
}

// MotionImpedance.row
long Law::row(long k) const {
  if (st_.path_start < 0 || k < st_.path_start) return 0;
  return std::min(1 + k - st_.path_start, long(spec_.motion.position.rows()) - 1);
}

// DEFIC._momentum: M_hat(q) v - int(h), then int(h) advanced by the period
void Law::momentum(const Vec& q, const Vec& v, double period) {
  M_ = dyn_.crba(q);
  const int nv = nv_;
  if (spec_.diagonal) {
    for (int i = 0; i < nv; ++i) s_[i] = M_(i, i) * v[i];
  } else {
    mat_vec(M_, v, s_);
  }
  s_ -= st_.z_momentum;
  if (!spec_.use_h) return;
  C_ = dyn_.coriolis(q, v);
  Vec& z = st_.z_momentum;
  if (spec_.diagonal) {  // the diagonal model's own Mdot: diag(C + C^T) = 2 diag(C)
    for (int i = 0; i < nv; ++i) z[i] += C_(i, i) * (period * v[i]);
  } else if (spec_.exact) {  // dt C^T v
    for (int i = 0; i < nv; ++i) work_[i] = period * v[i];
    mat_t_vec(C_, work_, work2_);
    z += work2_;
  } else {  // dt/2 Mdot v = (C + C^T) (dt/2 v)
    const double half = 0.5 * period;
    CC_ = C_ + C_.transpose();
    for (int i = 0; i < nv; ++i) work_[i] = half * v[i];
    mat_vec(CC_, work_, work2_);
    z += work2_;
  }
}

// MotionImpedance.wrench into out_
void Law::motion_wrench(long k, const Vec3& p, const Mat3& R, const Vec6& twist, const Vec3& n, double period) {
  const MotionSpec& m = spec_.motion;
  const int rows = m.rows;
  const long i = row(k);
  st_.last_row = i;
  const Vec3 v = twist.head<3>();
  SmallVec error(rows), rate(rows);
  const Vec3 e = m.position.row(i).transpose() - p;
  const double en = dot3(e, n);
  const Vec3 ev = m.velocity.row(i).transpose() - v;
  const double evn = dot3(ev, n);
  for (int j = 0; j < 3; ++j) {
    error[j] = e[j] - en * n[j];
    rate[j] = ev[j] - evn * n[j];
  }
  if (m.hold_orientation) {
    Vec3 w;
    Vec3 wd;
    if (k < long(m.alignment.size())) {
      const Mat3 Re = m.alignment[std::size_t(k)] * R.transpose();
      w = log3(Re);
      wd = m.alignment_w.row(k).transpose();
    } else {
      const Mat3 Re = m.rotation[std::size_t(i)] * R.transpose();
      w = log3(Re);
      wd = m.angular_velocity.row(i).transpose();
    }
    for (int j = 0; j < 3; ++j) {
      error[3 + j] = w[j];
      rate[3 + j] = wd[j] - twist[3 + j];
    }
  }
  const double vn = dot3(v, n);
  if (!m.full) {  // no motion task: only the approach's damper along the normal
    out_.setZero();
    const double f = -m.b_n * vn;
    for (int j = 0; j < 3; ++j) out_[j] = f * n[j];
    return;
  }
  for (int j = 0; j < rows; ++j) {
    accel_[j] = m.kp[j] * error[j];
    accel_[j] += m.kd[j] * rate[j];
  }
  saturate(accel_, 0, m.max_acceleration);
  if (rows == 6) saturate(accel_, 3, m.max_angular_acceleration);
  mat_vec(Lam_, accel_, out_);
  if (m.has_integral) {
    Vec3& z = st_.z_path;
    for (int j = 0; j < 3; ++j) z[j] += period * error[j];
    if (i == 0 || i == long(m.position.rows()) - 1) {  // the reference holds: the integral leaks
      const double leak = period == spec_.dt ? m.leak : std::exp(-period / m.integral_time);
      z *= leak;
    }
    Vec3 pull;
    mat_vec(m.K_i, z, pull);
    const double size = std::sqrt(dot3(pull, pull));
    if (size > m.integral_limit) {  // anti-windup: the pull is bounded by the normal force
      const double f = m.integral_limit / size;
      z *= f;
      pull *= f;
    }
    const double pn = dot3(pull, n);
    for (int j = 0; j < 3; ++j) pull[j] -= pn * n[j];
    for (int j = 0; j < 3; ++j) out_[j] += pull[j];
  }
  if (m.b_n != 0.0) {
    const double f = m.b_n * vn;
    for (int j = 0; j < 3; ++j) out_[j] -= f * n[j];
  }
}

// np.linalg.pinv(A, rcond=1e-8, hermitian=True) of A = J_c M^-1 J_c^T. Where A is well conditioned (its condition
// number below 1e6, far from pinv's cut at 1e-8) the pseudo-inverse is the inverse, from the Cholesky factor; else as numpy computes it: the eigenvalues (lower triangle), |lambda| sorted
// descending, those below 1e-8 of the largest dropped: Lam = sum_i u_i u_i^T / lambda_i.
void Law::inertia_at_frame() {
  const int rows = int(A_.rows());
  // |A|_F |A^-1|_F bounds the condition number from above: below 1e6 no eigenvalue is near pinv's cut
  if (rows == 6) {
    llt6_.compute(A_);
    if (llt6_.info() == Eigen::Success) {
      Lam_ = llt6_.solve(Eigen::Matrix<double, 6, 6>::Identity());
      if (A_.norm() * Lam_.norm() < 1e6) return;
    }
  } else if (rows == 3) {
    llt3_.compute(A_);
    if (llt3_.info() == Eigen::Success) {
      Lam_ = llt3_.solve(Eigen::Matrix3d::Identity());
      if (A_.norm() * Lam_.norm() < 1e6) return;
    }
  }
  eig_.compute(A_);
  const Vec& lam = eig_.eigenvalues();
  const Mat& U = eig_.eigenvectors();
  int order[6];
  std::iota(order, order + rows, 0);
  std::stable_sort(order, order + rows, [&](int a, int b) { return std::abs(lam[a]) > std::abs(lam[b]); });
  const double cutoff = 1e-8 * std::abs(lam[order[0]]);
  double inv[6], sgn[6];
  for (int r = 0; r < rows; ++r) {
    const double s = std::abs(lam[order[r]]);
    sgn[r] = std::copysign(1.0, lam[order[r]]);
    inv[r] = s > cutoff ? 1.0 / s : 0.0;
  }
  for (int a = 0; a < rows; ++a) {
    for (int b = 0; b < rows; ++b) {
      double acc = (U(a, order[0]) * sgn[0]) * (inv[0] * U(b, order[0]));
      for (int r = 1; r < rows; ++r) acc += (U(a, order[r]) * sgn[r]) * (inv[r] * U(b, order[r]));
      Lam_(a, b) = acc;
    }
  }
}

// DEFIC._motion_torque: -(J_c^T F + N^T tau_0) into T_
bool Law::motion_torque(const Vec& q, const Vec& v, const Mat6x& J, double period) {
  const MotionSpec& m = spec_.motion;
  if (!m.present) return false;
  const int rows = m.rows, nv = nv_;
  Jc_ = J.topRows(rows);
  if (spec_.diagonal) {  // solve(diag(diag(M)), J_c^T): an exact division
    for (int r = 0; r < rows; ++r)
      for (int i = 0; i < nv; ++i) X_(i, r) = Jc_(r, i) / M_(i, i);
  } else {  // M_hat is symmetric positive definite: Cholesky (numpy's solve factors it by LU: same to rounding)
    llt_.compute(M_);
    X_ = Jc_.transpose();
    llt_.solveInPlace(X_);
  }
  A_.noalias() = Jc_ * X_;
  inertia_at_frame();
  Vec6 twist;
  mat_vec(J, v, twist);
  motion_wrench(clock_index(), dyn_.p(), dyn_.R(), twist, st_.normal, period);
  mat_t_vec(Jc_, out_, T_);
  if (m.use_posture) {  // MotionImpedance.null_torque: tau0 - J_c^T (Lam (X^T tau0))
    dyn_.difference(q, m.q_posture, diff_);
    for (int i = 0; i < nv; ++i) tau0_[i] = m.K_N[i] * diff_[i] - m.D_N[i] * v[i];
    SmallVec xt(rows), lx(rows);
    mat_t_vec(X_, tau0_, xt);
    mat_vec(Lam_, xt, lx);
    mat_t_vec(Jc_, lx, work_);
    for (int i = 0; i < nv; ++i) T_[i] += tau0_[i] - work_[i];
  }
  T_ *= -1.0;
  return true;
}

void Law::torque(const Vec& q, const Vec& v, const Vec6& wrench, double period, Vec& tau) {
  const LawSpec& sp = spec_;
  const int nv = nv_;
  dyn_.frame_jacobian(q, sp.frame);
  const Mat6x& J = dyn_.J();
  Vec6 meas = wrench;
  if (sp.compensate_tool) meas -= tool_gravity_wrench(sp.tool_mass, sp.tool_com, dyn_.R(), sp.gravity);
  g_ = dyn_.gravity(q);
  const long k = clock_index();
  if (sp.tau_des_const) {
    tau_des_ = sp.tau_des_value;
    jt_times(J, meas, work_);
    eps_ = tau_des_ - work_;
  } else {
    if (sp.has_profile) {  // Controller._desired_wrench: f_des = f(t_k) n under the tool
      double d;
      Vec3 n;
      sp.surface->query(dyn_.p(), d, n);
      const double f = sp.profile[std::min<long>(k, long(sp.profile.size()) - 1)];
      st_.normal = n;
      for (int j = 0; j < 3; ++j) st_.f_des[j] = f * n[j];
      const double fm = meas[0] * n[0] + meas[1] * n[1] + meas[2] * n[2];
      if (sp.motion.present && st_.touch < 0 && fm >= sp.motion.threshold * f && sp.motion.threshold * f > 0.0) {
        st_.touch = k;  // MotionImpedance.update_clock: the path's clock starts at the touch
        st_.path_start = k + sp.motion.dwell_ticks;
      }
    }
    jt_times(J, st_.f_des, tau_des_);
    const Vec6 df = st_.f_des - meas;
    jt_times(J, df, eps_);
  }
  // tau_ref into s_
  switch (sp.kind) {
    case LawKind::None:  // tau_ref = g_hat: tau = 0
      s_ = g_;
      break;
    case LawKind::FIC:
      for (int i = 0; i < nv; ++i) s_[i] = tau_des_[i] + sp.K_I * st_.z_force[i];
      if (sp.kv_mode == 1 && sp.kv_scalar != 0.0) {
        for (int i = 0; i < nv; ++i) s_[i] += sp.kv_scalar * v[i];
      } else if (sp.kv_mode == 2) {
        mat_vec(sp.kv_matrix, v, work_);
        s_ += work_;
      }
      break;
    case LawKind::DEFIC: {
      momentum(q, v, period);
      s_ += st_.z_force;
      const bool T = motion_torque(q, v, J, period);
      if (T) {
        s_ += st_.z_motion;
        for (int i = 0; i < nv; ++i) st_.z_motion[i] += period * T_[i];
      }
      s_ *= sp.gain;
      s_ += tau_des_;
      if (T) s_ += T_;
      break;
    }
    case LawKind::DEFICAD: {
      momentum(q, v, period);
      if (sp.ad_joint) {
        mat_vec(sp.B, v, Bv_);
        dyn_.difference(sp.q0, q, diff_);
        mat_vec(sp.B, diff_, st_.z_damping);  // (12)'s b_hat (x - x0)
        s_ += st_.z_damping;
      } else {
        Vec6 Jv, BJv;
        mat_vec(J, v, Jv);
        mat_vec(sp.B_x, Jv, BJv);
        jt_times(J, BJv, Bv_);
        s_ += st_.z_damping;
        for (int i = 0; i < nv; ++i) st_.z_damping[i] += period * Bv_[i];
      }
      const bool T = motion_torque(q, v, J, period);
      s_ += st_.z_force;
      if (T) {
        s_ += st_.z_motion;
        for (int i = 0; i < nv; ++i) st_.z_motion[i] += period * T_[i];
      }
      s_ *= sp.gain;
      s_ += tau_des_;
      s_ += Bv_;
      if (T) s_ += T_;
      break;
    }
  }
  eps_ *= period;
  st_.z_force += eps_;
  st_.k += 1;
  st_.t += period;
  tau = g_ - s_;
  if (sp.has_limit) {
    for (int i = 0; i < nv; ++i) {
      const double lim = sp.limit[i];
      const double applied = tau[i] < -lim ? -lim : (tau[i] > lim ? lim : tau[i]);
      if (sp.anti_windup && sp.gain > 0.0) st_.z_force[i] += (tau[i] - applied) / sp.gain;
      tau[i] = applied;
    }
  }
}

}  // namespace defic
