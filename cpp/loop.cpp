// The loop: simulator.py's Simulator.run between its set-up and its trajectory, in blocks of ticks.
#include "loop.hpp"

#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <thread>

namespace defic {

void CompiledSource::write_aims(double* f_des6, double* ref3) {
  const LawState& s = law_.state();
  for (int i = 0; i < 6; ++i) f_des6[i] = s.f_des[i];
  const Vec3 r = law_.reference_position();
  for (int i = 0; i < 3; ++i) ref3[i] = r[i];
}

RunResult run_block(Plant& plant, TickSource& source, const LogView& log, const LoopSpec& loop, long k0, long k1,
                    const Poll* poll, long poll_every) {
  const long nq = plant.nq(), nv = plant.nv();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const bool surface = plant.spec().contact.present;
  Vec tau = Vec::Zero(nv);
  RunResult result;
  for (long k = k0; k < k1; ++k) {
    if (poll && poll_every > 0 && k > k0 && (k - k0) % poll_every == 0 && !(*poll)(k)) {
      result.status = RUN_INTERRUPTED;
      result.k = k;
      return result;
    }
    // kinematics and contact at the sample; the row holds the state before this tick's torque
    plant.observe();
    double* row = log.rows + k * log.width;
    double* c = row;
    const Vec& q = plant.q();
    const Vec& v = plant.v();
    for (long i = 0; i < nq; ++i) *c++ = q[i];
    for (long i = 0; i < nv; ++i) *c++ = v[i];
    for (int i = 0; i < 6; ++i) *c++ = plant.wrench()[i];
    for (int i = 0; i < 6; ++i) *c++ = plant.measured()[i];
    for (int i = 0; i < 3; ++i) *c++ = plant.p()[i];
    for (int i = 0; i < 3; ++i) *c++ = plant.pdot()[i];
    source.write_states(row + log.col_states);
    source.tick(k, q, v, plant.measured(), loop.dt, tau);  // saturated by the law itself
    double* a = row + log.split;
    source.write_aims(a, a + 6);
    const Vec3& n = plant.normal();
    for (int i = 0; i < 3; ++i) a[9 + i] = surface ? n[i] : nan;
    const Mat3& R = plant.R();
    const Vec3& ax = loop.tool_axis;
    for (int i = 0; i < 3; ++i) a[12 + i] = R(i, 0) * ax[0] + R(i, 1) * ax[1] + R(i, 2) * ax[2];
    for (long i = 0; i < nv; ++i) log.tau[k * nv + i] = tau[i];
    if (k == loop.n_steps - 1) {
      result.status = RUN_FINISHED;
      result.k = k;
      return result;
    }
    plant.advance(tau, k);
    if (!(plant.speed2() < loop.max_speed2)) {  // also catches NaN
      result.status = RUN_DIVERGED;
      result.k = k;
      return result;
    }
  }
  result.status = RUN_BLOCK_DONE;
  result.k = k1;
  return result;
}

void run_jobs(std::vector<Job>& jobs, int threads) {
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t i = next++; i < jobs.size(); i = next++) {
      Job& j = jobs[i];
      try {
        CompiledSource src(*j.law);
        j.result = run_block(*j.plant, src, j.log, j.loop, 0, j.loop.n_steps, nullptr, 0);
      } catch (const std::exception& e) {
        j.result.status = RUN_ERROR;
        j.result.error = e.what();
      }
    }
  };
  const int n = threads < 1 ? 1 : threads;
  if (n == 1) {
    work();
    return;
  }
  std::vector<std::thread> pool;
  for (int t = 0; t < n; ++t) pool.emplace_back(work);
  for (auto& t : pool) t.join();
}

}  // namespace defic
