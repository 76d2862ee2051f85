#include <fmpc/qp/kkt.hpp>

#include <cmath>

namespace fmpc::qp {

KktResidual kkt_residual(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& f,
                         const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                         const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                         const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& mu,
                         const Eigen::Ref<const Eigen::VectorXd>& lambda) {
  KktResidual k;
  const Eigen::Index n = x.size(), m = b.size();
  const double xs = 1.0 + x.lpNorm<Eigen::Infinity>();
  const Eigen::VectorXd hx = H * x;
  const Eigen::VectorXd atl = m > 0 ? Eigen::VectorXd(A.transpose() * lambda) : Eigen::VectorXd::Zero(n);
  const double gscale = 1.0 + std::max({hx.lpNorm<Eigen::Infinity>(), f.lpNorm<Eigen::Infinity>(),
                                        atl.lpNorm<Eigen::Infinity>(), mu.lpNorm<Eigen::Infinity>()});
  k.stationarity = (hx + f + mu + atl).lpNorm<Eigen::Infinity>() / gscale;
  const double lscale = 1.0 + std::max(m > 0 ? lambda.lpNorm<Eigen::Infinity>() : 0.0, mu.lpNorm<Eigen::Infinity>());
  for (Eigen::Index j = 0; j < m; ++j) {
    const double rs = A.row(j).norm() * xs + std::abs(b(j));
    const double slack = b(j) - A.row(j).dot(x);
    k.primal = std::max(k.primal, std::max(0.0, -slack) / rs);
    k.dual = std::max(k.dual, std::max(0.0, -lambda(j)) / lscale);
    k.complementarity = std::max(k.complementarity, std::abs(lambda(j) * slack) / (lscale * rs));
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    const double lo = lb(i), hi = ub(i);
    const double bs = xs + std::max(std::isfinite(lo) ? std::abs(lo) : 0.0, std::isfinite(hi) ? std::abs(hi) : 0.0);
    k.primal = std::max(k.primal, std::max({0.0, lo - x(i), x(i) - hi}) / bs);
    // mu > 0 pushes x_i down (its upper bound), mu < 0 up (its lower bound). A multiplier on a
    // bound that does not exist is dual infeasible (relative as lambda's sign), not an infinite
    // product with its slack.
    const double bound = mu(i) > 0.0 ? hi : mu(i) < 0.0 ? lo : 0.0;
    if (mu(i) == 0.0) continue;
    if (!std::isfinite(bound)) {
      k.dual = std::max(k.dual, std::abs(mu(i)) / lscale);
      continue;
    }
    k.complementarity = std::max(k.complementarity, std::abs(mu(i) * (bound - x(i))) / (lscale * bs));
  }
  return k;
}

KktResidual kkt_residual(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& f,
                         const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                         const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                         const Solver& solver) {
  return kkt_residual(H, f, lb, ub, A, b, solver.x(), solver.bound_multipliers(), solver.constraint_multipliers());
}

}  // namespace fmpc::qp
