// fmpc::qp: a dense convex quadratic-programming solver (dual active set, Goldfarb-Idnani family).
// Owns: the QP solver and its workspace. Uses: Eigen only. Used by: mpc, apps, bench.
//
//   minimise   1/2 x'Hx + f'x
//   subject to lb <= x <= ub        (n bounds; +-infinity for none)
//              A x <= b             (m general inequalities)
//
// Method (Goldfarb & Idnani 1983, "A numerically stable dual method for solving strictly convex
// quadratic programs"): start at the unconstrained optimum x0 = -H^-1 f, repeatedly add the most
// violated constraint, taking full or partial steps in primal and dual space, dropping a
// constraint whenever its multiplier would turn negative. The factorisation is kept as
// J = L^-T Q (n x n, H = L L') and the upper triangle R (q x q) of L^-1 N = Q [R; 0], with N the
// normals of the q active constraints; both are updated by Givens rotations. Bounds are handled
// as constraints whose normals are unit vectors: J'e_i is a row of J, so they cost O(n), not
// O(n^2), per use.
//
// Setup (the constructor) is the only call that allocates; solve(), prepare() and
// solve_prepared() never allocate, whatever the sizes. The accessors x(), bound_multipliers()
// and constraint_multipliers() fill their vectors lazily when called, resizing them (an
// allocation) only when n or m differs from the last time they were called; solution() is a
// view into the workspace that never allocates.
//
// Fast path for a constant Hessian (the MPC case): prepare(H) or prepare_factor(L) once, then
// solve_prepared(f, lb, ub, A, b) per step: no Cholesky, and when the unconstrained optimum is
// feasible the cost is two triangular products plus one pass over the constraints.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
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
  // Guessed working sets checked by qp::WorkingSet (working_set.hpp): the controller's remembered
  // sets and the set given to set_warm_start() (docs/qp.md). Stricter than `tolerance`, so that
  // an accepted guess is the dual method's optimum to rounding.
  int guess_rounds = 8;                  //!< primal-dual rounds before the guess is given up
  double guess_primal_tolerance = 1e-10; //!< rows and bounds, relative to 1 + |b| (rows: as the source scales them)
  double guess_dual_tolerance = 1e-9;    //!< multipliers, relative to 1 + max |y|
  double guess_pivot = 1e-12;            //!< a Schur pivot L_kk^2 not above this times S_kk: dependent member
  //! Throws std::invalid_argument naming the field and its value.
  void validate() const;
};

//! One member of an active (working) set: row `index` of A, or the lower / upper bound of
//! variable `index`.
struct ActiveConstraint {
  enum class Kind : std::int8_t { kRow, kLower, kUpper };
  Kind kind = Kind::kRow;
  int index = 0;
  bool operator==(const ActiveConstraint&) const = default;
};

// The solver's public interface is deliberately small; the implementation may add members.
class Solver {
 public:
  //! Workspace for up to max_n variables and max_m general constraints. Throws
  //! std::invalid_argument if max_n < 1, max_m < 0 or the settings are invalid.
  Solver(int max_n, int max_m, Settings settings = {});
  ~Solver();
  Solver(Solver&&) noexcept;
  Solver& operator=(Solver&&) noexcept;

  //! Solves the QP. H (n x n) symmetric, f (n), lb/ub (n), A (m x n), b (m); m may be 0.
  //! If warm_start is true, the active set of the previous solve (same n) is tried first, and
  //! an H bit for bit the one factored by the previous solve() (a receding-horizon sequence with
  //! constant weights) keeps that factor and its inverse (O(n^2) to compare, no O(n^3) work; the
  //! same bits as factoring again). Otherwise factors H (O(n^3)); H is left prepared for
  //! solve_prepared().
  //! Invalid input: n < 1 or n > max_n, m > max_m, mismatched sizes, NaN/inf in H, f, A, b,
  //! NaN in lb/ub, lb > ub, lb = +inf, ub = -inf, or H not symmetric (relative 1e-8).
  Status solve(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& f,
               const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
               const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
               bool warm_start = false);

  //! Factors a constant Hessian H (n x n, symmetric positive definite) once, for solve_prepared().
  //! Returns kOptimal on success, kNonConvex or kInvalidInput otherwise (then nothing is prepared).
  //! Allocates nothing; O(n^3).
  Status prepare(const Eigen::Ref<const Eigen::MatrixXd>& H);
  //! Same as prepare(H) with H = L L' given by its lower-triangular Cholesky factor L (n x n);
  //! the strict upper triangle of L is ignored. O(n^2): the inverse factor (O(n^3)) is formed
  //! by the first solve that needs it, and kept for the later ones.
  Status prepare_factor(const Eigen::Ref<const Eigen::MatrixXd>& L);
  //! Solves the QP with the Hessian given to the last prepare(), prepare_factor() or solve().
  //! f (n) with n the prepared size, other arguments as for solve(). kInvalidInput if nothing
  //! is prepared.
  Status solve_prepared(const Eigen::Ref<const Eigen::VectorXd>& f, const Eigen::Ref<const Eigen::VectorXd>& lb,
                        const Eigen::Ref<const Eigen::VectorXd>& ub, const Eigen::Ref<const Eigen::MatrixXd>& A,
                        const Eigen::Ref<const Eigen::VectorXd>& b, bool warm_start = false);

  //! Replaces the working set that the next warm-started solve tries first (for example the
  //! previous step's set shifted by one step). At most max_n entries are kept; entries out of
  //! range or linearly dependent in the next problem are skipped. The next warm-started solve
  //! first checks the set as a whole (qp::WorkingSet): the equality-constrained optimum on it
  //! and every KKT condition, with up to Settings::guess_rounds primal-dual active-set rounds
  //! (violated rows and bounds join, negative multipliers leave); if they hold, that is the
  //! optimum and the solve returns at once (iterations() = the changes made). Otherwise the dual
  //! method starts from the set as before. Either way the result is the optimum of the QP.
  void set_warm_start(std::span<const ActiveConstraint> active);

  const Eigen::VectorXd& x() const;                 //!< primal solution (n)
  //! The primal solution (n) as a view into the workspace: no copy, no allocation ever; valid
  //! until the next call that solves or prepares.
  Eigen::Map<const Eigen::VectorXd> solution() const;
  const Eigen::VectorXd& bound_multipliers() const; //!< (n): > 0 at upper bound, < 0 at lower bound
  const Eigen::VectorXd& constraint_multipliers() const;  //!< (m), >= 0
  //! Stationarity: H x + f + bound_multipliers() + A' constraint_multipliers() = 0.
  double objective() const;                         //!< 1/2 x'Hx + f'x at x()
  int iterations() const;                           //!< active-set changes of the last solve
  int active_count() const;                         //!< bounds and constraints active at x()
  //! The active set at x() (active_count() entries), in the order the solver added them.
  std::span<const ActiveConstraint> active_set() const;
  //! The multipliers (>= 0) of active_set(), entry by entry, as a view: no allocation ever.
  Eigen::Map<const Eigen::VectorXd> active_multipliers() const;
  int max_n() const;  //!< workspace size (variables)
  int max_m() const;  //!< workspace size (general constraints)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fmpc::qp
