// fmpc::qp working-set methods: the optimum of a QP from a guessed working set, checked as a
// whole, for a caller that holds the factor of H and its rows implicitly. Owns: the routine and
// the interface through which rows are given (RowSource). Uses: qp::dense. Used by: mpc (the
// controller's remembered active sets). The solver's own check of a set given to
// Solver::set_warm_start eliminates fixed bounds instead (docs/qp.md says why it is separate).
//
//   minimise 1/2 x'Hx + f'x  subject to  lb <= x <= ub,  a_r'x <= b_r  (rows of a RowSource)
//
// with H = L L' given by its Cholesky factor and the unconstrained optimum x_unc = -H^-1 f. On a
// working set W (rows as equalities, bounds fixed; normals N, right-hand sides c; a lower bound is
// the row -x_i <= -lb_i, an upper one x_i <= ub_i) the equality-constrained optimum is
//     x = x_unc - H^-1 N y,   (N' H^-1 N) y = N' x_unc - c,
// computed as V = L^-1 N, S = V'V (Cholesky), x = x_unc - L^-T V y. It is the optimum of the
// whole QP when every KKT condition holds: y >= 0 (dual) and every bound and row outside W
// satisfied (primal); stationarity and complementarity hold by construction. Rounds
// (primal-dual active-set steps): negative multipliers leave W, violated bounds and rows join it.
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
  //! writes them); x_unc = -H^-1 f (n); lb, ub (n). Up to settings.guess_rounds rounds; the
  //! tolerances are settings.guess_primal_tolerance (bounds: relative to 1 + |bound|; rows: passed
  //! to the source), settings.guess_dual_tolerance (multipliers, relative to 1 + max |y|) and
  //! settings.guess_pivot (a squared pivot of S not above it times S_kk: the member depends on the
  //! earlier ones). In the first round a dependent member leaves (if its row is consistent with the
  //! rest it holds at the solution, multiplier 0; if not, it is found violated and the rounds end);
  //! in later rounds a dependent member ends them. The rounds also end, false, on a non-finite
  //! normal or point, a violated member, a violated row dropped as dependent, or no convergence.
  //! True: x() is the optimum, members() / multipliers() its working set.
  bool solve(const double* l, int ldl, const double* inv_diag, int n, const double* x_unc, const double* lb,
             const double* ub, RowSource& rows, std::span<const ActiveConstraint> guess, const Settings& settings);

  std::span<const ActiveConstraint> members() const { return members_; }
  //! y (>= -tolerance) of members(), entry by entry.
  const double* multipliers() const { return y_.data(); }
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
  void add_columns(const Problem& p, int first, int nw);
  int factor_schur(const Problem& p, int round, int nw);
  bool point(const Problem& p, int nw);
  void drop_negative(const Problem& p, int nw, Visitor& visit);
  std::vector<ActiveConstraint> members_;  //!< (capacity max_n) the working set
  std::vector<ActiveConstraint> dropped_;  //!< (capacity max_n) members dropped as dependent this round
  //! (max_n x max_n) V = L^-1 N, one column per member (row-major: dense::forward_rows)
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> v_;
  Eigen::MatrixXd s_;       //!< (max_n x max_n) the Schur complement N' H^-1 N = V'V, then its factor
  Eigen::VectorXd s_inv_;   //!< (max_n) 1 / diag of the factor of S
  Eigen::VectorXd r_, y_, t_, x_, a_;  //!< (max_n) residuals at x_unc, multipliers, scratch, point, a normal
  int changes_ = 0;
};

}  // namespace fmpc::qp
