// Test oracles for the QP solver: random problem generators (some with an optimum known by
// construction), KKT residuals relative to the problem's scale, and exact brute-force
// enumeration of active sets for tiny problems.
#pragma once

#include <fmpc/qp/solver.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <vector>

namespace fmpc::qp::test {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Problem {
  Eigen::MatrixXd H;   // (n x n)
  Eigen::VectorXd f;   // (n)
  Eigen::VectorXd lb;  // (n)
  Eigen::VectorXd ub;  // (n)
  Eigen::MatrixXd A;   // (m x n)
  Eigen::VectorXd b;   // (m)
  int n() const { return static_cast<int>(H.rows()); }
  int m() const { return static_cast<int>(b.size()); }
  double objective(const Eigen::VectorXd& x) const { return 0.5 * x.dot(H * x) + f.dot(x); }
};

//! Seed for a test: FMPC_TEST_SEED from the environment, else the given default.
inline std::uint64_t test_seed(std::uint64_t fallback) {
  if (const char* s = std::getenv("FMPC_TEST_SEED")) return std::strtoull(s, nullptr, 10);
  return fallback;
}

//! A generator seeded by test_seed(fallback), its seed printed (so that a failure can be replayed).
inline std::mt19937_64 seeded_rng(std::uint64_t fallback) {
  const std::uint64_t seed = test_seed(fallback);
  std::printf("seed %llu (FMPC_TEST_SEED to replay)\n", static_cast<unsigned long long>(seed));
  return std::mt19937_64(seed);
}

//! Random orthogonal matrix (n x n) from the QR factorisation of a Gaussian matrix.
inline Eigen::MatrixXd random_orthogonal(int n, std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Eigen::MatrixXd M(n, n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) M(i, j) = g(rng);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(M);
  return qr.householderQ() * Eigen::MatrixXd::Identity(n, n);
}

//! Symmetric positive definite matrix with condition number cond and eigenvalues spread
//! log-uniformly, times scale.
inline Eigen::MatrixXd random_spd(int n, double cond, double scale, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Eigen::VectorXd eig(n);
  for (int i = 0; i < n; ++i) eig(i) = std::pow(cond, uni(rng));
  eig(0) = 1.0;
  if (n > 1) eig(n - 1) = cond;
  const Eigen::MatrixXd Q = random_orthogonal(n, rng);
  Eigen::MatrixXd H = scale * Q * eig.asDiagonal() * Q.transpose();
  return 0.5 * (H + H.transpose());
}

//! KKT residuals of (x, multipliers) for p, each relative to the problem's scale.
struct Kkt {
  double stationarity = 0, primal = 0, dual = 0, complementarity = 0;
  double max() const { return std::max({stationarity, primal, dual, complementarity}); }
};

//! mu (n): bound multipliers, > 0 at upper, < 0 at lower; lambda (m) >= 0.
//! Stationarity: H x + f + mu + A' lambda = 0.
inline Kkt kkt(const Problem& p, const Eigen::VectorXd& x, const Eigen::VectorXd& mu, const Eigen::VectorXd& lambda) {
  Kkt k;
  const int n = p.n(), m = p.m();
  const double xs = 1.0 + x.lpNorm<Eigen::Infinity>();
  Eigen::VectorXd g = p.H * x + p.f;
  Eigen::VectorXd atl = m > 0 ? Eigen::VectorXd(p.A.transpose() * lambda) : Eigen::VectorXd::Zero(n);
  const double gscale = 1.0 + std::max({(p.H * x).lpNorm<Eigen::Infinity>(), p.f.lpNorm<Eigen::Infinity>(),
                                        atl.lpNorm<Eigen::Infinity>(), mu.lpNorm<Eigen::Infinity>()});
  k.stationarity = (g + mu + atl).lpNorm<Eigen::Infinity>() / gscale;
  const double lscale = 1.0 + std::max(lambda.size() ? lambda.lpNorm<Eigen::Infinity>() : 0.0, mu.lpNorm<Eigen::Infinity>());
  for (int j = 0; j < m; ++j) {
    const double an = p.A.row(j).norm();
    const double rs = an * xs + std::abs(p.b(j));
    const double slack = p.b(j) - p.A.row(j).dot(x);
    k.primal = std::max(k.primal, std::max(0.0, -slack) / rs);
    k.dual = std::max(k.dual, std::max(0.0, -lambda(j)) / lscale);
    k.complementarity = std::max(k.complementarity, std::abs(lambda(j) * slack) / (lscale * rs));
  }
  for (int i = 0; i < n; ++i) {
    const double lo = p.lb(i), hi = p.ub(i);
    const double bs = xs + std::max(std::isfinite(lo) ? std::abs(lo) : 0.0, std::isfinite(hi) ? std::abs(hi) : 0.0);
    k.primal = std::max(k.primal, std::max(0.0, lo - x(i)) / bs);
    k.primal = std::max(k.primal, std::max(0.0, x(i) - hi) / bs);
    if (mu(i) > 0) {
      const double c = std::isfinite(hi) ? mu(i) * (hi - x(i)) : kInf;
      k.complementarity = std::max(k.complementarity, std::abs(c) / (lscale * bs));
    } else if (mu(i) < 0) {
      const double c = std::isfinite(lo) ? -mu(i) * (x(i) - lo) : kInf;
      k.complementarity = std::max(k.complementarity, std::abs(c) / (lscale * bs));
    }
  }
  return k;
}

inline Kkt kkt(const Problem& p, const Solver& s) {
  return kkt(p, s.x(), s.bound_multipliers(), s.constraint_multipliers());
}

inline Status solve(Solver& s, const Problem& p, bool warm = false) {
  return s.solve(p.H, p.f, p.lb, p.ub, p.A, p.b, warm);
}

//! Brute force for tiny problems: every subset (size <= n) of rows and finite bounds taken as
//! equalities; the primal-feasible candidate of least objective is the optimum (the optimum of a
//! strictly convex QP is the equality-constrained optimum of some linearly independent subset of
//! its active constraints). Returns false if no candidate is feasible (the QP is infeasible).
inline bool brute_force(const Problem& p, Eigen::VectorXd& xbest, double& objbest, double feas_tol = 1e-9) {
  const int n = p.n(), m = p.m();
  // All constraints as rows g' x <= h.
  std::vector<Eigen::VectorXd> G;
  std::vector<double> h;
  for (int j = 0; j < m; ++j) {
    G.push_back(p.A.row(j).transpose());
    h.push_back(p.b(j));
  }
  for (int i = 0; i < n; ++i) {
    if (std::isfinite(p.ub(i))) {
      G.push_back(Eigen::VectorXd::Unit(n, i));
      h.push_back(p.ub(i));
    }
    if (std::isfinite(p.lb(i))) {
      G.push_back(-Eigen::VectorXd::Unit(n, i));
      h.push_back(-p.lb(i));
    }
  }
  const int total = static_cast<int>(G.size());
  bool found = false;
  objbest = kInf;
  std::vector<int> idx;
  // Enumerate subsets by bitmask (total <= 16).
  for (std::uint32_t mask = 0; mask < (1u << total); ++mask) {
    const int k = __builtin_popcount(mask);
    if (k > n) continue;
    idx.clear();
    for (int j = 0; j < total; ++j)
      if (mask & (1u << j)) idx.push_back(j);
    Eigen::MatrixXd N(k, n);
    Eigen::VectorXd c(k);
    for (int r = 0; r < k; ++r) {
      N.row(r) = G[static_cast<size_t>(idx[static_cast<size_t>(r)])].transpose();
      c(r) = h[static_cast<size_t>(idx[static_cast<size_t>(r)])];
    }
    if (k > 0) {
      Eigen::FullPivLU<Eigen::MatrixXd> lu(N);
      lu.setThreshold(1e-10);
      if (lu.rank() < k) continue;
    }
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + k, n + k);
    K.topLeftCorner(n, n) = p.H;
    K.topRightCorner(n, k) = N.transpose();
    K.bottomLeftCorner(k, n) = N;
    Eigen::VectorXd rhs(n + k);
    rhs.head(n) = -p.f;
    rhs.tail(k) = c;
    const Eigen::VectorXd sol = K.fullPivLu().solve(rhs);
    const Eigen::VectorXd x = sol.head(n);
    bool feasible = true;
    const double xs = 1.0 + x.lpNorm<Eigen::Infinity>();
    for (int j = 0; j < total && feasible; ++j)
      if (G[static_cast<size_t>(j)].dot(x) - h[static_cast<size_t>(j)] >
          feas_tol * (xs * G[static_cast<size_t>(j)].norm() + std::abs(h[static_cast<size_t>(j)])))
        feasible = false;
    if (!feasible) continue;
    const double o = p.objective(x);
    if (o < objbest) {
      objbest = o;
      xbest = x;
      found = true;
    }
  }
  return found;
}

