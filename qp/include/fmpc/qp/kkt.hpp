// KKT residuals of a QP solution, each relative to the problem's scale (fmpc::qp, Eigen only).
// Used by `fmpc bench qp` and anyone who wants to check a solution from another solver.
#pragma once

#include <fmpc/qp/solver.hpp>

#include <Eigen/Core>
#include <algorithm>

namespace fmpc::qp {

//! Relative KKT residuals of (x, mu, lambda) for min 1/2 x'Hx + f'x s.t. lb <= x <= ub, A x <= b.
//! With xs = 1 + |x|_inf, row scale rs_j = |a_j|_2 xs + |b_j|, bound scale bs_i = xs + the
//! largest finite |lb_i|, |ub_i| (0 if none) and multiplier scale ls = 1 + max(|lambda|_inf, |mu|_inf):
struct KktResidual {
  //! |Hx + f + mu + A'lambda|_inf / (1 + max(|Hx|_inf, |f|_inf, |A'lambda|_inf, |mu|_inf))
  double stationarity = 0;
  //! max over rows of max(0, a_j'x - b_j) / rs_j and over bounds of max(0, lb_i - x_i, x_i - ub_i) / bs_i
  double primal = 0;
  //! max of max(0, -lambda_j) / ls and |mu_i| / ls where mu_i pushes against a bound that is
  //! infinite (mu_i > 0 with ub_i = +inf, mu_i < 0 with lb_i = -inf)
  double dual = 0;
  //! max of |lambda_j (b_j - a_j'x)| / (ls rs_j) and |mu_i (bound - x_i)| / (ls bs_i), the
  //! bound being ub_i for mu_i > 0 and lb_i for mu_i < 0 (finite ones; the others count as dual)
  double complementarity = 0;
  double max() const { return std::max({stationarity, primal, dual, complementarity}); }
};

//! mu (n): bound multipliers, > 0 at the upper bound, < 0 at the lower bound; lambda (m) >= 0.
KktResidual kkt_residual(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& f,
                         const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                         const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                         const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& mu,
                         const Eigen::Ref<const Eigen::VectorXd>& lambda);

//! Residual of the solver's last solution (x(), bound_multipliers(), constraint_multipliers()).
KktResidual kkt_residual(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& f,
                         const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                         const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                         const Solver& solver);

}  // namespace fmpc::qp
