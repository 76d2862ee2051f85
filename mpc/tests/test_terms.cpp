// The QP's building blocks against the paper's closed forms and finite differences.
#include <fmpc/mpc/terms.hpp>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>

namespace fmpc::terms {
namespace {

constexpr unsigned kSeed = 20240611;

Eigen::VectorXd random_vector(int n, std::mt19937& rng, double scale = 1.0) {
  std::uniform_real_distribution<double> u(-scale, scale);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v(i) = u(rng);
  return v;
}

// Stacked (3Hp) <-> (3 x Hp) columns.
Eigen::Matrix3Xd columns(const Eigen::VectorXd& v) { return Eigen::Map<const Eigen::Matrix3Xd>(v.data(), 3, v.size() / 3); }
Eigen::VectorXd stacked(const Eigen::Matrix3Xd& m) { return Eigen::Map<const Eigen::VectorXd>(m.data(), m.size()); }

TEST(Horizon, MatchesDensePredictionMatricesOfA4) {
  // Both ends of a plan: the last input held to Hp (Eq. 8, the paper's) and at rest after Hu
  // (the robust formulation's, issue 13).
  std::mt19937 rng(kSeed);
  for (bool rest : {false, true})
  for (auto [hp, hu] : {std::pair{15, 10}, std::pair{5, 5}, std::pair{7, 1}, std::pair{25, 10}}) {
    const Horizon h(hp, hu, 0.1, rest);
    const Eigen::MatrixXd PU = dense_pu(h);
    const Eigen::VectorXd U = random_vector(3 * hu, rng);
    const Eigen::Vector3d x0(0.3, -1.0, 2.0);
    Eigen::Matrix3Xd X(3, hp);
    h.positions(x0, U, X);
    // Eq. 8 by hand: u'(k+q) = u_q for q < Hu, then u_{Hu-1} held or 0.
    Eigen::Vector3d x = x0;
    for (int t = 0; t < hp; ++t) {
      const Eigen::Vector3d u = t < hu ? Eigen::Vector3d(U.segment<3>(3 * t)) : rest ? Eigen::Vector3d::Zero() : Eigen::Vector3d(U.segment<3>(3 * (hu - 1)));
      x += 0.1 * u;
      EXPECT_LT((X.col(t) - x).norm(), 1e-12) << "Hp " << hp << " Hu " << hu << " rest " << rest << " t " << t;
    }
    // Eq. A.3: P_X x0 + P_U U with P_X = 1 (x) I3.
    const Eigen::VectorXd expected = Eigen::VectorXd(PU * U) + x0.replicate(hp, 1);
    EXPECT_LT((stacked(X) - expected).norm(), 1e-12) << "Hp " << hp << " Hu " << hu;
    // P_U' v.
    const Eigen::VectorXd v = random_vector(3 * hp, rng);
    Eigen::VectorXd out(3 * hu);
    h.transpose_apply(columns(v), out, 1.0, false);
    EXPECT_LT((out - PU.transpose() * v).norm(), 1e-12);
    // The unscaled sums: P_U' v / T, and scaled by (scale T) equal to transpose_apply bit for bit
    // (the controller computes them once per pair for the soft term and the hard row).
    Eigen::VectorXd sums(3 * hu), scaled(3 * hu);
    h.transpose_sums(columns(v), sums);
    EXPECT_LT((h.period * sums - PU.transpose() * v).norm(), 1e-12);
    for (double scale : {1.0, 2.0 / hp, 0.37}) {
      h.transpose_apply(columns(v), scaled, scale, false);
      EXPECT_EQ(Eigen::VectorXd((scale * h.period) * sums), scaled) << "scale " << scale;
    }
    // sum_t (l_t l_t') (x) M_t against the dense product P_U' blockdiag(M_t) P_U / T^2.
    Eigen::Matrix3Xd M(3, 3 * hp), suffix(3, 3 * hp);
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(3 * hp, 3 * hp);
    for (int t = 0; t < hp; ++t) {
      const Eigen::Matrix3d A = Eigen::Matrix3d::Random();
      M.block<3, 3>(0, 3 * t) = A;
      B.block<3, 3>(3 * t, 3 * t) = A;
    }
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3 * hu, 3 * hu);
    h.add_kron_blocks(M, 1.0, H, suffix);
    EXPECT_LT((H - PU.transpose() * B * PU).norm(), 1e-12);
    EXPECT_LT((h.ltl * h.period * h.period - (PU.transpose() * PU).block(0, 0, 3 * hu, 3 * hu)(Eigen::seq(0, Eigen::last, 3), Eigen::seq(0, Eigen::last, 3))).norm(), 1e-12);
  }
}

// Eq. 23: exact squared average distance as a function of U.
double average_sq(const Horizon& h, const Eigen::Vector3d& x0, const Eigen::Matrix3Xd& Y, const Eigen::Vector3d& mask,
                  const Eigen::VectorXd& U) {
  Eigen::Matrix3Xd X(3, h.hp);
  h.positions(x0, U, X);
  double s = 0;
  for (int t = 0; t < h.hp; ++t) s += mask.cwiseProduct(X.col(t) - Y.col(t)).squaredNorm();
  return s / h.hp;
}

TEST(Eq24, LinearisationMatchesEq23AtZeroAndItsGradient) {
  std::mt19937 rng(kSeed + 1);
  const Horizon h(15, 10, 0.1);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d x0 = random_vector(3, rng, 2.0);
    const Eigen::Matrix3Xd Y = columns(random_vector(3 * h.hp, rng, 2.0));
    const Eigen::Vector3d mask = Eigen::Vector3d::Ones();
    Eigen::Matrix3Xd e0(3, h.hp);
    for (int t = 0; t < h.hp; ++t) e0.col(t) = x0 - Y.col(t);
    Eigen::VectorXd grad(3 * h.hu);
    const double v = linearised_average_distance(h, e0, grad);
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(3 * h.hu);
    EXPECT_NEAR(v, average_sq(h, x0, Y, mask, zero), 1e-12);
    for (int i = 0; i < 3 * h.hu; ++i) {
      Eigen::VectorXd p = zero, m = zero;
      const double step = 1e-6;
      p(i) += step;
      m(i) -= step;
      const double fd = (average_sq(h, x0, Y, mask, p) - average_sq(h, x0, Y, mask, m)) / (2 * step);
      EXPECT_NEAR(grad(i), fd, 1e-7 * (1 + std::abs(fd)));
    }
  }
}

