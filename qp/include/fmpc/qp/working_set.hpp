// fmpc::qp working-set methods: the optimum of a QP from a guessed working set, checked as a
// whole, for a caller that holds the factor of H and its rows implicitly. Owns: the routine and
// the interface through which rows are given (RowSource). Uses: qp::dense. Used by: mpc (the
// controller's remembered active sets) and qp::Solver (a set given to Solver::set_warm_start).
//
//   minimise 1/2 x'Hx + f'x  subject to  lb <= x <= ub,  a_r'x <= b_r  (rows of a RowSource)
//
// with H = L L' given by its Cholesky factor and the unconstrained optimum x_unc = -H^-1 f. On a
// working set W (rows as equalities with normals N and right-hand sides c, bounds fixing their
// variables B; F the free ones) the equality-constrained optimum is, on F,
//     x_F = xr_F - H_FF^-1 N_F y,   (N_F' H_FF^-1 N_F) y = N' xr - c,
// with xr the optimum over F with x_B fixed (xr_F = x_unc_F - H_FF^-1 H_FB (x_B - x_unc_B)),
// computed as V = L_FF^-1 N_F, S = V'V (Cholesky), x_F = xr_F - L_FF^-T V y. The multiplier of a
// fixed bound is the stationarity residual (H x + f + N y)_i with f = -H x_unc (a lower bound
// +, an upper one -). It is the optimum of the whole QP when every KKT condition holds: every
// multiplier >= 0 (dual) and every bound and row outside W satisfied (primal); stationarity and
// complementarity hold by construction. Rounds (primal-dual active-set steps): negative
// multipliers leave W, violated bounds and rows join it.
#pragma once

#include <fmpc/qp/solver.hpp>

#include <Eigen/Core>
#include <span>
#include <vector>

namespace fmpc::qp {

//! Receives the rows a RowSource finds violated (RowSource::violated).
class RowVisitor {
 public:
  virtual void operator()(int row) = 0;

 protected:
  ~RowVisitor() = default;
};

//! Rows a_r'x <= b_r given implicitly: a normal is written only when asked for (a member of a
//! working set), and the check of every row at a point is the source's own (it may use the
//! structure of its rows, e.g. predicted positions, and screen whole groups of rows at once).
class RowSource {
 public:
  //! Writes a_r (n values) into a and returns b_r.
  virtual double normal(int row, double* a) = 0;
  //! Calls visit(r) for the rows violated at x (n values) by more than `tolerance` relative to
  //! the row's own scale (the source says which scale, e.g. 1 + |b_r|). A source may name only
  //! the most violated row of a group of rows that screen each other.
  virtual void violated(const double* x, double tolerance, RowVisitor& visit) = 0;

 protected:
  ~RowSource() = default;
};

//! The routine's tolerances (one set, in qp::Settings: guess_*).
//! Workspace for up to max_n variables; setup is the only call that allocates.
class WorkingSet {
 public:
  explicit WorkingSet(int max_n);

  //! The optimum from the working set `guess` (at most n members are taken; rows index `rows`,
  //! bounds with an infinite value are skipped). l: the lower-triangular factor of H (n x n,
  //! column-major, leading dimension ldl), inv_diag its 1 / L(j, j) (as qp::dense::cholesky
  //! writes them); x_unc = -H^-1 f (n); lb, ub (n). Bound members are eliminated: their variables
  //! B are fixed at the bound and the rows work over the free variables F, with the factor of H_FF
  //! (the leading block of L when F = 0..nf-1; L's rows and columns F when no fixed variable
  //! couples into a free one through L; otherwise H_FF = L_F L_F' factored). Up to
  //! settings.guess_rounds rounds; the tolerances are settings.guess_primal_tolerance (bounds:
  //! relative to 1 + |bound|; rows: passed to the source), settings.guess_dual_tolerance
  //! (multipliers, relative to 1 + their max) and settings.guess_pivot (a squared pivot of S not
  //! above it times S_kk: the row depends on the earlier ones or on the fixed variables). In the
  //! first round after the free set changed a dependent row leaves (if it is consistent with the
  //! rest it holds at the solution, multiplier 0; if not, it is found violated and the rounds
  //! end); otherwise a dependent row ends them. The rounds also end, false, on a non-finite normal
  //! or point, a violated member, a violated row dropped as dependent, or no convergence.
  //! True: x() is the optimum, members() / multipliers() its working set.
  bool solve(const double* l, int ldl, const double* inv_diag, int n, const double* x_unc, const double* lb,
             const double* ub, RowSource& rows, std::span<const ActiveConstraint> guess, const Settings& settings);

