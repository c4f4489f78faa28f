// The bindings (nanobind): the only unit that sees Python. Specs arrive as dicts of numbers and numpy arrays
// (defic_arm/native/handover.py writes them); models arrive as bytes (Pinocchio's binary archive). Runs release
// the GIL; a law written in Python is called back under the GIL once per tick.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/map.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cstring>
#include <stdexcept>
#include <string>

#include "loop.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace defic {
namespace {

using RowsArray = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using ConstRows = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Array3 = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;

bool has(const nb::dict& d, const char* key) { return d.contains(key) && !d[key].is_none(); }

template <class T>
T get(const nb::dict& d, const char* key) {
  if (!d.contains(key)) throw std::invalid_argument(std::string("spec: missing key '") + key + "'");
  try {
    return nb::cast<T>(d[key]);
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("spec: bad value for '") + key + "': " + e.what());
  }
}

template <class T>
T get_or(const nb::dict& d, const char* key, T fallback) {
  return has(d, key) ? get<T>(d, key) : fallback;
}

nb::dict sub(const nb::dict& d, const char* key) { return get<nb::dict>(d, key); }

Vec3 vec3(const nb::dict& d, const char* key) {
  const Vec x = get<Vec>(d, key);
  if (x.size() != 3) throw std::invalid_argument(std::string("spec: '") + key + "' must have 3 entries");
  return x;
}
Vec6 vec6(const nb::dict& d, const char* key) {
  const Vec x = get<Vec>(d, key);
  if (x.size() != 6) throw std::invalid_argument(std::string("spec: '") + key + "' must have 6 entries");
  return x;
}

std::vector<Mat3> rotations(const nb::dict& d, const char* key) {
  auto a = get<Array3>(d, key);
  if (a.shape(1) != 3 || a.shape(2) != 3) throw std::invalid_argument(std::string("spec: '") + key + "' not (R, 3, 3)");
  std::vector<Mat3> out(a.shape(0));
  for (std::size_t i = 0; i < a.shape(0); ++i)
    out[i] = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(a.data() + 9 * i);
  return out;
}

template <int C>
Eigen::Matrix<double, Eigen::Dynamic, C, Eigen::RowMajor> rows_of(const nb::dict& d, const char* key) {
  auto a = get<ConstRows>(d, key);
  if (a.shape(1) != std::size_t(C)) throw std::invalid_argument(std::string("spec: '") + key + "' has bad columns");
  Eigen::Matrix<double, Eigen::Dynamic, C, Eigen::RowMajor> out(long(a.shape(0)), C);
  if (a.shape(0)) std::memcpy(out.data(), a.data(), sizeof(double) * a.shape(0) * C);
  return out;
}

SurfacePtr make_surface(const nb::dict& d) {
  const std::string kind = get<std::string>(d, "kind");
  if (kind == "plane") return make_plane(vec3(d, "normal"), get<double>(d, "offset"));
  if (kind == "sphere") return make_sphere(vec3(d, "center"), get<double>(d, "radius"));
  if (kind == "cylinder")
    return make_cylinder(vec3(d, "point"), vec3(d, "axis"), get<double>(d, "radius"), vec3(d, "orthogonal"));
  if (kind == "box") {
    const Mat R = get<Mat>(d, "rotation");
    if (R.rows() != 3 || R.cols() != 3) throw std::invalid_argument("spec: box rotation must be (3, 3)");
    return make_box(vec3(d, "center"), R, vec3(d, "half"));
  }
  if (kind == "mesh") {
    MeshSpec m;
    m.vertices = rows_of<3>(d, "vertices");
    auto t = get<nb::ndarray<const long long, nb::ndim<2>, nb::c_contig, nb::device::cpu>>(d, "triangles");
    if (t.shape(1) != 3) throw std::invalid_argument("spec: mesh triangles must be (T, 3)");
    m.triangles.resize(long(t.shape(0)), 3);
    for (std::size_t i = 0; i < t.shape(0) * 3; ++i) m.triangles.data()[i] = Eigen::DenseIndex(t.data()[i]);
    m.triangle_normals = rows_of<3>(d, "triangle_normals");
    m.vertex_normals = rows_of<3>(d, "vertex_normals");
    m.edge_normals = rows_of<9>(d, "edge_normals");
    m.corner_normals = rows_of<3>(d, "corner_normals");
    m.smooth = get<bool>(d, "smooth");
    m.point_radius = get<double>(d, "point_radius");
    const long nt = m.triangles.rows(), nverts = m.vertices.rows();
    if (m.triangle_normals.rows() != nt || m.edge_normals.rows() != nt || m.vertex_normals.rows() != nverts ||
        m.corner_normals.rows() != nverts)
      throw std::invalid_argument("spec: mesh arrays of inconsistent sizes");
    if (m.triangles.size() && (m.triangles.minCoeff() < 0 || m.triangles.maxCoeff() >= nverts))
      throw std::invalid_argument("spec: mesh triangles index missing vertices");
    return make_mesh(m);
  }
  throw std::invalid_argument("spec: unknown surface kind '" + kind + "'");
}

