// Plane, sphere, cylinder and box: the formulas of defic_arm/surfaces/{plane,sphere,cylinder,box}.py in the same
// order of operations (their plain-float arithmetic is reproduced exactly).
#include "surfaces.hpp"

#include <cmath>

namespace defic {
namespace {

class Plane final : public Surface {
 public:
  Plane(const Vec3& n, double offset) : n_(n), offset_(offset) {}
  void query(const Vec3& p, double& d, Vec3& n) const override {
    d = n_[0] * p[0] + n_[1] * p[1] + n_[2] * p[2] - offset_;
    n = n_;
  }

 private:
  Vec3 n_;
  double offset_;
};

class Sphere final : public Surface {
 public:
  Sphere(const Vec3& c, double r) : c_(c), r_(r) {}
  void query(const Vec3& p, double& d, Vec3& n) const override {
    const double dx = p[0] - c_[0], dy = p[1] - c_[1], dz = p[2] - c_[2];
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (r < 1e-12) {
      d = -r_;
      n = Vec3(0.0, 0.0, 1.0);
      return;
    }
    d = r - r_;
    n = Vec3(dx / r, dy / r, dz / r);
  }

 private:
  Vec3 c_;
  double r_;
};

class Cylinder final : public Surface {
 public:
  Cylinder(const Vec3& c, const Vec3& a, double r, const Vec3& ortho) : c_(c), a_(a), r_(r), ortho_(ortho) {}
  void query(const Vec3& p, double& d, Vec3& n) const override {
    const double dx = p[0] - c_[0], dy = p[1] - c_[1], dz = p[2] - c_[2];
    const double s = dx * a_[0] + dy * a_[1] + dz * a_[2];
    const double rx = dx - s * a_[0], ry = dy - s * a_[1], rz = dz - s * a_[2];
    const double r = std::sqrt(rx * rx + ry * ry + rz * rz);
    if (r < 1e-12) {
      d = -r_;
      n = ortho_;
      return;
    }
    d = r - r_;
    n = Vec3(rx / r, ry / r, rz / r);
  }

 private:
  Vec3 c_, a_;
  double r_;
  Vec3 ortho_;
};

class Box final : public Surface {
 public:
  Box(const Vec3& c, const Mat3& R, const Vec3& half) : c_(c), R_(R), half_(half) {}
  void query(const Vec3& p, double& d, Vec3& n) const override {
    const Vec3 dp = p - c_;
    Vec3 x;  // box axes: (p - c) @ R
    for (int j = 0; j < 3; ++j) x[j] = dp[0] * R_(0, j) + dp[1] * R_(1, j) + dp[2] * R_(2, j);
    Vec3 e, outside;
    for (int j = 0; j < 3; ++j) {
      e[j] = std::abs(x[j]) - half_[j];
      outside[j] = e[j] > 0.0 ? e[j] : 0.0;
    }
    const double norm = std::sqrt(outside[0] * outside[0] + outside[1] * outside[1] + outside[2] * outside[2]);
    Vec3 grad;
    if (norm > 0.0) {
      for (int j = 0; j < 3; ++j) {
        const double sign = x[j] > 0.0 ? 1.0 : (x[j] < 0.0 ? -1.0 : 0.0);
        grad[j] = sign * outside[j] / norm;
      }
      d = norm;
    } else {  // inside (or on the surface): the nearest face
      int i = 0;
      for (int j = 1; j < 3; ++j)
        if (e[j] > e[i]) i = j;
      grad.setZero();
      grad[i] = x[i] >= 0.0 ? 1.0 : -1.0;
      d = e[i];
    }
    for (int k = 0; k < 3; ++k) n[k] = R_(k, 0) * grad[0] + R_(k, 1) * grad[1] + R_(k, 2) * grad[2];
  }

 private:
  Vec3 c_;
  Mat3 R_;
  Vec3 half_;
};

}  // namespace

SurfacePtr make_plane(const Vec3& normal, double offset) { return std::make_shared<Plane>(normal, offset); }
SurfacePtr make_sphere(const Vec3& center, double radius) { return std::make_shared<Sphere>(center, radius); }
SurfacePtr make_cylinder(const Vec3& point, const Vec3& axis, double radius, const Vec3& orthogonal) {
  return std::make_shared<Cylinder>(point, axis, radius, orthogonal);
}
SurfacePtr make_box(const Vec3& center, const Mat3& rotation, const Vec3& half) {
  return std::make_shared<Box>(center, rotation, half);
}

}  // namespace defic
