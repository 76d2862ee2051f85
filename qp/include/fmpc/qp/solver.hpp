// fmpc::qp: a dense convex quadratic-programming solver (dual active set, Goldfarb-Idnani family).
// Owns: the QP solver and its workspace. Uses: Eigen only. Used by: mpc.
//
//   minimise   1/2 x'Hx + f'x
//   subject to lb <= x <= ub        (n bounds; +-infinity for none)
//              A x <= b             (m general inequalities)
//
// Setup (the constructor) is the only call that allocates; solve() reuses the workspace.
#pragma once

#include <Eigen/Core>
#include <string>

namespace fmpc::qp {

//! Outcome of a solve. The solution vector is always finite, whatever the status.
enum class Status {
  kOptimal,         //!< KKT conditions hold to tolerance
  kInfeasible,      //!< the constraints have no common point (dual unbounded)
  kIterationLimit,  //!< max_iterations reached; x is the last primal iterate
  kNonConvex,       //!< H is not (numerically) positive definite
  kInvalidInput,    //!< sizes beyond the workspace, NaN or infinity in H, f, A or b, lb > ub
};
const char* to_string(Status status);

struct Settings {
  int max_iterations = 0;        //!< active-set changes per solve; 0 means 5 * (n + m) + 10
  double tolerance = 1e-9;       //!< primal feasibility and dual-sign tolerance (relative to row scale)
  //! Throws std::invalid_argument naming the field and its value.
  void validate() const;
};

// The solver's public interface is deliberately small; the implementation may add members.
class Solver {
 public:
  //! Workspace for up to max_n variables and max_m general constraints.
  Solver(int max_n, int max_m, Settings settings = {});

  //! Solves the QP. H (n x n) symmetric, f (n), lb/ub (n), A (m x n), b (m); m may be 0.
  //! If warm_start is true, the active set of the previous solve (same n) is tried first.
  Status solve(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& f,
               const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
               const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
               bool warm_start = false);

  const Eigen::VectorXd& x() const;                 //!< primal solution (n)
  const Eigen::VectorXd& bound_multipliers() const; //!< (n): > 0 at upper bound, < 0 at lower bound
  const Eigen::VectorXd& constraint_multipliers() const;  //!< (m), >= 0
  double objective() const;                         //!< 1/2 x'Hx + f'x at x()
  int iterations() const;                           //!< active-set changes of the last solve
  int active_count() const;                         //!< bounds and constraints active at x()

 private:
  struct Impl;
  // Implementation detail (members) belong to the implementer; see solver.cpp.
};

}  // namespace fmpc::qp