//! A problem whose optimum x* is known by construction: a chosen set of rows and bounds is
//! active at x* with multipliers drawn positive (or zero for degenerate ones), the others strictly
//! inactive; f = -(H x* + A' lambda + mu) makes (x*, lambda, mu) a KKT point, hence the optimum.
struct KnownProblem {
  Problem p;
  Eigen::VectorXd xstar;
  double objstar = 0;
};

struct KnownOptions {
  int n = 10, m = 20;
  double cond = 1e2;
  double active_fraction = 0.3;    //!< of min(n, m) rows made active
  double degenerate_fraction = 0;  //!< of the active rows with a zero multiplier
  double bound_active_fraction = 0.2;  //!< of the variables at a bound
  double parallel_fraction = 0;    //!< of rows replaced by near-parallel copies of others
  double scale = 1.0;              //!< magnitude of H
  double parallel_eps = 1e-7;      //!< perturbation of the near-parallel copies
  double row_scale_decades = 0;    //!< rows of A scaled by 10^U(-d, d)
};

inline KnownProblem known_problem(const KnownOptions& o, std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const int n = o.n, m = o.m;
  KnownProblem kp;
  Problem& p = kp.p;
  p.H = random_spd(n, o.cond, o.scale, rng);
  kp.xstar = Eigen::VectorXd::NullaryExpr(n, [&] { return g(rng); });
  // Bounds: some variables at lb or ub, the others strictly inside or free.
  p.lb.resize(n);
  p.ub.resize(n);
  Eigen::VectorXd mu = Eigen::VectorXd::Zero(n);
  std::vector<char> bound_active(static_cast<size_t>(n), 0);
  for (int i = 0; i < n; ++i) {
    const double r = uni(rng);
    if (r < o.bound_active_fraction) {
      bound_active[static_cast<size_t>(i)] = 1;
      if (uni(rng) < 0.5) {
        p.lb(i) = kp.xstar(i);
        p.ub(i) = kp.xstar(i) + 0.5 + uni(rng);
        mu(i) = -(0.1 + uni(rng)) * o.scale;
      } else {
        p.ub(i) = kp.xstar(i);
        p.lb(i) = uni(rng) < 0.3 ? -kInf : kp.xstar(i) - 0.5 - uni(rng);
        mu(i) = (0.1 + uni(rng)) * o.scale;
      }
    } else if (r < 0.7) {
      p.lb(i) = kp.xstar(i) - 0.1 - uni(rng);
      p.ub(i) = kp.xstar(i) + 0.1 + uni(rng);
    } else {
      p.lb(i) = -kInf;
      p.ub(i) = kInf;
    }
  }
  int nb = 0;
  for (char c : bound_active) nb += c;
  // Rows: the active ones must stay linearly independent together with the active bounds for the
  // multipliers to be unique, but x* is the optimum regardless; allow up to n - nb active rows.
  p.A.resize(m, n);
  p.b.resize(m);
  Eigen::VectorXd lambda = Eigen::VectorXd::Zero(m);
  const int max_active = std::max(0, std::min(m, n - nb));
  const int n_active = std::min(max_active, static_cast<int>(std::lround(o.active_fraction * std::min(n, m))));
  for (int j = 0; j < m; ++j) {
    for (int i = 0; i < n; ++i) p.A(j, i) = g(rng);
    if (j > 0 && uni(rng) < o.parallel_fraction) {
      // Near-parallel copy of an earlier row (exact copy half the time).
      std::uniform_int_distribution<int> pick(0, j - 1);
      const int src = pick(rng);
      p.A.row(j) = p.A.row(src) * (0.5 + uni(rng));
      if (uni(rng) < 0.5)
        for (int i = 0; i < n; ++i) p.A(j, i) += o.parallel_eps * g(rng) * p.A.row(src).norm() / std::sqrt(n);
    }
    if (o.row_scale_decades > 0) p.A.row(j) *= std::pow(10.0, o.row_scale_decades * (2.0 * uni(rng) - 1.0));
    const double ax = p.A.row(j).dot(kp.xstar);
    if (j < n_active) {
      p.b(j) = ax;
      lambda(j) = uni(rng) < o.degenerate_fraction ? 0.0 : (0.1 + uni(rng)) * o.scale;
    } else {
      p.b(j) = ax + (uni(rng) < o.degenerate_fraction ? 0.0 : 0.05 + uni(rng));
    }
  }
  p.f = -(p.H * kp.xstar + (m > 0 ? Eigen::VectorXd(p.A.transpose() * lambda) : Eigen::VectorXd::Zero(n)) + mu);
  kp.objstar = p.objective(kp.xstar);
  return kp;
}

