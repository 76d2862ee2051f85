// Uniform hash grid over the x-y plane for neighbourhood queries (internal to sim/). Built once
// per step from the positions in O(n); a query visits the cells overlapping a disk. Buffers grow
// only when the number of points does, so steady-state builds do not allocate.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

namespace fmpc::sim::detail {

class Grid2 {
 public:
  //! Sorts `points` (their x, y) into square cells of side `cell` [m] (> 0, finite).
  void build(std::span<const Eigen::Vector3d> points, double cell) {
    const size_t n = points.size();
    cell_ = cell;
    inv_ = 1.0 / cell;
    size_t table = 16;
    while (table < 2 * n) table <<= 1;
    mask_ = table - 1;
    start_.assign(table + 1, 0);  // no allocation once sized
    cx_.resize(n);
    cy_.resize(n);
    bucket_.resize(n);
    items_.resize(n);
    for (size_t i = 0; i < n; ++i) {
      cx_[i] = coord(points[i].x());
      cy_[i] = coord(points[i].y());
      bucket_[i] = hash(cx_[i], cy_[i]);
      ++start_[bucket_[i] + 1];
    }
    for (size_t b = 0; b < table; ++b) start_[b + 1] += start_[b];
    fill_.assign(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < n; ++i) items_[fill_[bucket_[i]]++] = static_cast<std::uint32_t>(i);
    points_ = n;
  }

  //! Calls f(j) once for every point j whose cell overlaps the square [p - r, p + r] (a superset
  //! of the points within distance r of p in the plane); the caller filters by distance.
  template <class F>
  void query(const Eigen::Vector3d& p, double r, F&& f) const {
    const std::int64_t x0 = coord(p.x() - r), x1 = coord(p.x() + r);
    const std::int64_t y0 = coord(p.y() - r), y1 = coord(p.y() + r);
    if (!std::isfinite(r) || (x1 - x0 + 1) * (y1 - y0 + 1) > static_cast<std::int64_t>(points_)) {
      for (size_t j = 0; j < points_; ++j) f(static_cast<int>(j));
      return;
    }
    for (std::int64_t gx = x0; gx <= x1; ++gx)
      for (std::int64_t gy = y0; gy <= y1; ++gy) {
        const std::uint32_t b = hash(gx, gy);
        for (std::uint32_t s = start_[b]; s < start_[b + 1]; ++s) {
          const std::uint32_t j = items_[s];
          if (cx_[j] == gx && cy_[j] == gy) f(static_cast<int>(j));  // skip other cells in the bucket
        }
      }
  }

 private:
  std::int64_t coord(double v) const { return static_cast<std::int64_t>(std::floor(v * inv_)); }
  std::uint32_t hash(std::int64_t x, std::int64_t y) const {
    const std::uint64_t h = static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull ^ static_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4Full;
    return static_cast<std::uint32_t>((h ^ (h >> 29)) & mask_);
  }

  double cell_ = 1.0, inv_ = 1.0;
  size_t mask_ = 15, points_ = 0;
  std::vector<std::uint32_t> start_, fill_, items_, bucket_;
  std::vector<std::int64_t> cx_, cy_;
};

}  // namespace fmpc::sim::detail