struct SurfaceHandle {
  SurfacePtr s;
};

PlantSpec plant_spec(const nb::dict& d) {
  PlantSpec p;
  p.frame = get<int>(d, "frame");
  p.physics_dt = get<double>(d, "physics_dt");
  p.substeps = get<int>(d, "substeps");
  if (has(d, "contact")) {
    const nb::dict c = sub(d, "contact");
    p.contact.present = true;
    p.contact.surface = make_surface(sub(c, "surface"));
    p.contact.stiffness = get<double>(c, "stiffness");
    p.contact.damping = get<double>(c, "damping");
    p.contact.friction = get<double>(c, "friction");
    p.contact.radius = get<double>(c, "radius");
    p.contact.slip_velocity = get<double>(c, "slip_velocity");
  }
  if (has(d, "stops")) {
    const nb::dict s = sub(d, "stops");
    p.stops.present = true;
    p.stops.q_index = get<std::vector<int>>(s, "q_index");
    p.stops.v_index = get<std::vector<int>>(s, "v_index");
    p.stops.lower = get<Vec>(s, "lower");
    p.stops.upper = get<Vec>(s, "upper");
    p.stops.stiffness = get<Vec>(s, "stiffness");
    p.stops.damping = get<Vec>(s, "damping");
    const std::size_t n = p.stops.q_index.size();
    if (p.stops.v_index.size() != n || std::size_t(p.stops.lower.size()) != n ||
        std::size_t(p.stops.upper.size()) != n || std::size_t(p.stops.stiffness.size()) != n ||
        std::size_t(p.stops.damping.size()) != n)
      throw std::invalid_argument("spec: joint stops of inconsistent sizes");
  }
  if (has(d, "sensor")) {
    const nb::dict s = sub(d, "sensor");
    SensorModel& m = p.sensor;
    m.ideal = get<bool>(s, "ideal");
    m.std = vec6(s, "std");
    m.bias = vec6(s, "bias");
    m.alpha = get<double>(s, "alpha");
    m.delay_steps = get<int>(s, "delay_steps");
    m.hold_steps = get<int>(s, "hold_steps");
    m.tool = get<bool>(s, "tool");
    m.tool_mass = get<double>(s, "tool_mass");
    m.tool_com = vec3(s, "tool_com");
    m.gravity = vec3(s, "gravity");
    m.compensate = get<bool>(s, "compensate");
    m.est_mass = get<double>(s, "est_mass");
    m.est_com = vec3(s, "est_com");
    if (m.hold_steps < 1 || m.delay_steps < 0) throw std::invalid_argument("spec: bad sensor steps");
  }
  if (has(d, "disturbance")) {
    const nb::dict s = sub(d, "disturbance");
    DisturbanceSpec& m = p.disturbance;
    m.wrench_mode = get<int>(s, "wrench_mode");
    m.torque_mode = get<int>(s, "torque_mode");
    if (m.wrench_mode == 1) m.wrench = vec6(s, "wrench");
    if (m.torque_mode == 1) m.torque = get<Vec>(s, "torque");
    if (has(s, "viscous")) {
      m.viscous_on = true;
      m.viscous = get<Vec>(s, "viscous");
    }
    if (has(s, "coulomb")) {
      m.coulomb_on = true;
      m.coulomb = get<Vec>(s, "coulomb");
    }
    m.slip2 = get<double>(s, "slip2");
  }
  return p;
}