struct SoftCase {
  Limit kind;
  double range;  // inf = paper
  bool planar;
};

// Exact soft term rho(delta(U)) on the averaged distance (Eq. 19, 26, 30).
double exact_averaged(const Horizon& h, const SoftCase& c, const Eigen::Vector3d& x0, const Eigen::Matrix3Xd& Y,
                      const Eigen::Vector3d& mask, double limit, double gain, const Eigen::VectorXd& U) {
  const double delta = std::sqrt(average_sq(h, x0, Y, mask, U));
  return limit_potential(c.kind, delta, limit, gain, c.range, 0.0).value;
}

Eigen::VectorXd fd_gradient(const std::function<double(const Eigen::VectorXd&)>& fn, const Eigen::VectorXd& U, double step) {
  Eigen::VectorXd g(U.size());
  for (int i = 0; i < U.size(); ++i) {
    Eigen::VectorXd p = U, m = U;
    p(i) += step;
    m(i) -= step;
    g(i) = (fn(p) - fn(m)) / (2 * step);
  }
  return g;
}

Eigen::MatrixXd fd_hessian(const std::function<double(const Eigen::VectorXd&)>& fn, const Eigen::VectorXd& U, double step) {
  const int n = static_cast<int>(U.size());
  Eigen::MatrixXd Hm(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      auto at = [&](double a, double b) {
        Eigen::VectorXd v = U;
        v(i) += a;
        v(j) += b;
        return fn(v);
      };
      Hm(i, j) = (at(step, step) - at(step, -step) - at(-step, step) + at(-step, -step)) / (4 * step * step);
    }
  return Hm;
}