  //! The working set after solve(): the eliminated bounds by variable index, then the members of
  //! S (rows and the other bounds) in the order they were given or joined.
  std::span<const ActiveConstraint> members() const { return members_; }
  //! The multipliers (>= -tolerance) of members(), entry by entry.
  const double* multipliers() const { return y_out_.data(); }
  //! The last point computed (n): the optimum after a true return.
  const double* x() const { return x_.data(); }
  //! Members that joined or left (the active-set changes of the rounds).
  int changes() const { return changes_; }

 private:
  class Visitor;
  //! The problem of one solve() call.
  struct Problem {
    const double* l;
    int ldl;
    const double* inv_diag;
    int n;
    const double* x_unc;
    const double* lb;
    const double* ub;
    RowSource* rows;
    const Settings* settings;
  };
  void place_bounds(const Problem& p);
  bool eliminate(const Problem& p);
  void add_columns(const Problem& p, int first, int nr);
  int factor_schur(const Problem& p, bool may_drop, int nr);
  bool point(const Problem& p, int nr);
  void bound_multipliers(const Problem& p, int nr);
  void drop_negative(const Problem& p, int nr, Visitor& visit);
  void write_members(int n, int nr);
  //! (capacity max_n) the members in S: the rows, and the bounds unless they are eliminated
  std::vector<ActiveConstraint> schur_;
  std::vector<ActiveConstraint> dropped_;  //!< (capacity max_n) members dropped as dependent this round
  std::vector<ActiveConstraint> members_;  //!< (capacity max_n) the working set handed out
  std::vector<signed char> side_;          //!< (max_n) 0 free, -1 fixed at its lower bound, +1 at its upper one
  std::vector<int> order_;                 //!< (max_n) the free variables ascending, then the fixed ones
  int nf_ = 0;                             //!< free variables (order_[0..nf_))
  bool eliminating_ = false;               //!< bound members are fixed (side_), not members of S
  //! (max_n x max_n) one column per row member: rows 0..nf-1 V = L_FF^-1 a_F, rows nf..n-1 a_B
  //! (row-major: dense::forward_rows)
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> v_;
  Eigen::MatrixXd s_;       //!< (max_n x max_n) the Schur complement N' H_FF^-1 N = V'V, then its factor
  Eigen::MatrixXd lff_;     //!< (max_n x max_n) the factor of H_FF when it is not L's leading block
  const double* lf_ = nullptr;      //!< the factor of H_FF in use (l or lff_)
  const double* lf_inv_ = nullptr;  //!< its 1 / diagonal
  int ldf_ = 0;                     //!< its leading dimension
  const double* xr_ptr_ = nullptr;  //!< the reduced unconstrained optimum (x_unc itself, or xr_)
  //! (max_n) residuals at the reduced unconstrained optimum, multipliers, scratch, point, a
  //! normal, 1 / diag of the factor of S and of lff_, the reduced unconstrained optimum (x_F on F,
  //! the bounds on B), multipliers of the fixed bounds (order_[nf..n)), multipliers handed out,
  //! H (x - x_unc)
  Eigen::VectorXd r_, y_, t_, x_, a_, s_inv_, lff_inv_, xr_, ub_y_, y_out_, hd_;
  int changes_ = 0;
};

}  // namespace fmpc::qp