LawSpec law_spec(const nb::dict& d) {
  LawSpec s;
  const std::string kind = get<std::string>(d, "kind");
  if (kind == "none") {
    s.kind = LawKind::None;
  } else if (kind == "fic") {
    s.kind = LawKind::FIC;
  } else if (kind == "defic") {
    s.kind = LawKind::DEFIC;
  } else if (kind == "defic_ad") {
    s.kind = LawKind::DEFICAD;
  } else {
    throw std::invalid_argument("spec: unknown law kind '" + kind + "'");
  }
  s.frame = get<int>(d, "frame");
  s.dt = get<double>(d, "dt");
  s.K_I = get<double>(d, "K_I");
  s.gain = get<double>(d, "gain");
  if (has(d, "limit")) {
    s.has_limit = true;
    s.limit = get<Vec>(d, "limit");
  }
  s.anti_windup = get<bool>(d, "anti_windup");
  if (has(d, "tau_des")) {
    s.tau_des_const = true;
    s.tau_des_value = get<Vec>(d, "tau_des");
  }
  s.f_des = vec6(d, "f_des");
  if (has(d, "profile")) {
    s.has_profile = true;
    s.profile = get<Vec>(d, "profile");
    s.surface = make_surface(sub(d, "surface"));
  }
  if (has(d, "K_V")) {
    const Mat kv = get<Mat>(d, "K_V");
    if (kv.size() == 1) {
      s.kv_mode = 1;
      s.kv_scalar = kv(0, 0);
    } else {
      s.kv_mode = 2;
      s.kv_matrix = kv;
    }
  }
  s.exact = get_or<bool>(d, "exact", false);
  s.diagonal = get_or<bool>(d, "diagonal", false);
  s.use_h = get_or<bool>(d, "use_h", false);
  if (s.kind == LawKind::DEFICAD) {
    s.ad_joint = get<bool>(d, "ad_joint");
    if (s.ad_joint) {
      s.B = get<Mat>(d, "B");
      s.q0 = get<Vec>(d, "q0");
    } else {
      const Mat Bx = get<Mat>(d, "B_x");
      if (Bx.rows() != 6 || Bx.cols() != 6) throw std::invalid_argument("spec: B_x must be (6, 6)");
      s.B_x = Bx;
    }
  }
  if (has(d, "motion")) {
    const nb::dict m = sub(d, "motion");
    MotionSpec& o = s.motion;
    o.present = true;
    o.full = get<bool>(m, "full");
    o.hold_orientation = get<bool>(m, "hold_orientation");
    o.rows = get<int>(m, "rows");
    o.kp = get<Vec>(m, "kp");
    o.kd = get<Vec>(m, "kd");
    o.max_acceleration = get<double>(m, "max_acceleration");
    o.max_angular_acceleration = get<double>(m, "max_angular_acceleration");
    if (has(m, "K_i")) {
      o.has_integral = true;
      const Mat K = get<Mat>(m, "K_i");
      if (K.rows() != 3 || K.cols() != 3) throw std::invalid_argument("spec: K_i must be (3, 3)");
      o.K_i = K;
    }
    o.integral_limit = get<double>(m, "integral_limit");
    o.leak = get<double>(m, "leak");
    o.integral_time = get<double>(m, "integral_time");
    o.b_n = get<double>(m, "b_n");
    o.use_posture = get<bool>(m, "use_posture");
    if (o.use_posture) {
      o.K_N = get<Vec>(m, "K_N");
      o.D_N = get<Vec>(m, "D_N");
      o.q_posture = get<Vec>(m, "q_posture");
    }
    o.threshold = get<double>(m, "threshold");
    o.dwell_ticks = get<long>(m, "dwell_ticks");
    o.position = rows_of<3>(m, "position");
    o.velocity = rows_of<3>(m, "velocity");
    o.angular_velocity = rows_of<3>(m, "angular_velocity");
    o.rotation = rotations(m, "rotation");
    o.alignment = rotations(m, "alignment");
    o.alignment_w = rows_of<3>(m, "alignment_angular_velocity");
  }
  if (has(d, "tool_compensation")) {
    const nb::dict t = sub(d, "tool_compensation");
    s.compensate_tool = true;
    s.tool_mass = get<double>(t, "mass");
    s.tool_com = vec3(t, "com");
    s.gravity = vec3(t, "gravity");
  }
  s.measured_clock = get_or<bool>(d, "measured_clock", false);
  return s;
}