TEST(AveragedSoft, GradientAndHessianAgainstFiniteDifferencesOfTheExactPotential) {
  std::mt19937 rng(kSeed + 2);
  const Horizon h(8, 5, 0.1);
  const double D = 0.5, E = 3.0, gain = 2.0;
  int checked_exact = 0;
  for (SoftCase c : {SoftCase{Limit::kCollision, INFINITY, false}, SoftCase{Limit::kCollision, INFINITY, true},
                     SoftCase{Limit::kCollision, 0.8, true}, SoftCase{Limit::kConnectivity, INFINITY, false},
                     SoftCase{Limit::kConnectivity, 0.8, false}}) {
    const double limit = c.kind == Limit::kCollision ? D : E;
    const Eigen::Vector3d mask = c.planar ? Eigen::Vector3d(1, 1, 0) : Eigen::Vector3d(1, 1, 1);
    for (int trial = 0; trial < 12; ++trial) {
      // A distance inside the potential's range and outside the limit.
      const double target = c.kind == Limit::kCollision ? D + 0.1 + 0.6 * std::abs(random_vector(1, rng)(0))
                                                        : E - 0.1 - 0.6 * std::abs(random_vector(1, rng)(0));
      const Eigen::Vector3d x0 = random_vector(3, rng);
      Eigen::Vector3d dir = mask.cwiseProduct(random_vector(3, rng));
      dir.normalize();
      Eigen::Matrix3Xd Y(3, h.hp);
      for (int t = 0; t < h.hp; ++t) Y.col(t) = x0 - target * dir + 0.05 * mask.cwiseProduct(random_vector(3, rng));
      Eigen::Matrix3Xd e0(3, h.hp);
      for (int t = 0; t < h.hp; ++t) e0.col(t) = mask.cwiseProduct(x0 - Y.col(t));
      const int n = 3 * h.hu;
      Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
      Eigen::VectorXd f = Eigen::VectorXd::Zero(n), grad(n);
      const QuadraticModel qm = add_averaged_soft(h, c.kind, e0, mask, limit, gain, c.range, 0.05, H, f, grad);
      if (!qm.active) continue;
      auto fn = [&](const Eigen::VectorXd& U) { return exact_averaged(h, c, x0, Y, mask, limit, gain, U); };
      const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
      const Eigen::VectorXd g = fd_gradient(fn, zero, 1e-6);
      EXPECT_LT((f - g).norm(), 1e-5 * (1 + g.norm())) << "gradient, kind " << int(c.kind) << " delta " << qm.delta;
      // The exact Hessian = kept + dropped parts; kept alone when nothing is dropped (convex case).
      Eigen::MatrixXd dropped = (qm.rank1_exact - qm.rank1_kept) * grad * grad.transpose();
      const Eigen::MatrixXd PU = dense_pu(h);
      Eigen::MatrixXd Pm = PU;
      for (int r = 0; r < Pm.rows(); ++r) Pm.row(r) *= mask(r % 3);
      dropped += (qm.pp_exact - qm.pp_kept) * PU.transpose() * Pm / h.hp;
      const Eigen::MatrixXd Hfd = fd_hessian(fn, zero, 1e-4);
      EXPECT_LT((H + dropped - Hfd).norm(), 1e-4 * (1 + Hfd.norm())) << "Hessian, kind " << int(c.kind);
      if (dropped.norm() == 0.0) {
        EXPECT_LT((H - Hfd).norm(), 1e-4 * (1 + Hfd.norm()));
        ++checked_exact;
      }
      // Paper's Eq. 27-28 (collision) / 31-32 (connectivity) in closed form, infinite range.
      if (std::isinf(c.range)) {
        const double d = qm.delta, L = limit;
        const double k = 2 * gain / (h.hp * d * std::pow(d - L, 3));
        Eigen::VectorXd pe(n);
        h.transpose_apply(e0, pe, 1.0, false);  // P_U' (P_X x - Y)
        EXPECT_LT((f - (-k * pe)).norm(), 1e-9 * (1 + f.norm()));
        const Eigen::MatrixXd eq28 = k * ((1.0 / (h.hp * d)) * (1.0 / d + 3.0 / (d - L)) * pe * pe.transpose() -
                                          PU.transpose() * Pm);
        EXPECT_LT((H + dropped - eq28).norm(), 1e-9 * (1 + eq28.norm()));
      }
    }
  }
  EXPECT_GT(checked_exact, 0);
}