//! A general random QP (optimum unknown): feasible by construction through a point xf, with the
//! unconstrained optimum pushed outside so that a varied number of constraints becomes active.
inline Problem random_problem(int n, int m, double cond, std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Problem p;
  p.H = random_spd(n, cond, std::pow(10.0, 4.0 * uni(rng) - 2.0), rng);
  const Eigen::VectorXd xf = Eigen::VectorXd::NullaryExpr(n, [&] { return g(rng); });
  const double push = std::pow(10.0, 3.0 * uni(rng) - 1.0);
  p.f = Eigen::VectorXd::NullaryExpr(n, [&] { return push * g(rng); }).cwiseProduct(p.H.diagonal());
  p.lb.resize(n);
  p.ub.resize(n);
  const double bounded = uni(rng);
  for (int i = 0; i < n; ++i) {
    if (uni(rng) < bounded) {
      p.lb(i) = uni(rng) < 0.2 ? -kInf : xf(i) - uni(rng) * 2.0;
      p.ub(i) = uni(rng) < 0.2 ? kInf : xf(i) + uni(rng) * 2.0;
    } else {
      p.lb(i) = -kInf;
      p.ub(i) = kInf;
    }
  }
  p.A.resize(m, n);
  p.b.resize(m);
  const double tight = uni(rng);
  for (int j = 0; j < m; ++j) {
    for (int i = 0; i < n; ++i) p.A(j, i) = g(rng);
    p.A.row(j) *= std::pow(10.0, 2.0 * uni(rng) - 1.0);
    p.b(j) = p.A.row(j).dot(xf) + (uni(rng) < tight ? 0.0 : uni(rng)) * p.A.row(j).norm();
  }
  return p;
}

}  // namespace fmpc::qp::test
