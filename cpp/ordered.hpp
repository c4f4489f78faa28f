// The small products that the plant, the laws and the mesh share, each summed in a fixed order: that of the
// Python reference's numpy calls, so that the compiled loop rounds as it does.
#pragma once

#include "dynamics.hpp"

namespace defic {

inline double dot3(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// out = J^T w for a (6, nv) Jacobian, each entry summed over the rows in order
inline void jt_times(const Mat6x& J, const Vec6& w, Vec& out) {
  const Eigen::Index nv = J.cols();
  for (Eigen::Index i = 0; i < nv; ++i) {
    double s = J(0, i) * w[0];
    for (int r = 1; r < 6; ++r) s += J(r, i) * w[r];
    out[i] = s;
  }
}

}  // namespace defic