TEST(AveragedSoft, SweepKeepsHessianDefiniteAndGradientPushingOut) {
  // delta from 0 to 2E: the QP Hessian 2 gamma I + soft part stays positive definite and the
  // linear term always pushes out of the violation (collision: away; connectivity: towards).
  const Horizon h(15, 10, 0.1);
  const double D = 0.5, E = 3.0;
  const int n = 3 * h.hu;
  for (double range : {std::numeric_limits<double>::infinity(), 0.5}) {
    for (Limit kind : {Limit::kCollision, Limit::kConnectivity}) {
      const double limit = kind == Limit::kCollision ? D : E;
      int active = 0;
      for (double delta = 0.0; delta <= 2 * E + 1e-9; delta += 0.01) {
        Eigen::Matrix3Xd e0(3, h.hp);
        for (int t = 0; t < h.hp; ++t) e0.col(t) = Eigen::Vector3d(delta, 0, 0);  // x_i - y along +x
        Eigen::MatrixXd H = 2.0 * Eigen::MatrixXd::Identity(n, n);
        Eigen::VectorXd f = Eigen::VectorXd::Zero(n), grad(n);
        const QuadraticModel qm = add_averaged_soft(h, kind, e0, Eigen::Vector3d(1, 1, 0), limit, 10.0, range, 0.05, H, f, grad);
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H - 2.0 * Eigen::MatrixXd::Identity(n, n));
        ASSERT_GE(es.eigenvalues().minCoeff(), -1e-9 * (1 + es.eigenvalues().maxCoeff())) << "delta " << delta;
        ASSERT_TRUE(H.allFinite() && f.allFinite());
        if (!qm.active) continue;
        ++active;
        // Descent direction -f moves the predicted x-positions (P_U (-f)) along +x for collision
        // (away from the other at -x), along -x for connectivity.
        Eigen::VectorXd step = -f;
        double dx = 0;
        for (int s = 0; s < h.hu; ++s) dx += step(3 * s) * h.lhat.col(s).sum();
        if (kind == Limit::kCollision)
          EXPECT_GT(dx, 0.0) << "collision pushes the wrong way at delta " << delta;
        else
          EXPECT_LT(dx, 0.0) << "connectivity pushes the wrong way at delta " << delta;
      }
      EXPECT_GT(active, 10);
    }
  }
}

