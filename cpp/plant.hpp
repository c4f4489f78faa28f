// The simulated plant of defic_arm.simulator, step for step: compliant contact on a surface
// (defic_arm/contact.py), the joint stops (limits.py), joint friction and unmeasured disturbances
// (simulator.py's Disturbance), the force/torque sensor (sensor.py), forward dynamics (ABA) and semi-implicit
// Euler on the configuration manifold (pin.integrate where nq != nv).
//
// What Python draws or calls (the sensor's noise from its numpy Generator, disturbances given as callables)
// arrives as samples: noise rows in the order the sensor draws them, disturbances at the physics substep times.
#pragma once

#include <vector>

#include "dynamics.hpp"
#include "surfaces.hpp"

namespace defic {

struct ContactSpec {
  bool present = false;
  SurfacePtr surface;
  double stiffness = 0.0, damping = 0.0, friction = 0.0, radius = 0.0, slip_velocity = 1e-3;
};

struct StopsSpec {
  bool present = false;
  std::vector<int> q_index, v_index;
  Vec lower, upper, stiffness, damping;
};

struct SensorModel {  // sensor.py's ForceSensor, with the numbers it needs precomputed there
  bool ideal = true;
  Vec6 std = Vec6::Zero(), bias = Vec6::Zero();
  double alpha = 1.0;  // the filter's 1 - exp(-2 pi f_c dt); 1: no filter
  int delay_steps = 0, hold_steps = 1;
  bool tool = false;  // a tool weighs on the sensor
  double tool_mass = 0.0;
  Vec3 tool_com = Vec3::Zero(), gravity = Vec3(0.0, 0.0, -9.81);
  bool compensate = false;  // the reading has the estimated weight subtracted
  double est_mass = 0.0;
  Vec3 est_com = Vec3::Zero();
};

struct DisturbanceSpec {
  // 0: none, 1: constant, 2: samples (one row per physics substep, from the block's first tick)
  int wrench_mode = 0, torque_mode = 0;
  Vec6 wrench = Vec6::Zero();
  Vec torque;
  bool viscous_on = false, coulomb_on = false;
  Vec viscous, coulomb;
  double slip2 = 0.0025;  // slip_velocity ** 2
};

struct PlantSpec {
  int frame = 0;
  double physics_dt = 1e-4;
  int substeps = 1;
  ContactSpec contact;
  StopsSpec stops;
  SensorModel sensor;
  DisturbanceSpec disturbance;
};

// The tool's weight as the sensor reads it (sensor.py's tool_gravity_wrench).
Vec6 tool_gravity_wrench(double mass, const Vec3& com_sensor, const Mat3& R, const Vec3& gravity);

class Plant {
 public:
  Plant(const Dyn& model, const PlantSpec& spec);  // copies the model: own Data

  void set_state(const CRef& q, const CRef& v);
  const Vec& q() const { return q_; }
  const Vec& v() const { return v_; }
  Dyn& dyn() { return dyn_; }
  int nq() const { return int(q_.size()); }
  int nv() const { return int(v_.size()); }
  const PlantSpec& spec() const { return spec_; }

  // The tick's sample: kinematics, the contact wrench, the sensor's reading (advances the sensor).
  void observe();
  // The control period under a held torque: `substeps` physics steps. `k` is the tick's index (for samples).
  void advance(const Vec& tau, long k);
  double speed2() const { return v_.squaredNorm(); }

  // what observe() found
  const Mat6x& J() const { return dyn_.J(); }
  const Vec3& p() const { return dyn_.p(); }
  const Mat3& R() const { return dyn_.R(); }
  const Vec3& pdot() const { return pdot_; }
  const Vec6& wrench() const { return wrench_; }  // zeros while apart
  bool touching() const { return has_wrench_; }
  const Vec3& normal() const { return normal_; }  // NaN without a surface
  const Vec6& measured() const { return meas_; }

  // Samples for the next ticks (copied): noise rows (n_draws, 6) in draw order; disturbance rows (one per
  // physics substep from tick k0 on; either pointer may be null).
  void set_noise(const double* z, long rows);
  void set_disturbance_samples(long k0, const double* wrench6, const double* torque, long rows);
  void reset_sensor();

 private:
  void contact_state();  // kinematics and the contact wrench at (q, v)
  void measure();

  Dyn dyn_;
  PlantSpec spec_;
  Vec q_, v_, qn_, tau_total_, work_, hv_;
  Vec3 pdot_, normal_;
  Vec6 wrench_, meas_;
  bool has_wrench_ = false;
  // sensor state
  std::vector<Vec6> line_;  // ring buffer of delay_steps + 1
  long line_head_ = 0;
  bool line_filled_ = false;
  Vec6 held_, filtered_;
  bool filtered_set_ = false;
  long tick_ = 0;
  std::vector<double> noise_;  // copies of the samples: the caller's arrays need not outlive the call
  long noise_rows_ = 0, noise_pos_ = 0;
  long dist_k0_ = 0, dist_rows_ = 0;
  std::vector<double> dist_w_, dist_tau_;
};

}  // namespace defic