// A law written in Python on the Controller contract, called back once per tick under the GIL. The callback
// writes the law's states and aims into the log row itself; it returns the torque.
class PythonSource final : public TickSource {
 public:
  explicit PythonSource(nb::callable cb, long nv) : cb_(std::move(cb)), nv_(nv) {}
  void write_states(double*) override {}
  void tick(long k, const Vec& q, const Vec& v, const Vec6& m, double, Vec& tau) override {
    nb::gil_scoped_acquire acquire;
    nb::object out = cb_(k, Vec(q), Vec(v), Vec(m));
    const Vec t = nb::cast<Vec>(out);
    if (t.size() != nv_) throw std::invalid_argument("the Python law returned a torque of the wrong size");
    tau = t;
  }
  void write_aims(double*, double*) override {}

 private:
  nb::callable cb_;
  long nv_;
};

LogView log_view(RowsArray rows, RowsArray tau, long col_states, long split, long nv) {
  LogView log;
  log.rows = rows.data();
  log.n = long(rows.shape(0));
  log.width = long(rows.shape(1));
  log.tau = tau.data();
  log.col_states = col_states;
  log.split = split;
  if (long(tau.shape(0)) != log.n || long(tau.shape(1)) != nv) throw std::invalid_argument("log: tau's shape");
  if (split + 15 != log.width) throw std::invalid_argument("log: the row's width does not match its layout");
  return log;
}

LoopSpec loop_spec(long n_steps, double dt, const Vec& axis, double max_speed2) {
  LoopSpec l;
  l.n_steps = n_steps;
  l.dt = dt;
  if (axis.size() != 3) throw std::invalid_argument("tool axis must have 3 entries");
  l.tool_axis = axis;
  l.max_speed2 = max_speed2;
  return l;
}

nb::tuple result_tuple(const RunResult& r) { return nb::make_tuple(r.status, r.k, r.error); }

// Ctrl-C: every poll_every ticks take the GIL, let Python run its signal handlers and a progress callback.
Poll make_poll(nb::object progress, bool& interrupted) {
  return [progress, &interrupted](long k) -> bool {
    nb::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0) {
      PyErr_Clear();
      interrupted = true;
      return false;
    }
    if (!progress.is_none()) {
      try {
        progress(k);
      } catch (nb::python_error& e) {
        if (e.matches(PyExc_KeyboardInterrupt)) {
          interrupted = true;
          return false;
        }
        throw;
      }
    }
    return true;
  };
}

}  // namespace
}  // namespace defic