TEST(PerStepSoft, ModelAgainstFiniteDifferencesAtTheLinearisationPoint) {
  std::mt19937 rng(kSeed + 3);
  const Horizon h(8, 5, 0.1);
  const int n = 3 * h.hu;
  for (Limit kind : {Limit::kCollision, Limit::kConnectivity}) {
    const double limit = kind == Limit::kCollision ? 0.5 : 3.0;
    const Eigen::Vector3d mask = kind == Limit::kCollision ? Eigen::Vector3d(1, 1, 0) : Eigen::Vector3d(1, 1, 1);
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::Vector3d x0 = random_vector(3, rng);
      const Eigen::VectorXd Ulin = random_vector(n, rng, 0.5);
      Eigen::Matrix3Xd Xlin(3, h.hp), Y(3, h.hp);
      h.positions(x0, Ulin, Xlin);
      for (int t = 0; t < h.hp; ++t) {
        Eigen::Vector3d dir = mask.cwiseProduct(random_vector(3, rng)).normalized();
        const double dist = kind == Limit::kCollision ? 0.6 + 0.3 * std::abs(dir(0)) : 2.6 + 0.3 * std::abs(dir(1));
        Y.col(t) = Xlin.col(t) - dist * dir;
      }
      Eigen::Matrix3Xd q = Eigen::Matrix3Xd::Zero(3, h.hp), M = Eigen::Matrix3Xd::Zero(3, 3 * h.hp),
                       dropped = Eigen::Matrix3Xd::Zero(3, 3 * h.hp), suffix(3, 3 * h.hp);
      const double scale = 1.0 / h.hp;
      const int active = accumulate_per_step_soft(kind, x0, Xlin, Y, mask, limit, 2.0, 0.5, 0.05, scale,
                                                  Eigen::Vector3d::UnitX(), q, M, &dropped);
      ASSERT_GT(active, 0);
      Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n), Hd = Eigen::MatrixXd::Zero(n, n);
      Eigen::VectorXd f(n);
      h.add_kron_blocks(M, 1.0, H, suffix);
      h.add_kron_blocks(dropped, 1.0, Hd, suffix);
      h.transpose_apply(q, f, 1.0, false);
      auto fn = [&](const Eigen::VectorXd& U) {
        Eigen::Matrix3Xd X(3, h.hp);
        h.positions(x0, U, X);
        double s = 0;
        for (int t = 0; t < h.hp; ++t)
          s += scale * limit_potential(kind, mask.cwiseProduct(X.col(t) - Y.col(t)).norm(), limit, 2.0, 0.5, 0.0).value;
        return s;
      };
      // The model's gradient at Ulin is exact: H Ulin + f.
      const Eigen::VectorXd g = fd_gradient(fn, Ulin, 1e-6);
      EXPECT_LT((H * Ulin + f - g).norm(), 1e-5 * (1 + g.norm()));
      const Eigen::MatrixXd Hfd = fd_hessian(fn, Ulin, 1e-4);
      EXPECT_LT((H + Hd - Hfd).norm(), 1e-4 * (1 + Hfd.norm()));
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
      EXPECT_GE(es.eigenvalues().minCoeff(), -1e-9 * (1 + es.eigenvalues().maxCoeff()));
    }
  }
}

TEST(Potential, RobustFadesC1ToZeroAndPaperIsEq26) {
  const double D = 0.5, k = 3.0, s = 0.5;
  // Paper: k / (delta - D)^2.
  EXPECT_DOUBLE_EQ(limit_potential(Limit::kCollision, 0.9, D, k, INFINITY, 0.0).value, k / (0.4 * 0.4));
  EXPECT_DOUBLE_EQ(limit_potential(Limit::kConnectivity, 2.0, 3.0, k, INFINITY, 0.0).value, k / 1.0);
  // Robust: zero beyond the range, value and slope -> 0 at the edge.
  EXPECT_EQ(limit_potential(Limit::kCollision, D + s + 1e-3, D, k, s, 0.0).value, 0.0);
  const Potential edge = limit_potential(Limit::kCollision, D + s - 1e-7, D, k, s, 0.0);
  EXPECT_LT(edge.value, 1e-10);
  EXPECT_LT(std::abs(edge.d1), 1e-5);
  // Derivatives by finite differences.
  for (double delta : {0.55, 0.7, 0.9}) {
    const double e = 1e-6;
    const Potential p = limit_potential(Limit::kCollision, delta, D, k, s, 0.0);
    const double fd1 = (limit_potential(Limit::kCollision, delta + e, D, k, s, 0.0).value -
                        limit_potential(Limit::kCollision, delta - e, D, k, s, 0.0).value) / (2 * e);
    const double fd2 = (limit_potential(Limit::kCollision, delta + e, D, k, s, 0.0).d1 -
                        limit_potential(Limit::kCollision, delta - e, D, k, s, 0.0).d1) / (2 * e);
    EXPECT_NEAR(p.d1, fd1, 1e-5 * (1 + std::abs(fd1)));
    EXPECT_NEAR(p.d2, fd2, 1e-4 * (1 + std::abs(fd2)));
  }
}

}  // namespace
}  // namespace fmpc::terms
