// The closed loop of defic_arm.simulator.Simulator.run, tick for tick, logging into the caller's preallocated
// arrays with the layout of simulator.py's _Log: a row holds q, v, f_ext, f_meas, ee_pos, ee_vel and the law's
// states before the tick, then (from column `split`) f_des, ref_pos (what the law aimed at), the surface's
// normal under the tool and the tool's axis in world axes; `tau` holds the applied torque.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "laws.hpp"
#include "plant.hpp"

namespace defic {

struct LogView {
  double* rows = nullptr;  // (n, width), C order
  long width = 0;
  long n = 0;
  double* tau = nullptr;  // (n, nv)
  long col_states = 0;    // first column of the law's states
  long split = 0;         // first column of f_des
};

// What computes the torque at a tick: the compiled law, or a law written in Python (module.cpp's callback).
class TickSource {
 public:
  virtual ~TickSource() = default;
  virtual void write_states(double* out) = 0;  // before the tick
  virtual void tick(long k, const Vec& q, const Vec& v, const Vec6& measured, double period, Vec& tau) = 0;
  virtual void write_aims(double* f_des6, double* ref3) = 0;  // after the tick
};

class CompiledSource final : public TickSource {
 public:
  explicit CompiledSource(Law& law) : law_(law) {}
  void write_states(double* out) override { law_.write_states(out); }
  void tick(long, const Vec& q, const Vec& v, const Vec6& m, double period, Vec& tau) override {
    law_.torque(q, v, m, period, tau);
  }
  void write_aims(double* f_des6, double* ref3) override;

 private:
  Law& law_;
};

enum RunStatus { RUN_BLOCK_DONE = 0, RUN_FINISHED = 1, RUN_DIVERGED = 2, RUN_INTERRUPTED = 3, RUN_ERROR = 4 };
struct RunResult {
  int status = RUN_BLOCK_DONE;
  long k = 0;  // diverged: the tick after whose physics it happened; interrupted: the first tick not run
  std::string error;  // RUN_ERROR (a batch job that threw)
};

// false: stop (Ctrl-C); called every `poll_every` ticks with the next tick's index
using Poll = std::function<bool(long)>;

struct LoopSpec {
  long n_steps = 0;
  double dt = 1e-3;
  Vec3 tool_axis = Vec3(0.0, 0.0, 1.0);
  double max_speed2 = 1e300;
};

RunResult run_block(Plant& plant, TickSource& source, const LogView& log, const LoopSpec& loop, long k0, long k1,
                    const Poll* poll, long poll_every);

// Independent runs (each its own plant, law, model copies and log), spread over `threads` std::threads.
struct Job {
  Plant* plant = nullptr;
  Law* law = nullptr;
  LogView log;
  LoopSpec loop;
  RunResult result;
};
void run_jobs(std::vector<Job>& jobs, int threads);

}  // namespace defic
