// KKT residuals of a QP solution, each relative to the problem's scale (fmpc::qp, Eigen only).
// Used by `fmpc bench qp` and anyone who wants to check a solution from another solver.
#pragma once

#include <fmpc/qp/solver.hpp>

#include <Eigen/Core>
#include <algorithm>

namespace fmpc::qp {

//! Relative KKT residuals of (x, mu, lambda) for min 1/2 x'Hx + f'x s.t. lb <= x <= ub, A x <= b.
struct KktResidual {
  double stationarity = 0;     //!< |Hx + f + mu + A'lambda|_inf / (1 + max of the terms' norms)
  double primal = 0;           //!< max violation of a row or bound / (|a_j| (1 + |x|_inf) + |b_j|)
  double dual = 0;             //!< max negative part of lambda, and mu of the wrong sign, / (1 + |multipliers|_inf)
  double complementarity = 0;  //!< max |multiplier * slack|, relative as above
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
