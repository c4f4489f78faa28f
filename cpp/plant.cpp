// The plant: defic_arm/simulator.py's inner loop, defic_arm/contact.py's wrench, limits.py's stops and
// sensor.py's reading, in their order of operations.
#include "plant.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "ordered.hpp"

namespace defic {

namespace {
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return Vec3(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]);
}
inline Vec3 matvec3(const Mat3& R, const Vec3& x) {
  return Vec3(R(0, 0) * x[0] + R(0, 1) * x[1] + R(0, 2) * x[2], R(1, 0) * x[0] + R(1, 1) * x[1] + R(1, 2) * x[2],
              R(2, 0) * x[0] + R(2, 1) * x[1] + R(2, 2) * x[2]);
}
}  // namespace

Vec6 tool_gravity_wrench(double mass, const Vec3& com_sensor, const Mat3& R, const Vec3& gravity) {
  const Vec3 force = mass * gravity;
  Vec6 out;
  out.head<3>() = force;
  out.tail<3>() = cross(matvec3(R, com_sensor), force);
  return out;
}

Plant::Plant(const Dyn& model, const PlantSpec& spec) : dyn_(model), spec_(spec) {
  const int nq = dyn_.nq(), nv = dyn_.nv();
  q_ = Vec::Zero(nq);
  v_ = Vec::Zero(nv);
  qn_ = Vec::Zero(nq);
  tau_total_ = Vec::Zero(nv);
  work_ = Vec::Zero(nv);
  hv_ = Vec::Zero(nv);
  pdot_.setZero();
  normal_.setConstant(std::numeric_limits<double>::quiet_NaN());
  wrench_.setZero();
  meas_.setZero();
  const auto& d = spec_.disturbance;
  if (d.torque_mode == 1 && d.torque.size() != nv) throw std::invalid_argument("disturbance torque: size != nv");
  if (d.viscous_on && d.viscous.size() != nv) throw std::invalid_argument("viscous friction: size != nv");
  if (d.coulomb_on && d.coulomb.size() != nv) throw std::invalid_argument("coulomb friction: size != nv");
  if (spec_.substeps < 1) throw std::invalid_argument("substeps must be >= 1");
  reset_sensor();
}

void Plant::set_state(const CRef& q, const CRef& v) {
  if (q.size() != q_.size() || v.size() != v_.size()) throw std::invalid_argument("plant state: wrong size");
  q_ = q;
  v_ = v;
}

void Plant::reset_sensor() {
  line_.assign(std::size_t(spec_.sensor.delay_steps) + 1, Vec6::Zero());
  line_head_ = 0;
  line_filled_ = false;
  held_.setZero();
  filtered_.setZero();
  filtered_set_ = false;
  tick_ = 0;
  noise_.clear();
  noise_rows_ = noise_pos_ = 0;
}

void Plant::set_noise(const double* z, long rows) {
  noise_.assign(z, z + 6 * rows);
  noise_rows_ = rows;
  noise_pos_ = 0;
}

void Plant::set_disturbance_samples(long k0, const double* wrench6, const double* torque, long rows) {
  dist_k0_ = k0;
  dist_rows_ = rows;
  if (wrench6) {
    dist_w_.assign(wrench6, wrench6 + 6 * rows);
  } else {
    dist_w_.clear();
  }
  if (torque) {
    dist_tau_.assign(torque, torque + long(v_.size()) * rows);
  } else {
    dist_tau_.clear();
  }
}

// simulator.py's _contact_state and contact.py's CompliantContact.wrench
void Plant::contact_state() {
  dyn_.frame_state(q_, spec_.frame);
  const Mat6x& J = dyn_.J();
  const Eigen::Index nv = J.cols();
  for (int r = 0; r < 3; ++r) {
    double s = J(r, 0) * v_[0];
    for (Eigen::Index i = 1; i < nv; ++i) s += J(r, i) * v_[i];
    pdot_[r] = s;
  }
  has_wrench_ = false;
  const ContactSpec& c = spec_.contact;
  if (!c.present) return;
  double distance;
  Vec3 n;
  c.surface->query(dyn_.p(), distance, n);
  normal_ = n;
  const double depth = c.radius - distance;
  if (depth <= 0.0) return;
  const double nx = n[0], ny = n[1], nz = n[2];
  double vx = pdot_[0], vy = pdot_[1], vz = pdot_[2];
  double vn = nx * vx + ny * vy + nz * vz;
  const double fn = c.stiffness * depth - c.damping * vn;
  if (fn <= 0.0) return;
  double a = fn, b = 0.0;  // force = a n - b pdot
  if (c.friction > 0.0 && c.radius > 0.0) {  // the slip of the sphere's lowest point, pdot + omega x (-r n)
    Vec3 omega;
    for (int r = 0; r < 3; ++r) {
      double s = J(3 + r, 0) * v_[0];
      for (Eigen::Index i = 1; i < nv; ++i) s += J(3 + r, i) * v_[i];
      omega[r] = s;
    }
    const Vec3 rim = -c.radius * n;
    const Vec3 slip = pdot_ + cross(omega, rim);
    vx = slip[0];
    vy = slip[1];
    vz = slip[2];
    vn = nx * vx + ny * vy + nz * vz;
  }
  if (c.friction > 0.0) {
    const double t2 = vx * vx + vy * vy + vz * vz - vn * vn;
    b = c.friction * fn / std::sqrt((0.0 > t2 ? 0.0 : t2) + c.slip_velocity * c.slip_velocity);  // Python's max(t2, 0.0)
    a = fn + b * vn;
  }
  const Vec3 force(a * nx - b * vx, a * ny - b * vy, a * nz - b * vz);
  wrench_.head<3>() = force;
  if (c.radius > 0.0) {
    wrench_.tail<3>() = cross(-c.radius * n, force);
  } else {
    wrench_.tail<3>().setZero();
  }
  has_wrench_ = true;
}

