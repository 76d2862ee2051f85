#include <fmpc/mpc/polygon.hpp>

#include <cmath>

namespace fmpc {

PolygonVerdict polygon_verdict(std::span<const Eigen::Vector2d> a, std::span<const double> b) {
  const int k = static_cast<int>(std::min(a.size(), b.size()));
  for (int i = 0; i < k; ++i)
    for (int j = i + 1; j < k; ++j) {
      const double det = a[i].x() * a[j].y() - a[i].y() * a[j].x();
      if (det == 0.0) continue;  // parallel: no common vertex
      if (std::abs(det) < 1e-6 * a[i].norm() * a[j].norm()) return PolygonVerdict::kUnsure;
      const Eigen::Vector2d v((b[i] * a[j].y() - b[j] * a[i].y()) / det, (a[i].x() * b[j] - a[j].x() * b[i]) / det);
      // Generous (a vertex of two rows at |det| near the cut-off carries rounding up to
      // ~eps / 1e-6 relative): a wrongly "inside" vertex only costs the certificate, a wrongly
      // "outside" one could certify a nonempty cell.
      bool inside = true;
      for (int c = 0; c < k && inside; ++c)
        inside = a[c].dot(v) <= b[c] + 1e-9 * (1.0 + std::abs(b[c]) + a[c].norm() * v.norm());
      if (inside) return PolygonVerdict::kNonempty;
    }
  return PolygonVerdict::kEmpty;
}

}  // namespace fmpc
