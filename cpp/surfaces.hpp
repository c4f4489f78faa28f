// The surfaces of defic_arm.surfaces behind one contract: the signed distance of a point (the tip sphere's
// centre) and the unit outward normal at its closest point, with the same formulas, signs and edge cases as
// the Python classes (plane.py, sphere.py, cylinder.py, box.py, mesh.py). Immutable once built: one surface
// serves any number of runs and threads.
#pragma once

#include <memory>

#include "dynamics.hpp"

namespace defic {

class Surface {
 public:
  virtual ~Surface() = default;
  virtual void query(const Vec3& p, double& distance, Vec3& normal) const = 0;
};
using SurfacePtr = std::shared_ptr<const Surface>;

SurfacePtr make_plane(const Vec3& normal, double offset);                // offset = n . point
SurfacePtr make_sphere(const Vec3& center, double radius);
SurfacePtr make_cylinder(const Vec3& point, const Vec3& axis, double radius, const Vec3& orthogonal);
SurfacePtr make_box(const Vec3& center, const Mat3& rotation, const Vec3& half);

struct MeshSpec {
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> vertices;           // (V, 3)
  Eigen::Matrix<Eigen::DenseIndex, Eigen::Dynamic, 3, Eigen::RowMajor> triangles;      // (T, 3), turned to face `up`
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> triangle_normals;   // (T, 3)
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> vertex_normals;     // (V, 3)
  Eigen::Matrix<double, Eigen::Dynamic, 9, Eigen::RowMajor> edge_normals;       // (T, 3x3): edge opposite corner k
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> corner_normals;     // (V, 3)
  bool smooth = false;
  double point_radius = 1e-9;  // the sphere that stands for the query point (coal's distance needs a shape)
};
SurfacePtr make_mesh(const MeshSpec& spec);  // mesh.cpp (coal)

}  // namespace defic