// sensor.py's ForceSensor.measure (only called when the sensor is not ideal)
void Plant::measure() {
  const SensorModel& s = spec_.sensor;
  Vec6 felt = wrench_;
  Vec6 tool = Vec6::Zero();
  if (s.tool) tool = tool_gravity_wrench(s.tool_mass, s.tool_com, dyn_.R(), s.gravity);
  felt += tool;
  const std::size_t cap = line_.size();  // delay_steps + 1
  if (!line_filled_) {  // before the first tick the line held the tool's weight and no contact wrench
    for (std::size_t i = 0; i < cap; ++i) line_[i] = tool;
    line_head_ = 0;
    line_filled_ = true;
  }
  // deque: append(felt), then popleft(): with a ring of delay+1 slots the oldest is at head
  line_[(line_head_ + cap - 1) % cap] = felt;  // the slot after the newest of the `delay` held entries
  const Vec6 delayed = line_[line_head_];
  line_head_ = (line_head_ + 1) % long(cap);
  if (tick_ % s.hold_steps == 0) {
    if (noise_pos_ >= noise_rows_) throw std::runtime_error("sensor noise samples exhausted");
    const double* z = noise_.data() + 6 * noise_pos_;
    ++noise_pos_;
    for (int i = 0; i < 6; ++i) held_[i] = (delayed[i] + s.bias[i]) + s.std[i] * z[i];
  }
  ++tick_;
  if (!filtered_set_) {
    filtered_ = held_;
    filtered_set_ = true;
  } else {
    for (int i = 0; i < 6; ++i) filtered_[i] += s.alpha * (held_[i] - filtered_[i]);
  }
  if (s.compensate) {
    meas_ = filtered_ - tool_gravity_wrench(s.est_mass, s.est_com, dyn_.R(), s.gravity);
  } else {
    meas_ = filtered_;
  }
}

void Plant::observe() {
  contact_state();
  if (!has_wrench_) wrench_.setZero();
  if (spec_.sensor.ideal) {
    meas_ = wrench_;
  } else {
    measure();
  }
}

void Plant::advance(const Vec& tau, long k) {
  const PlantSpec& sp = spec_;
  const DisturbanceSpec& d = sp.disturbance;
  const double h = sp.physics_dt;
  const bool vector_space = dyn_.vector_space();
  const int nv = int(v_.size());
  for (int s = 0; s < sp.substeps; ++s) {
    if (s) contact_state();
    tau_total_ = tau;
    if (has_wrench_) {
      jt_times(dyn_.J(), wrench_, work_);
      tau_total_ += work_;
    }
    if (d.wrench_mode) {
      Vec6 w;
      if (d.wrench_mode == 1) {
        w = d.wrench;
      } else {
        const long row = (k - dist_k0_) * sp.substeps + s;
        if (row < 0 || row >= dist_rows_ || dist_w_.empty())
          throw std::runtime_error("disturbance wrench samples exhausted");
        w = Eigen::Map<const Vec6>(dist_w_.data() + 6 * row);
      }
      jt_times(dyn_.J(), w, work_);
      tau_total_ += work_;
    }
    if (d.torque_mode == 1) {
      tau_total_ += d.torque;
    } else if (d.torque_mode == 2) {
      const long row = (k - dist_k0_) * sp.substeps + s;
      if (row < 0 || row >= dist_rows_ || dist_tau_.empty())
        throw std::runtime_error("disturbance torque samples exhausted");
      tau_total_ += Eigen::Map<const Vec>(dist_tau_.data() + long(nv) * row, nv);
    }
    if (d.viscous_on) tau_total_ -= d.viscous.cwiseProduct(v_);
    if (d.coulomb_on) {
      for (int i = 0; i < nv; ++i) tau_total_[i] -= d.coulomb[i] * v_[i] / std::sqrt(v_[i] * v_[i] + d.slip2);
    }
    if (sp.stops.present) {  // limits.py's JointStops.torque: a stop pushes back and never pulls
      const StopsSpec& st = sp.stops;
      for (std::size_t j = 0; j < st.q_index.size(); ++j) {
        const double x = q_[st.q_index[j]];
        const double xd = v_[st.v_index[j]];
        double push = 0.0;
        if (x > st.upper[j]) {
          push = -st.stiffness[j] * (x - st.upper[j]) - st.damping[j] * xd;
          if (push > 0.0) push = 0.0;
        } else if (x < st.lower[j]) {
          push = -st.stiffness[j] * (x - st.lower[j]) - st.damping[j] * xd;
          if (push < 0.0) push = 0.0;
        } else {
          continue;
        }
        tau_total_[st.v_index[j]] += push;
      }
    }
    const Vec& a = dyn_.aba(q_, v_, tau_total_);
    for (int i = 0; i < nv; ++i) v_[i] += a[i] * h;
    if (vector_space) {
      for (int i = 0; i < nv; ++i) q_[i] += h * v_[i];
    } else {
      hv_ = h * v_;
      dyn_.integrate(q_, hv_, qn_);
      q_ = qn_;
    }
  }
}

}  // namespace defic
