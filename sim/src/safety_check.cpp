#include <fmpc/sim/safety_check.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace fmpc::sim {

double segment_min_distance(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1) {
  // |a0 + s v|^2 is a convex quadratic in s with its minimum at s* = -a0'v / v'v, clamped to [0, 1].
  const Eigen::Vector3d v = a1 - a0;
  const double vv = v.squaredNorm();
  const double s = vv > 0.0 ? std::clamp(-a0.dot(v) / vv, 0.0, 1.0) : 0.0;
  return (a0 + s * v).norm();
}

ContinuousSafety continuous_safety(const Trajectory& tr, bool planar, double limit) {
  ContinuousSafety out;
  const int n = tr.agents, records = tr.records();
  if (n < 2 || records < 1) return out;
  const Eigen::Vector3d mask = planar ? Eigen::Vector3d(1.0, 1.0, 0.0) : Eigen::Vector3d::Ones();
  std::vector<int> order(static_cast<size_t>(n));
  std::vector<Eigen::Vector3d> p0(static_cast<size_t>(n)), p1(static_cast<size_t>(n));
  double best = std::numeric_limits<double>::infinity();
  // A single record is one instant: the period [r, r] (its end equal to its start).
  const int periods = std::max(1, records - 1);
  for (int r = 0; r < periods; ++r) {
    const int r1 = std::min(r + 1, records - 1);
    double reach = 0.0;  // largest displacement of the period
    for (int i = 0; i < n; ++i) {
      p0[i] = mask.cwiseProduct(tr.x(r, i));
      p1[i] = mask.cwiseProduct(tr.x(r1, i));
      reach = std::max(reach, (p1[i] - p0[i]).norm());
    }
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return p0[a].x() < p0[b].x(); });
    // Two quadcopters whose x at the start differ by more than thr + 2 reach stay farther than
    // thr apart during the period.
    const double thr = std::max(limit, best) + 2.0 * reach;
    bool unsafe = false;
    for (int a = 0; a < n; ++a) {
      const int i = order[a];
      for (int b = a + 1; b < n; ++b) {
        const int j = order[b];
        if (p0[j].x() - p0[i].x() > thr) break;
        const double d = segment_min_distance(p0[i] - p0[j], p1[i] - p1[j]);
        if (d < limit) unsafe = true;
        if (d < best) {
          best = d;
          out.min_record = r;
          out.pair_i = std::min(i, j);
          out.pair_j = std::max(i, j);
        }
      }
    }
    out.unsafe_periods += unsafe;
  }
  out.min_distance = best;
  return out;
}

}  // namespace fmpc::sim
