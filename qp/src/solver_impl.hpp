// qp::Solver's workspace (struct Solver::Impl), private to qp/src: solver.cpp holds setup, the
// prepared factor and the outputs; dual.cpp the dual active-set method (Goldfarb & Idnani 1983)
// and its warm starts. Internally every constraint is written in the paper's form n'x >= c:
//   row j of A      (id j,         0 <= j < m):  n = -a_j,  c = -b_j
//   lower bound i   (id m + i,     0 <= i < n):  n =  e_i,  c =  lb_i
//   upper bound i   (id m + n + i, 0 <= i < n):  n = -e_i,  c = -ub_i
// and the multipliers u of the active ones satisfy H x + f = N u, u >= 0.
#pragma once

#include <fmpc/qp/cholesky.hpp>
#include <fmpc/qp/solver.hpp>
#include <fmpc/qp/working_set.hpp>

#include <cmath>
#include <limits>
#include <vector>

namespace fmpc::qp {


struct Solver::Impl {
  using MatrixXd = Eigen::MatrixXd;
  using VectorXd = Eigen::VectorXd;
  using MatRef = Eigen::Ref<const MatrixXd>;
  using VecRef = Eigen::Ref<const VectorXd>;
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  //! A new normal n is linearly dependent on the active ones if ||J2'n|| <= kDependent ||J'n||.
  static constexpr double kDependent = 1e-12;
  //! A Cholesky pivot must exceed kPivot times its diagonal entry of H (else: not PD).
  static constexpr double kPivot = 1e-13;
  //! |H - H'| <= kSymmetry max|H| entrywise, else invalid input.
  static constexpr double kSymmetry = 1e-8;

  int max_n, max_m;
  Settings settings;

  // The prepared Hessian: H = L L' (n x n), J0 = L^-T (upper triangular). n = 0: none.
  int n = 0;
  MatrixXd L;   // (max_n x max_n)
  MatrixXd J0;  // (max_n x max_n), valid if j0_ready
  bool j0_ready = false;
  //! J0 holds L^-T of the current L although j0_ready is false: prepare_factor() was given the
  //! factor it already held (a constant Hessian, step after step), so ensure_j() need not invert
  //! it again. j0_ready itself stays false until then, so every solve computes exactly what it
  //! did without this (the unconstrained optimum by L, the first constraint by the same J0).
  bool j0_cached = false;
  //! (max_n x max_n, not zeroed: untouched unless solve(H) runs) the H that L factors, when it was
  //! given to solve(H) (h_held); a warm solve(H) with the same bits keeps L and J0.
  MatrixXd H_held;
  bool h_held = false;

  // Working factorisation: J = L^-T Q (n x n), R (q x q upper triangular), q active constraints.
  MatrixXd J, R;  // (max_n x max_n)
  bool j_current = false;  // J holds a copy of J0 or its updates in this solve
  int q = 0;
  std::vector<int> act;          // (max_n) active ids, internal numbering
  std::vector<char> is_active;   // (max_m + 2 max_n)
  VectorXd u;                    // (max_n + 1) multipliers of the active set
  VectorXd x, x0, d, z, r, tmp;  // (max_n)
  VectorXd s;                    // (max_m) A x
  VectorXd rownorm;              // (max_m) ||a_j||, < 0 until computed in this solve

  // The problem of the current solve (valid inside solve_prepared only).
  int m = 0;
  const VecRef* f_ = nullptr;
  const VecRef* lb_ = nullptr;
  const VecRef* ub_ = nullptr;
  const MatRef* A_ = nullptr;
  const VecRef* b_ = nullptr;

  // Outputs.
  Status status = Status::kInvalidInput;
  int out_n = 0;                   // size of the solution held in x (and bmu)
  VectorXd bmu;                    // (max_n) bound multipliers of the solution
  mutable VectorXd x_out, bound_out;  // copies handed out by x() / bound_multipliers()
  mutable bool x_out_current = false, bound_out_current = false;
  mutable VectorXd cons_mult;
  mutable bool cons_mult_current = false;
  double obj = 0.0;
  int iterations = 0;
  int out_m = 0;
  std::vector<ActiveConstraint> active_out;  // (capacity max_n)
  std::vector<ActiveConstraint> warm;        // (capacity max_n)

  // A working set given by set_warm_start(), checked as a whole before the dual method starts.
  bool guess_given = false;
  WorkingSet guess;
  std::vector<ActiveConstraint> guess_in;  // (capacity max_n) the entries of `warm` in range
  VectorXd l_inv;                  // (max_n) 1 / L(j, j) of the prepared factor (qp::dense solves)

