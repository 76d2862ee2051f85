// qp::kkt_residual against residuals worked out by hand (kkt.hpp gives the scaling), and on the
// solver's answer to the same small QP.
#include <fmpc/qp/kkt.hpp>
#include <fmpc/qp/solver.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace fmpc::qp::test {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// min (x1 - 1)^2 + (x2 - 2)^2 (H = 2I, f = (-2, -4)) s.t. x1 + x2 <= 2, 0 <= x1, 0 <= x2 <= 1.5.
struct Small {
  Eigen::MatrixXd H = 2.0 * Eigen::MatrixXd::Identity(2, 2);
  Eigen::VectorXd f = Eigen::Vector2d(-2.0, -4.0);
  Eigen::VectorXd lb = Eigen::Vector2d(0.0, 0.0);
  Eigen::VectorXd ub = Eigen::Vector2d(kInf, 1.5);
  Eigen::MatrixXd A = Eigen::RowVector2d(1.0, 1.0);
  Eigen::VectorXd b = Eigen::VectorXd::Constant(1, 2.0);
};

TEST(KktResidual, MatchesTheHandComputedResidualsOfAPoint) {
  const Small p;
  // x = (1, 1.5), lambda = 0.25, mu = (0, 0.5) (x2 at its upper bound).
  // Hx + f = (0, -1), A'lambda = (0.25, 0.25): Hx + f + mu + A'lambda = (0.25, -0.25); scale
  // 1 + max(|Hx| 3, |f| 4, 0.25, 0.5) = 5. Row: a'x - b = 0.5 over rs = sqrt(2) * 2.5 + 2.
  // Multiplier scale 1 + 0.5; complementarity 0.25 * 0.5 / (1.5 rs); x2's slack to 1.5 is 0.
  const Eigen::Vector2d x(1.0, 1.5), mu(0.0, 0.5);
  const Eigen::VectorXd lambda = Eigen::VectorXd::Constant(1, 0.25);
  const KktResidual k = kkt_residual(p.H, p.f, p.lb, p.ub, p.A, p.b, x, mu, lambda);
  const double rs = std::sqrt(2.0) * 2.5 + 2.0;
  EXPECT_DOUBLE_EQ(k.stationarity, 0.25 / 5.0);
  EXPECT_DOUBLE_EQ(k.primal, 0.5 / rs);
  EXPECT_DOUBLE_EQ(k.dual, 0.0);
  EXPECT_DOUBLE_EQ(k.complementarity, 0.25 * 0.5 / (1.5 * rs));
  EXPECT_DOUBLE_EQ(k.max(), 0.5 / rs);
}

TEST(KktResidual, MultiplierOnAMissingBoundIsDualInfeasibleNotInfinite) {
  const Small p;
  // mu1 = 0.3 > 0 pushes x1 against an upper bound it does not have (ub1 = inf): dual 0.3 / (1 + 0.3).
  // mu2 = -0.2 < 0 at x2's lower bound 0 with x2 = 1: complementarity 0.2 * 1 / (1.3 * (1 + 1.5 + 1.5)).
  // A negative lambda: dual max(0.3, 0.1) / 1.3.
  const Eigen::Vector2d x(0.5, 1.0), mu(0.3, -0.2);
  const Eigen::VectorXd lambda = Eigen::VectorXd::Constant(1, -0.1);
  const KktResidual k = kkt_residual(p.H, p.f, p.lb, p.ub, p.A, p.b, x, mu, lambda);
  EXPECT_TRUE(std::isfinite(k.max()));
  EXPECT_DOUBLE_EQ(k.dual, 0.3 / 1.3);
  const double rs = std::sqrt(2.0) * 2.0 + 2.0;  // xs = 1 + 1
  const double row = 0.1 * 0.5 / (1.3 * rs);      // |lambda| (b - a'x) = 0.1 * 0.5
  const double bound = 0.2 * 1.0 / (1.3 * (2.0 + 1.5));
  EXPECT_DOUBLE_EQ(k.complementarity, std::max(row, bound));
  EXPECT_DOUBLE_EQ(k.primal, 0.0);
}

TEST(KktResidual, TheSolversOptimumHasResidualsAtRounding) {
  // The optimum: the projection of (1, 2) onto x1 + x2 <= 2 is (0.5, 1.5), on x2's upper bound
  // too (degenerate: lambda = 1, mu2 = 0), objective (0.5^2 + 0.5^2) - 5 = -4.5.
  const Small p;
  Solver s(2, 1);
  ASSERT_EQ(s.solve(p.H, p.f, p.lb, p.ub, p.A, p.b), Status::kOptimal);
  EXPECT_NEAR(s.x()(0), 0.5, 1e-15);
  EXPECT_NEAR(s.x()(1), 1.5, 1e-15);
  EXPECT_NEAR(s.objective(), -4.5, 1e-14);
  EXPECT_LT(kkt_residual(p.H, p.f, p.lb, p.ub, p.A, p.b, s).max(), 1e-14);
}

}  // namespace
}  // namespace fmpc::qp::test
