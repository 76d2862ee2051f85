// The cell certificate's emptiness test (polygon_verdict) against an independent exact oracle:
// Fourier-Motzkin elimination of x, which leaves an interval for y (empty iff the polygon is), on
// random polygons whose answer is clear by a margin; and the degenerate cases a false "empty"
// would hide in: a single-point polygon, three lines through one point, a thin sliver, nearly
// parallel rows.
#include <fmpc/mpc/polygon.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

namespace fmpc {
namespace {

struct Rows {
  std::vector<Eigen::Vector2d> a;
  std::vector<double> b;
  void add(double ax, double ay, double bb) {
    a.emplace_back(ax, ay);
    b.push_back(bb);
  }
  void box(double lo, double hi) {
    add(1, 0, hi);
    add(-1, 0, -lo);
    add(0, 1, hi);
    add(0, -1, -lo);
  }
  PolygonVerdict verdict() const { return polygon_verdict(a, b); }
};

// Fourier-Motzkin: y's interval [lo, hi] after eliminating x; the polygon is empty iff lo > hi.
// Returns hi - lo (negative: empty), exact up to rounding.
double fm_width(const Rows& r) {
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  auto bound_y = [&](double ay, double bb) {  // ay y <= bb
    if (ay > 0) hi = std::min(hi, bb / ay);
    else if (ay < 0) lo = std::max(lo, bb / ay);
    else if (bb < 0) lo = std::numeric_limits<double>::infinity();  // 0 <= bb false: empty
  };
  const size_t k = r.a.size();
  for (size_t i = 0; i < k; ++i)
    if (r.a[i].x() == 0.0) bound_y(r.a[i].y(), r.b[i]);
  for (size_t i = 0; i < k; ++i) {
    if (!(r.a[i].x() > 0)) continue;
    for (size_t j = 0; j < k; ++j) {
      if (!(r.a[j].x() < 0)) continue;
      // x <= (b_i - a_iy y) / a_ix and x >= (b_j - a_jy y) / a_jx, a_jx < 0: combine.
      const double pi = r.a[i].x(), pj = -r.a[j].x();
      bound_y(r.a[i].y() / pi + r.a[j].y() / pj, r.b[i] / pi + r.b[j] / pj);
    }
  }
  return hi - lo;
}

TEST(Polygon, AgreesWithFourierMotzkinOnRandomPolygons) {
  const unsigned seed = 20261214;
  std::printf("seed %u\n", seed);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0), angle(0.0, 2.0 * M_PI);
  int empty = 0, nonempty = 0, unsure = 0, skipped = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    Rows r;
    r.box(-3.0, 3.0);
    const int extra = 1 + trial % 7;
    for (int e = 0; e < extra; ++e) {
      const double th = angle(rng);
      r.add(std::cos(th), std::sin(th), 1.5 * u(rng));  // half-planes near the origin: often empty
    }
    const double w = fm_width(r);
    if (std::abs(w) < 1e-3) {  // too close to call for a floating-point oracle
      ++skipped;
      continue;
    }
    const PolygonVerdict v = r.verdict();
    if (v == PolygonVerdict::kUnsure) {
      ++unsure;
      continue;
    }
    EXPECT_EQ(v == PolygonVerdict::kEmpty, w < 0) << "trial " << trial << " width " << w;
    (w < 0 ? empty : nonempty) += 1;
  }
  std::printf("%d empty, %d nonempty, %d unsure, %d too close to call\n", empty, nonempty, unsure, skipped);
  EXPECT_GT(empty, 500);  // both answers well exercised
  EXPECT_GT(nonempty, 500);
  EXPECT_LT(unsure, 200);
}

TEST(Polygon, DegenerateCellsAreNeverCalledEmpty) {
  {
    Rows r;  // a single point: x <= 0, y <= 0, -x - y <= 0 (three lines through the origin)
    r.box(-1, 1);
    r.add(1, 0, 0);
    r.add(0, 1, 0);
    r.add(-1, -1, 0);
    EXPECT_EQ(r.verdict(), PolygonVerdict::kNonempty);
  }
  {
    Rows r;  // four lines through (0.3, -0.2), a point
    r.box(-1, 1);
    const Eigen::Vector2d p(0.3, -0.2);
    for (double th : {0.1, 1.9, 3.5, 5.0}) {
      const Eigen::Vector2d n(std::cos(th), std::sin(th));
      r.add(n.x(), n.y(), n.dot(p));
    }
    EXPECT_EQ(r.verdict(), PolygonVerdict::kNonempty);
  }
  {
    Rows r;  // a sliver 1e-7 wide: 0 <= x <= 1e-7
    r.box(-1, 1);
    r.add(1, 0, 1e-7);
    r.add(-1, 0, 0);
    EXPECT_EQ(r.verdict(), PolygonVerdict::kNonempty);
  }
  {
    Rows r;  // a sliver at an angle, 1e-8 thick
    r.box(-1, 1);
    const Eigen::Vector2d n = Eigen::Vector2d(1, 2).normalized();
    r.add(n.x(), n.y(), 0.1 + 1e-8);
    r.add(-n.x(), -n.y(), -0.1);
    EXPECT_EQ(r.verdict(), PolygonVerdict::kNonempty);
  }
  {
    Rows r;  // nearly parallel rows: no verdict rather than a fragile one
    r.box(-1, 1);
    r.add(1, 0, 0.5);
    r.add(-1, 1e-8, -0.6);
    EXPECT_EQ(r.verdict(), PolygonVerdict::kUnsure);
  }
}

TEST(Polygon, ClearlyEmptyCellsAreCalledEmpty) {
  {
    Rows r;  // x <= -1e-3 and x >= 0
    r.box(-1, 1);
    r.add(1, 0, -1e-3);
    r.add(-1, 0, 0);
    EXPECT_EQ(r.verdict(), PolygonVerdict::kEmpty);
  }
  {
    Rows r;  // three half-planes facing outwards from a triangle: x + y <= -1, -x <= -0.5, -y <= -0.5
    r.box(-2, 2);
    r.add(1, 1, -1);
    r.add(-1, 0, -0.5);
    r.add(0, -1, -0.5);
    EXPECT_EQ(r.verdict(), PolygonVerdict::kEmpty);
  }
  {
    Rows r;  // outside the box: x >= 5 in a box of half-width 3
    r.box(-3, 3);
    r.add(-1, 0, -5);
    EXPECT_EQ(r.verdict(), PolygonVerdict::kEmpty);
  }
}

}  // namespace
}  // namespace fmpc
