// A triangle mesh: coal::distance between a point-sized sphere and the mesh's OBBRSS hierarchy, built from the
// same vertices and triangles in the same order as defic_arm/surfaces/mesh.py builds its coal.BVHModelOBBRSS
// (so the same library answers the same query), then the sign from the nearest triangle's normal or its
// edge's or corner's pseudonormal, and the outward normal as the distance's gradient or, for the law's smooth
// model, the vertex normals interpolated at the closest point (Phong).
#include <coal/BVH/BVH_model.h>
#include <coal/collision_data.h>
#include <coal/distance.h>
#include <coal/shape/geometric_shapes.h>

#include <cmath>
#include <stdexcept>

#include "ordered.hpp"
#include "surfaces.hpp"

namespace defic {
namespace {

class Mesh final : public Surface {
 public:
  explicit Mesh(const MeshSpec& s) : s_(s), point_(s.point_radius) {
    const auto nt = static_cast<unsigned int>(s.triangles.rows());
    const auto nv = static_cast<unsigned int>(s.vertices.rows());
    bvh_.beginModel(nt, nv);
    coal::MatrixX3s V = s.vertices;
    coal::Matrixx3i T = s.triangles;
    bvh_.addVertices(V);
    bvh_.addTriangles(T);
    if (bvh_.endModel() != coal::BVH_OK) throw std::invalid_argument("coal could not build the mesh's BVH");
  }

  void query(const Vec3& p, double& d, Vec3& n) const override {
    coal::Transform3s at = coal::Transform3s::Identity();
    at.setTranslation(p);
    coal::DistanceRequest request;
    coal::DistanceResult result;
    coal::distance(&point_, at, &bvh_, coal::Transform3s::Identity(), request, result);
    const Vec3 c = result.nearest_points[1];
    const long ntri = long(s_.triangles.rows());
    const int tri = (0 <= result.b1 && result.b1 < ntri) ? result.b1 : result.b2;
    const Vec3 n_tri = s_.triangle_normals.row(tri).transpose();
    const double dx = p[0] - c[0], dy = p[1] - c[1], dz = p[2] - c[2];
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
    double dot = dx * n_tri[0] + dy * n_tri[1] + dz * n_tri[2];
    if (std::abs(dot) < r * (1.0 - 1e-9)) {  // p - c not along n_tri: c is on an edge or a corner
      const Vec3 pc = p - c;
      dot = dot3(pc, pseudonormal(tri, c));
    }
    const double sign = dot >= 0.0 ? 1.0 : -1.0;
    if (s_.smooth) {
      d = sign * r;
      n = phong(tri, c);
      return;
    }
    if (r < 1e-9) {
      d = 0.0;
      n = n_tri;
      return;
    }
    d = sign * r;
    n = Vec3(sign * dx / r, sign * dy / r, sign * dz / r);
  }

 private:
  Vec3 vertex(int tri, int k) const { return s_.vertices.row(s_.triangles(tri, k)).transpose(); }

  Vec3 barycentric(int tri, const Vec3& c) const {
    const Vec3 a = vertex(tri, 0), b = vertex(tri, 1), dd = vertex(tri, 2);
    const Vec3 v0 = b - a, v1 = dd - a, v2 = c - a;
    const double d00 = dot3(v0, v0), d01 = dot3(v0, v1), d11 = dot3(v1, v1);
    const double d20 = dot3(v2, v0), d21 = dot3(v2, v1);
    const double den = d00 * d11 - d01 * d01;
    const double w1 = (d11 * d20 - d01 * d21) / den;
    const double w2 = (d00 * d21 - d01 * d20) / den;
    return Vec3(1.0 - w1 - w2, w1, w2);
  }

  Vec3 pseudonormal(int tri, const Vec3& c) const {
    const Vec3 w = barycentric(tri, c);
    int small = 0, first_small = -1, largest = 0;
    for (int k = 0; k < 3; ++k) {
      if (std::abs(w[k]) < 1e-9) {
        ++small;
        if (first_small < 0) first_small = k;
      }
      if (w[k] > w[largest]) largest = k;
    }
    if (small >= 2) return s_.corner_normals.row(s_.triangles(tri, largest)).transpose();
    if (small == 1) return s_.edge_normals.row(tri).segment<3>(3 * first_small).transpose();
    return s_.triangle_normals.row(tri).transpose();
  }

  Vec3 phong(int tri, const Vec3& c) const {
    Vec3 w = barycentric(tri, c);
    for (int k = 0; k < 3; ++k) w[k] = w[k] < 0.0 ? 0.0 : (w[k] > 1.0 ? 1.0 : w[k]);
    Vec3 n;
    for (int i = 0; i < 3; ++i) {
      n[i] = w[0] * s_.vertex_normals(s_.triangles(tri, 0), i) + w[1] * s_.vertex_normals(s_.triangles(tri, 1), i) +
             w[2] * s_.vertex_normals(s_.triangles(tri, 2), i);
    }
    return n / std::sqrt(dot3(n, n));
  }

  MeshSpec s_;
  coal::Sphere point_;
  coal::BVHModel<coal::OBBRSS> bvh_;
};

}  // namespace

SurfacePtr make_mesh(const MeshSpec& spec) { return std::make_shared<Mesh>(spec); }

}  // namespace defic