  Impl(int nmax, int mmax, Settings st)
      : max_n(nmax), max_m(mmax), settings(st),
        L(MatrixXd::Zero(nmax, nmax)), J0(MatrixXd::Zero(nmax, nmax)),
        J(MatrixXd::Zero(nmax, nmax)), R(MatrixXd::Zero(nmax, nmax)),
        act(static_cast<size_t>(nmax), 0), is_active(static_cast<size_t>(mmax + 2 * nmax), 0),
        u(VectorXd::Zero(nmax + 1)), x(VectorXd::Zero(nmax)), x0(VectorXd::Zero(nmax)),
        d(VectorXd::Zero(nmax)), z(VectorXd::Zero(nmax)), r(VectorXd::Zero(nmax)),
        tmp(VectorXd::Zero(nmax)), s(VectorXd::Zero(mmax)), rownorm(VectorXd::Zero(mmax)),
        bmu(VectorXd::Zero(nmax)), x_out(VectorXd::Zero(0)), bound_out(VectorXd::Zero(0)), guess(nmax),
        l_inv(VectorXd::Zero(nmax)) {
    active_out.reserve(static_cast<size_t>(nmax));
    warm.reserve(static_cast<size_t>(nmax));
    guess_in.reserve(static_cast<size_t>(nmax));
    H_held.resize(nmax, nmax);
  }

  // ---- dense kernels on the workspace (qp::dense, column-major, leading dimension max_n) ----
  int ld() const { return max_n; }
  //! y (rows) = A x for the current problem's A (m x n).
  void a_times(const double* xv, double* y) const {
    dense::multiply(A_->data(), static_cast<int>(A_->outerStride()), m, n, xv, y);
  }
  //! y (n) += J(:, c0..c0+k) v (k).
  void add_j_times(int c0, int k, const double* v, double* y) {
    if (k <= 0) return;
    dense::multiply(J.data() + static_cast<std::ptrdiff_t>(ld()) * c0, ld(), n, k, v, tmp.data());
    for (int i = 0; i < n; ++i) y[i] += tmp(i);
  }

  // ---- guessed working sets (dual.cpp) ----
  struct DenseRows;  //!< the rows of the current problem as qp::WorkingSet sees them
  //! The working set given by set_warm_start(), checked as a whole by qp::WorkingSet.
  bool try_guess();

  // ---- constraint access (internal >= form) ----
  double normal_dot(int id, const VectorXd& v) const {
    if (id < m) return -A_->row(id).dot(v.head(n));
    if (id < m + n) return v(id - m);
    return -v(id - m - n);
  }
  double rhs(int id) const {
    if (id < m) return -(*b_)(id);
    if (id < m + n) return (*lb_)(id - m);
    return -(*ub_)(id - m - n);
  }
  //! d = J' n_id (n).
  void compute_d(int id) {
    if (id < m) {
      tmp.head(n) = -A_->row(id).transpose();
      dense::multiply_transposed(J.data(), ld(), n, n, tmp.data(), d.data());
    } else if (id < m + n) {
      d.head(n) = J.row(id - m).head(n).transpose();
    } else {
      d.head(n) = -J.row(id - m - n).head(n).transpose();
    }
  }
  double row_norm(int j) {
    if (rownorm(j) < 0.0) rownorm(j) = A_->row(j).norm();
    return rownorm(j);
  }
  ActiveConstraint decode(int id) const {
    if (id < m) return {ActiveConstraint::Kind::kRow, id};
    if (id < m + n) return {ActiveConstraint::Kind::kLower, id - m};
    return {ActiveConstraint::Kind::kUpper, id - m - n};
  }
  //! Internal id of c, or -1 if out of range for the current problem.
  int encode(const ActiveConstraint& c) const {
    switch (c.kind) {
      case ActiveConstraint::Kind::kRow: return (c.index >= 0 && c.index < m) ? c.index : -1;
      case ActiveConstraint::Kind::kLower:
        return (c.index >= 0 && c.index < n && std::isfinite((*lb_)(c.index))) ? m + c.index : -1;
      case ActiveConstraint::Kind::kUpper:
        return (c.index >= 0 && c.index < n && std::isfinite((*ub_)(c.index))) ? m + n + c.index : -1;
    }
    return -1;
  }

  // ---- the dual method (dual.cpp) ----
  void ensure_j();
  bool add(int id, double uval);
  void drop(int k);
  void solve_r();
  void refine();
  int choose(bool s_current);
  bool violated(int id) const;
  void warm_start();
  Status solve(const VecRef& f, const VecRef& lb, const VecRef& ub, const MatRef& A, const VecRef& b, bool warm_flag);

  // ---- setup and outputs (solver.cpp) ----
  Status prepare_h(const MatRef& H);
  Status prepare_l(const MatRef& Lin);
  bool holds_hessian(const MatRef& H) const;
  void invert_factor();
  Status finish(Status st);
  void fail(Status st, int nn);
};

}  // namespace fmpc::qp
