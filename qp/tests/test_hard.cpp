// Harder problems in the spirit of the dense positive-definite Maros-Meszaros QPs (issue 4 asks
// for n up to ~150, m up to ~1000, relative objective accuracy 1e-6 with default settings, and
// never a wrong "optimal"): optima known by construction with ill-conditioned H, large m, many
// active and degenerate constraints, near-parallel and badly scaled rows. Every "optimal" answer
// is also checked against a KKT certificate computed independently of the solver.
#include "qp_oracle.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <functional>

namespace fmpc::qp::test {
namespace {

struct Family {
  const char* name;
  KnownOptions options;
  int count;
  bool equalities = false;  //!< turn the active rows into equalities (pairs of opposite rows)
};

class HardProblems : public ::testing::TestWithParam<Family> {};

TEST_P(HardProblems, ObjectiveToRelative1e6AndKktCertificate) {
  const Family& fam = GetParam();
  const std::uint64_t seed = test_seed(101);
  std::printf("family %s, seed %llu\n", fam.name, static_cast<unsigned long long>(seed));
  std::mt19937_64 rng(seed);
  Solver solver(150, 1000);
  double worst_gap = 0.0, worst_kkt = 0.0;
  int worst_active = 0, iterations = 0;
  for (int t = 0; t < fam.count; ++t) {
    KnownProblem kp = known_problem(fam.options, rng);
    if (fam.equalities) {
      // Every active row becomes an equality: append its opposite inequality (x* stays the optimum).
      const int m = kp.p.m(), n = kp.p.n();
      std::vector<int> rows;
      for (int j = 0; j < m; ++j)
        if (std::abs(kp.p.A.row(j).dot(kp.xstar) - kp.p.b(j)) < 1e-12 * (1.0 + std::abs(kp.p.b(j)))) rows.push_back(j);
      kp.p.A.conservativeResize(m + static_cast<int>(rows.size()), n);
      kp.p.b.conservativeResize(m + static_cast<int>(rows.size()));
      for (size_t k = 0; k < rows.size(); ++k) {
        kp.p.A.row(m + static_cast<int>(k)) = -kp.p.A.row(rows[k]);
        kp.p.b(m + static_cast<int>(k)) = -kp.p.b(rows[k]);
      }
    }
    const Status st = solve(solver, kp.p);
    ASSERT_EQ(st, Status::kOptimal) << fam.name << " problem " << t << " after " << solver.iterations() << " iterations";
    const double gap = std::abs(solver.objective() - kp.objstar) / (1.0 + std::abs(kp.objstar));
    const Kkt k = kkt(kp.p, solver);
    worst_gap = std::max(worst_gap, gap);
    worst_kkt = std::max(worst_kkt, k.max());
    worst_active = std::max(worst_active, solver.active_count());
    iterations = std::max(iterations, solver.iterations());
    EXPECT_LT(gap, 1e-6) << fam.name << " problem " << t;
    EXPECT_LT(k.max(), 1e-7) << fam.name << " problem " << t << ": stationarity " << k.stationarity << " primal "
                             << k.primal << " dual " << k.dual << " complementarity " << k.complementarity;
  }
  std::printf("  worst relative objective gap %.3g, worst KKT %.3g, up to %d active, up to %d iterations\n",
              worst_gap, worst_kkt, worst_active, iterations);
}

KnownOptions opts(int n, int m, double cond, double active, double degenerate, double bounds, double parallel,
                  double parallel_eps = 1e-7, double row_decades = 0.0, double scale = 1.0) {
  KnownOptions o;
  o.n = n;
  o.m = m;
  o.cond = cond;
  o.active_fraction = active;
  o.degenerate_fraction = degenerate;
  o.bound_active_fraction = bounds;
  o.parallel_fraction = parallel;
  o.parallel_eps = parallel_eps;
  o.row_scale_decades = row_decades;
  o.scale = scale;
  return o;
}

INSTANTIATE_TEST_SUITE_P(
    MarosMeszarosLike, HardProblems,
    ::testing::Values(
        Family{"large_m", opts(150, 1000, 1e4, 0.5, 0.0, 0.1, 0.0), 8},
        Family{"ill_conditioned", opts(120, 400, 1e8, 0.6, 0.0, 0.2, 0.0), 10},
        Family{"very_ill_conditioned", opts(60, 200, 1e10, 0.5, 0.1, 0.2, 0.0), 10},
        Family{"fully_active_vertex", opts(60, 300, 1e5, 1.0, 0.3, 0.3, 0.0), 15},
        Family{"degenerate", opts(80, 600, 1e3, 0.8, 0.6, 0.2, 0.0), 10},
        Family{"near_parallel", opts(100, 800, 1e4, 0.5, 0.1, 0.1, 0.4, 1e-6), 8},
        Family{"nearly_dependent", opts(50, 400, 1e3, 0.7, 0.2, 0.1, 0.5, 1e-9), 10},
        Family{"badly_scaled", opts(100, 500, 1e6, 0.5, 0.1, 0.2, 0.1, 1e-7, 3.0, 1e3), 10},
        Family{"tiny_hessian", opts(40, 200, 1e6, 0.5, 0.1, 0.3, 0.0, 1e-7, 1.0, 1e-4), 20},
        Family{"bounds_only", opts(150, 0, 1e6, 0.0, 0.0, 0.9, 0.0), 20},
        Family{"equalities", opts(100, 450, 1e5, 0.6, 0.1, 0.2, 0.1), 10, true},
        Family{"equalities_full", opts(40, 80, 1e3, 1.0, 0.0, 0.0, 0.0), 20, true}),
    [](const ::testing::TestParamInfo<Family>& param_info) { return std::string(param_info.param.name); });

// Random problems at the largest sizes (optimum unknown): any "optimal" must carry a KKT
// certificate; infeasible ones must be infeasible (checked by Farkas construction).
TEST(HardProblems, LargeRandomHaveKktCertificate) {
  std::mt19937_64 rng(test_seed(103));
  Solver solver(150, 1000);
  for (int t = 0; t < 6; ++t) {
    const Problem p = random_problem(150 - 10 * t, 1000 - 100 * t, std::pow(10.0, 2 + t), rng);
    ASSERT_EQ(solve(solver, p), Status::kOptimal) << "problem " << t;
    EXPECT_LT(kkt(p, solver).max(), 1e-7) << "problem " << t;
  }
}

// Large problems made infeasible by one appended row a = -sum w_j a_j, b < -sum w_j b_j (a Farkas
// certificate with w > 0): the solver must say infeasible, never optimal.
TEST(HardProblems, LargeInfeasibleDetected) {
  std::mt19937_64 rng(test_seed(109));
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Solver solver(150, 1000);
  for (int t = 0; t < 8; ++t) {
    KnownProblem kp = known_problem(opts(60 + 10 * t, 300 + 80 * t, std::pow(10.0, t), 0.5, 0.2, 0.2, 0.1), rng);
    Problem& p = kp.p;
    const int m = p.m();
    Eigen::RowVectorXd a = Eigen::RowVectorXd::Zero(p.n());
    double wb = 0.0;
    for (int j = 0; j < 5 + t; ++j) {
      const int row = static_cast<int>(uni(rng) * m);
      const double w = 0.1 + uni(rng);
      a -= w * p.A.row(row);
      wb += w * p.b(row);
    }
    p.A.conservativeResize(m + 1, Eigen::NoChange);
    p.b.conservativeResize(m + 1);
    p.A.row(m) = a;
    p.b(m) = -wb - 1e-3 * (1.0 + std::abs(wb));
    EXPECT_EQ(solve(solver, p), Status::kInfeasible) << "problem " << t;
    EXPECT_TRUE(solver.x().allFinite());
  }
}

// A classical degenerate problem: the projection of a far point onto the simplex-like polytope
// {x >= 0, sum x <= 1, and many redundant cuts sum_{i in S} x_i <= 1}; the optimum is known.
TEST(HardProblems, ProjectionOntoSimplexWithRedundantCuts) {
  const int n = 100, m = 600;
  std::mt19937_64 rng(test_seed(107));
  std::uniform_int_distribution<int> pick(0, n - 1);
  Problem p;
  p.H = Eigen::MatrixXd::Identity(n, n);
  Eigen::VectorXd y = Eigen::VectorXd::LinSpaced(n, 1.0, 2.0);  // project y
  p.f = -y;
  p.lb = Eigen::VectorXd::Zero(n);
  p.ub = Eigen::VectorXd::Constant(n, kInf);
  p.A = Eigen::MatrixXd::Zero(m, n);
  p.b = Eigen::VectorXd::Ones(m);
  p.A.row(0).setOnes();
  for (int j = 1; j < m; ++j)
    for (int k = 0; k < 5; ++k) p.A(j, pick(rng)) = 1.0;  // subsets: implied by the first row
  // Exact projection onto the simplex {x >= 0, sum x <= 1}: x = max(y - tau, 0).
  Eigen::VectorXd s = y;
  std::sort(s.data(), s.data() + n, std::greater<double>());
  double cum = 0.0, tau = 0.0;
  for (int k = 0; k < n; ++k) {
    cum += s(k);
    const double t = (cum - 1.0) / (k + 1);
    if (s(k) - t > 0) tau = t;
  }
  const Eigen::VectorXd xstar = (y.array() - tau).max(0.0);
  Solver solver(n, m);
  ASSERT_EQ(solve(solver, p), Status::kOptimal);
  EXPECT_LT((solver.x() - xstar).lpNorm<Eigen::Infinity>(), 1e-10);
  EXPECT_LT(kkt(p, solver).max(), 1e-10);
}

}  // namespace
}  // namespace fmpc::qp::test