NB_MODULE(_core, m) {
  using namespace defic;
  m.doc() = "defic_arm's compiled closed loop: Pinocchio's C++ on a model handed over as its binary archive";
  m.attr("PINOCCHIO_VERSION") = DEFIC_PINOCCHIO_VERSION;
  m.attr("RUN_BLOCK_DONE") = int(RUN_BLOCK_DONE);
  m.attr("RUN_FINISHED") = int(RUN_FINISHED);
  m.attr("RUN_DIVERGED") = int(RUN_DIVERGED);
  m.attr("RUN_INTERRUPTED") = int(RUN_INTERRUPTED);
  m.attr("RUN_ERROR") = int(RUN_ERROR);

  nb::class_<Dyn>(m, "Dynamics", "One pinocchio.Model (from its binary archive) with its own Data.")
      .def("__init__",
           [](Dyn* self, nb::bytes archive) { new (self) Dyn(std::string(archive.c_str(), archive.size())); },
           "archive"_a)
      .def("__copy__", [](const Dyn& d) { return Dyn(d); })
      .def_prop_ro("nq", &Dyn::nq)
      .def_prop_ro("nv", &Dyn::nv)
      .def_prop_ro("nframes", &Dyn::nframes)
      .def_prop_ro("njoints", &Dyn::njoints)
      .def_prop_ro("name", &Dyn::name)
      .def("frame_id", &Dyn::frame_id, "name"_a)
      .def(
          "frame_state",
          [](Dyn& d, const Vec& q, int frame) {
            if (q.size() != d.nq()) throw std::invalid_argument("q: wrong size");
            if (frame < 0 || frame >= d.nframes()) throw std::out_of_range("frame index");
            d.frame_state(q, frame);
            return nb::make_tuple(Mat(d.J()), Mat(d.R()), Vec(d.p()));
          },
          "q"_a, "frame"_a, "(J (6, nv) world-aligned, R (3, 3), p (3,)) of a frame")
      .def(
          "closed_loop_residual",
          [](Dyn& d, ConstRows q, ConstRows v, ConstRows f_ext, ConstRows f_des, int frame, double dt) {
            const long n = long(q.shape(0)), nq = d.nq(), nv = d.nv();
            auto rows = [n](const ConstRows& a, long cols) { return long(a.shape(0)) == n && long(a.shape(1)) == cols; };
            if (n < 1 || !rows(q, nq) || !rows(v, nv) || !rows(f_ext, 6) || !rows(f_des, 6))
              throw std::invalid_argument("q (N, nq), v (N, nv), f_ext and f_des (N, 6): wrong shapes");
            if (frame < 0 || frame >= d.nframes()) throw std::out_of_range("frame index");
            if (!(dt > 0)) throw std::invalid_argument("dt must be > 0");
            Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> out(n - 1, nv);
            Vec r(nv);
            for (long k = 0; k + 1 < n; ++k) {  // analysis.closed_loop_residual's loop, term by term
              const Eigen::Map<const Vec> qk(q.data() + k * nq, nq), vk(v.data() + k * nv, nv),
                  vk1(v.data() + (k + 1) * nv, nv);
              const Eigen::Map<const Vec6> fe(f_ext.data() + 6 * k), fd(f_des.data() + 6 * k);
              r.noalias() = d.crba(qk) * ((vk1 - vk) / dt);
              r.noalias() += d.coriolis(qk, vk) * vk;
              d.frame_jacobian(qk, frame);
              r.noalias() -= d.J().transpose() * (fe - fd);
              out.row(k) = r.transpose();
            }
            return out;
          },
          "q"_a, "v"_a, "f_ext"_a, "f_des"_a, "frame"_a, "dt"_a,
          "The residual (N-1, nv) of (17) along a run: defic_arm.analysis.closed_loop_residual, compiled.")
      .def(
          "crba",
          [](Dyn& d, const Vec& q) {
            if (q.size() != d.nq()) throw std::invalid_argument("q: wrong size");
            return Mat(d.crba(q));
          },
          "q"_a)
      .def(
          "gravity",
          [](Dyn& d, const Vec& q) {
            if (q.size() != d.nq()) throw std::invalid_argument("q: wrong size");
            return Vec(d.gravity(q));
          },
          "q"_a)
      .def(
          "coriolis",
          [](Dyn& d, const Vec& q, const Vec& v) {
            if (q.size() != d.nq() || v.size() != d.nv()) throw std::invalid_argument("q, v: wrong size");
            return Mat(d.coriolis(q, v));
          },
          "q"_a, "v"_a)
      .def(
          "aba",
          [](Dyn& d, const Vec& q, const Vec& v, const Vec& tau) {
            if (q.size() != d.nq() || v.size() != d.nv() || tau.size() != d.nv())
              throw std::invalid_argument("q, v, tau: wrong size");
            return Vec(d.aba(q, v, tau));
          },
          "q"_a, "v"_a, "tau"_a)
      .def(
          "integrate",
          [](Dyn& d, const Vec& q, const Vec& v) {
            if (q.size() != d.nq() || v.size() != d.nv()) throw std::invalid_argument("q, v: wrong size");
            Vec out(d.nq());
            d.integrate(q, v, out);
            return out;
          },
          "q"_a, "v"_a)
      .def(
          "difference",
          [](Dyn& d, const Vec& q0, const Vec& q1) {
            if (q0.size() != d.nq() || q1.size() != d.nq()) throw std::invalid_argument("q: wrong size");
            Vec out(d.nv());
            d.difference(q0, q1, out);
            return out;
          },
          "q0"_a, "q1"_a)
      .def(
          "time_calls",
          [](Dyn& d, const Vec& q, const Vec& v, const Vec& tau, int frame, int n_batches, int batch) {
            if (q.size() != d.nq() || v.size() != d.nv() || tau.size() != d.nv())
              throw std::invalid_argument("q, v, tau: wrong size");
            return d.time_calls(q, v, tau, frame, n_batches, batch);
          },
          "q"_a, "v"_a, "tau"_a, "frame"_a, "n_batches"_a = 201, "batch"_a = 200,
          nb::call_guard<nb::gil_scoped_release>(), "median us per call of each Pinocchio call, timed in C++");

  nb::class_<SurfaceHandle>(m, "Surface", "A surface of defic_arm.surfaces, for tests of its queries.")
      .def("__init__", [](SurfaceHandle* self, nb::dict spec) { new (self) SurfaceHandle{make_surface(spec)}; },
           "spec"_a)
      .def(
          "query",
          [](const SurfaceHandle& s, const Vec& p) {
            if (p.size() != 3) throw std::invalid_argument("p must have 3 entries");
            double d;
            Vec3 n;
            s.s->query(p, d, n);
            return nb::make_tuple(d, Vec(n));
          },
          "p"_a);

  nb::class_<Plant>(m, "Plant", "The simulated plant: contact, stops, friction, disturbances, sensor, ABA.")
      .def("__init__", [](Plant* self, const Dyn& dyn, nb::dict spec) { new (self) Plant(dyn, plant_spec(spec)); },
           "dynamics"_a, "spec"_a)
      .def(
          "set_state",
          [](Plant& p, const Vec& q, const Vec& v) { p.set_state(q, v); }, "q"_a, "v"_a)
      .def_prop_ro("q", [](const Plant& p) { return Vec(p.q()); })
      .def_prop_ro("v", [](const Plant& p) { return Vec(p.v()); })
      .def_prop_ro("substeps", [](const Plant& p) { return p.spec().substeps; })
      .def("reset_sensor", &Plant::reset_sensor)
      .def(
          "set_noise",
          [](Plant& p, ConstRows z) {
            if (z.shape(1) != 6) throw std::invalid_argument("noise rows must be (n, 6)");
            p.set_noise(z.data(), long(z.shape(0)));
          },
          "z"_a)
      .def(
          "set_disturbance_samples",
          [](Plant& p, long k0, nb::object w, nb::object tau) {
            long rows = -1;
            const double* wp = nullptr;
            const double* tp = nullptr;
            ConstRows wa, ta;
            if (!w.is_none()) {
              wa = nb::cast<ConstRows>(w);
              if (wa.shape(1) != 6) throw std::invalid_argument("disturbance wrench samples must be (n, 6)");
              rows = long(wa.shape(0));
              wp = wa.data();
            }
            if (!tau.is_none()) {
              ta = nb::cast<ConstRows>(tau);
              if (long(ta.shape(1)) != p.nv()) throw std::invalid_argument("disturbance torque samples: (n, nv)");
              if (rows >= 0 && long(ta.shape(0)) != rows) throw std::invalid_argument("disturbance samples: rows");
              rows = long(ta.shape(0));
              tp = ta.data();
            }
            p.set_disturbance_samples(k0, wp, tp, rows < 0 ? 0 : rows);
          },
          "k0"_a, "wrench"_a.none(), "torque"_a.none())
      .def(
          "observe",
          [](Plant& p) {
            p.observe();
            nb::dict out;
            out["q"] = Vec(p.q());
            out["v"] = Vec(p.v());
            out["f_ext"] = Vec(p.wrench());
            out["f_meas"] = Vec(p.measured());
            out["ee_pos"] = Vec(p.p());
            out["ee_vel"] = Vec(p.pdot());
            out["rotation"] = Mat(p.R());
            out["normal"] = Vec(p.normal());
            out["touching"] = p.touching();
            return out;
          },
          "The tick's sample: kinematics, the contact wrench and the sensor's reading (advances the sensor).")
      .def(
          "advance",
          [](Plant& p, const Vec& tau, long k) {
            if (tau.size() != p.nv()) throw std::invalid_argument("tau: wrong size");
            p.advance(tau, k);
          },
          "tau"_a, "k"_a = 0, nb::call_guard<nb::gil_scoped_release>(),
          "One control period under the held torque: the physics substeps.");

  nb::class_<Law>(m, "Law", "A shipped law, compiled: tau = law.torque(q, v, wrench, period).")
      .def("__init__", [](Law* self, const Dyn& dyn, nb::dict spec) { new (self) Law(dyn, law_spec(spec)); },
           "dynamics"_a, "spec"_a)
      .def("__copy__", [](const Law& l) { return Law(l); })
      .def(
          "torque",
          [](Law& l, const Vec& q, const Vec& v, const Vec& wrench, double period) {
            if (q.size() != l.dyn().nq() || v.size() != l.nv() || wrench.size() != 6)
              throw std::invalid_argument("q, v, wrench: wrong size");
            if (!(period > 0.0)) throw std::invalid_argument("period must be > 0");
            Vec tau(l.nv());
            const Vec6 w = wrench;
            {
              nb::gil_scoped_release release;
              l.torque(q, v, w, period, tau);
            }
            return tau;
          },
          "q"_a, "v"_a, "wrench"_a, "period"_a)
      .def(
          "torque_into",
          [](Law& l, nb::ndarray<const double, nb::ndim<1>, nb::c_contig> q,
             nb::ndarray<const double, nb::ndim<1>, nb::c_contig> v,
             nb::ndarray<const double, nb::ndim<1>, nb::c_contig> w, double period,
             nb::ndarray<double, nb::ndim<1>, nb::c_contig> out) {
            if (long(q.shape(0)) != l.dyn().nq() || long(v.shape(0)) != l.nv() || w.shape(0) != 6 ||
                long(out.shape(0)) != l.nv())
              throw std::invalid_argument("q, v, wrench, out: wrong size");
            if (!(period > 0.0)) throw std::invalid_argument("period must be > 0");
            thread_local Vec qq, vv, tau;
            qq = Eigen::Map<const Vec>(q.data(), long(q.shape(0)));
            vv = Eigen::Map<const Vec>(v.data(), long(v.shape(0)));
            const Vec6 ww = Eigen::Map<const Vec6>(w.data());
            tau.resize(l.nv());
            l.torque(qq, vv, ww, period, tau);
            std::memcpy(out.data(), tau.data(), sizeof(double) * std::size_t(l.nv()));
          },
          "q"_a, "v"_a, "wrench"_a, "period"_a, "out"_a.noconvert(),
          "torque() into a preallocated float64 array, no allocation: the call a 1 kHz loop makes")
      .def_prop_ro("state_names", &Law::state_names)
      .def("reference_position", [](const Law& l) { return Vec(l.reference_position()); })
      .def_prop_rw(
          "z_force", [](const Law& l) { return Vec(l.state().z_force); },
          [](Law& l, const Vec& x) { l.state().z_force = x; })
      .def_prop_rw(
          "z_momentum", [](const Law& l) { return Vec(l.state().z_momentum); },
          [](Law& l, const Vec& x) { l.state().z_momentum = x; })
      .def_prop_rw(
          "z_motion", [](const Law& l) { return Vec(l.state().z_motion); },
          [](Law& l, const Vec& x) { l.state().z_motion = x; })
      .def_prop_rw(
          "z_damping", [](const Law& l) { return Vec(l.state().z_damping); },
          [](Law& l, const Vec& x) { l.state().z_damping = x; })
      .def_prop_rw(
          "z_path", [](const Law& l) { return Vec(l.state().z_path); },
          [](Law& l, const Vec& x) { l.state().z_path = x; })
      .def_prop_rw(
          "k", [](const Law& l) { return l.state().k; }, [](Law& l, long k) { l.state().k = k; })
      .def_prop_rw(
          "t", [](const Law& l) { return l.state().t; }, [](Law& l, double t) { l.state().t = t; })
      .def_prop_rw(
          "touch", [](const Law& l) { return l.state().touch; }, [](Law& l, long k) { l.state().touch = k; })
      .def_prop_rw(
          "path_start", [](const Law& l) { return l.state().path_start; },
          [](Law& l, long k) { l.state().path_start = k; })
      .def_prop_rw(
          "f_des", [](const Law& l) { return Vec(l.state().f_des); },
          [](Law& l, const Vec& x) { l.state().f_des = x; })
      .def_prop_rw(
          "normal", [](const Law& l) { return Vec(l.state().normal); },
          [](Law& l, const Vec& x) { l.state().normal = x; })
      .def_prop_rw(
          "last_row", [](const Law& l) { return l.state().last_row; },
          [](Law& l, long r) { l.state().last_row = r; });

  m.def(
      "run_block",
      [](Plant& plant, nb::object law, RowsArray rows, RowsArray tau, long col_states, long split, long n_steps,
         double dt, const Vec& axis, double max_speed2, long k0, long k1, long poll_every, nb::object progress) {
        LogView log = log_view(rows, tau, col_states, split, plant.nv());
        const LoopSpec loop = loop_spec(n_steps, dt, axis, max_speed2);
        if (k0 < 0 || k1 > log.n || k0 > k1) throw std::invalid_argument("block outside the log");
        bool interrupted = false;
        const Poll poll = make_poll(progress, interrupted);
        RunResult r;
        if (nb::isinstance<Law>(law)) {
          Law& l = nb::cast<Law&>(law);
          CompiledSource src(l);
          nb::gil_scoped_release release;
          r = run_block(plant, src, log, loop, k0, k1, &poll, poll_every);
        } else {
          PythonSource src(nb::cast<nb::callable>(law), plant.nv());
          nb::gil_scoped_release release;
          r = run_block(plant, src, log, loop, k0, k1, &poll, poll_every);
        }
        return result_tuple(r);
      },
      "plant"_a, "law"_a, "rows"_a.noconvert(), "tau"_a.noconvert(), "col_states"_a, "split"_a, "n_steps"_a, "dt"_a,
      "tool_axis"_a, "max_speed2"_a, "k0"_a, "k1"_a, "poll_every"_a = 1000, "progress"_a = nb::none(),
      "Ticks [k0, k1) of a run, logged into rows and tau: (status, k, error).");

  m.def(
      "run_jobs",
      [](nb::list jobs, int threads) {
        std::vector<Job> js;
        js.reserve(nb::len(jobs));
        std::vector<nb::object> keep;
        for (nb::handle h : jobs) {
          nb::tuple t = nb::cast<nb::tuple>(h);
          if (nb::len(t) != 10) throw std::invalid_argument("a job is (plant, law, rows, tau, col_states, split, "
                                                            "n_steps, dt, tool_axis, max_speed2)");
          Job j;
          j.plant = &nb::cast<Plant&>(t[0]);
          j.law = &nb::cast<Law&>(t[1]);
          RowsArray rows = nb::cast<RowsArray>(t[2]);
          RowsArray tau = nb::cast<RowsArray>(t[3]);
          j.log = log_view(rows, tau, nb::cast<long>(t[4]), nb::cast<long>(t[5]), j.plant->nv());
          j.loop = loop_spec(nb::cast<long>(t[6]), nb::cast<double>(t[7]), nb::cast<Vec>(t[8]),
                             nb::cast<double>(t[9]));
          if (j.loop.n_steps > j.log.n) throw std::invalid_argument("a job's log is shorter than its run");
          for (const Job& o : js)
            if (o.plant == j.plant || o.law == j.law) throw std::invalid_argument("jobs must not share a plant or law");
          keep.emplace_back(nb::borrow(h));
          js.push_back(j);
        }
        {
          nb::gil_scoped_release release;
          run_jobs(js, threads);
        }
        nb::list out;
        for (const Job& j : js) out.append(result_tuple(j.result));
        return out;
      },
      "jobs"_a, "threads"_a = 1, "Independent runs over std::threads (GIL released): [(status, k, error)].");
}
