// Dual active-set QP solver (Goldfarb & Idnani 1983). See solver.hpp for the problem and method.
//
// Internally every constraint is written in the paper's form n'x >= c:
//   row j of A      (id j,         0 <= j < m):  n = -a_j,  c = -b_j
//   lower bound i   (id m + i,     0 <= i < n):  n =  e_i,  c =  lb_i
//   upper bound i   (id m + n + i, 0 <= i < n):  n = -e_i,  c = -ub_i
// and the multipliers u of the active ones satisfy H x + f = N u, u >= 0.
#include <fmpc/qp/cholesky.hpp>
#include <fmpc/qp/solver.hpp>
#include <fmpc/qp/working_set.hpp>

#include <algorithm>
#include <cstring>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

namespace fmpc::qp {

const char* to_string(Status s) {
  switch (s) {
    case Status::kOptimal: return "optimal";
    case Status::kInfeasible: return "infeasible";
    case Status::kIterationLimit: return "iteration_limit";
    case Status::kNonConvex: return "non_convex";
    case Status::kInvalidInput: return "invalid_input";
  }
  return "unknown";
}

void Settings::validate() const {
  if (max_iterations < 0)
    throw std::invalid_argument("qp settings: max_iterations " + std::to_string(max_iterations) +
                                " should be >= 0 (0 means automatic)");
  if (!(std::isfinite(tolerance) && tolerance > 0.0 && tolerance < 1e-2))
    throw std::invalid_argument("qp settings: tolerance " + std::to_string(tolerance) +
                                " should be in (0, 1e-2)");
  if (guess_rounds < 0)
    throw std::invalid_argument("qp settings: guess_rounds " + std::to_string(guess_rounds) + " should be >= 0");
  const std::pair<const char*, double> small[] = {{"guess_primal_tolerance", guess_primal_tolerance},
                                                  {"guess_dual_tolerance", guess_dual_tolerance},
                                                  {"guess_pivot", guess_pivot}};
  for (const auto& [name, value] : small)
    if (!(std::isfinite(value) && value > 0.0 && value < 1e-2))
      throw std::invalid_argument(std::string("qp settings: ") + name + " " + std::to_string(value) +
                                  " should be in (0, 1e-2)");
}

namespace {
using Eigen::MatrixXd;
using Eigen::VectorXd;
using MatRef = Eigen::Ref<const MatrixXd>;
using VecRef = Eigen::Ref<const VectorXd>;

constexpr double kInf = std::numeric_limits<double>::infinity();
//! A new normal n is linearly dependent on the active ones if ||J2'n|| <= kDependent ||J'n||.
constexpr double kDependent = 1e-12;
//! A Cholesky pivot must exceed kPivot times its diagonal entry of H (else: not PD).
constexpr double kPivot = 1e-13;
//! |H - H'| <= kSymmetry max|H| entrywise, else invalid input.
constexpr double kSymmetry = 1e-8;

//! Givens rotation (c, s) with c a + s b = h, -s a + c b = 0.
inline void givens(double a, double b, double& c, double& s) {
  const double h = std::sqrt(a * a + b * b);
  c = a / h;
  s = b / h;
}
//! Applies the rotation to the column pair (u, v): u' = c u + s v, v' = -s u + c v.
inline void rotate(double* u, double* v, int len, double c, double s) {
  for (int i = 0; i < len; ++i) {
    const double ui = u[i], vi = v[i];
    u[i] = c * ui + s * vi;
    v[i] = -s * ui + c * vi;
  }
}
}  // namespace

struct Solver::Impl {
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

  // ---- guessed working sets ----
  //! The rows of the current problem as qp::WorkingSet sees them: a row of A on demand, the check
  //! of every row at a point as choose() scales it (by the row's norm).
  struct DenseRows final : RowSource {
    explicit DenseRows(Impl& impl) : s(impl) {}
    double normal(int row, double* a) override {
      for (int i = 0; i < s.n; ++i) a[i] = (*s.A_)(row, i);
      return (*s.b_)(row);
    }
    void violated(const double* xv, double tol, RowVisitor& visit) override {
      if (s.m == 0) return;
      s.a_times(xv, s.s.data());
      const double xinf = Eigen::Map<const VectorXd>(xv, s.n).lpNorm<Eigen::Infinity>();
      for (int j = 0; j < s.m; ++j) {
        const double v = s.s(j) - (*s.b_)(j);
        if (v <= 0.0) continue;
        const double nrm = s.row_norm(j);
        const double bj = std::abs((*s.b_)(j));
        if (nrm == 0.0 ? v > tol * (1.0 + bj) : v / nrm > tol * (1.0 + std::max(bj / nrm, xinf))) visit(j);
      }
    }
    Impl& s;
  };

  //! The working set given by set_warm_start(), checked as a whole by qp::WorkingSet (fixed bounds
  //! eliminated, the guessed rows as equalities, primal-dual rounds with the guess_* tolerances of
  //! qp::Settings). True: x is the optimum and act/u/q its active set; false leaves the state of
  //! the unconstrained start (x = x0, q = 0).
  bool try_guess() {
    DenseRows rows(*this);
    guess_in.clear();  // the entries that exist in this problem (a row index below m)
    for (const ActiveConstraint& c : warm)
      if (encode(c) >= 0) guess_in.push_back(c);
    if (!guess.solve(L.data(), ld(), l_inv.data(), n, x0.data(), lb_->data(), ub_->data(), rows, guess_in, settings))
      return false;
    q = 0;
    const double* y = guess.multipliers();
    for (const ActiveConstraint& c : guess.members()) {
      const int id = encode(c);
      act[static_cast<size_t>(q)] = id;
      u(q) = std::max(0.0, y[q]);
      is_active[static_cast<size_t>(id)] = 1;
      ++q;
    }
    x.head(n) = Eigen::Map<const VectorXd>(guess.x(), n);
    iterations = guess.changes();
    return true;
  }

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

  void ensure_j() {
    if (!j0_ready) {
      if (j0_cached) j0_ready = true;
      else invert_factor();
    }
    if (!j_current) {
      J.topLeftCorner(n, n) = J0.topLeftCorner(n, n);
      j_current = true;
    }
  }

  // ---- factorisation updates ----
  //! Adds constraint id with multiplier uval, d = J' n_id already computed. One Householder
  //! reflection P of J2 (J's columns q..n-1) maps d(q..n-1) onto beta e_1, so that the new
  //! normal lies in span(J's first q+1 columns); R gains the column d(0..q). (The GI paper uses a
  //! sequence of Givens rotations for the same purpose; the reflection is as stable and runs as
  //! two matrix-vector kernels.) Uses z and tmp as scratch. Returns false (and changes nothing)
  //! if n_id depends on the active normals.
  bool add(int id, double uval) {
    const int len = n - q;
    const double dnorm = d.head(n).norm();
    const double sigma = d.segment(q, len).norm();
    if (!(sigma > kDependent * dnorm)) return false;
    if (len > 1) {
      const double beta = d(q) >= 0.0 ? -sigma : sigma;
      tmp.head(len) = d.segment(q, len);
      tmp(0) -= beta;  // v = d2 - beta e_1, P = I - 2 v v' / v'v, P d2 = beta e_1
      const double vtv = tmp.head(len).squaredNorm();
      double* j2 = J.data() + static_cast<std::ptrdiff_t>(ld()) * q;
      dense::multiply(j2, ld(), n, len, tmp.data(), z.data());
      const double scale = 2.0 / vtv;
      for (int i = 0; i < n; ++i) z(i) *= scale;
      dense::rank_one_sub(j2, ld(), n, len, z.data(), tmp.data());
      d(q) = beta;
    }
    R.col(q).head(q + 1) = d.head(q + 1);
    act[static_cast<size_t>(q)] = id;
    u(q) = uval;
    is_active[static_cast<size_t>(id)] = 1;
    ++q;
    return true;
  }
  //! Removes the active constraint at position k; restores R's triangle by Givens rotations of
  //! its rows, applied to J's columns alike.
  void drop(int k) {
    is_active[static_cast<size_t>(act[static_cast<size_t>(k)])] = 0;
    for (int j = k; j < q - 1; ++j) {
      R.col(j).head(j + 2) = R.col(j + 1).head(j + 2);
      act[static_cast<size_t>(j)] = act[static_cast<size_t>(j + 1)];
      u(j) = u(j + 1);
    }
    --q;
    for (int j = k; j < q; ++j) {
      const double a = R(j, j), bb = R(j + 1, j);
      if (bb == 0.0) continue;
      double c, sn;
      givens(a, bb, c, sn);
      for (int col = j; col < q; ++col) {
        const double r0 = R(j, col), r1 = R(j + 1, col);
        R(j, col) = c * r0 + sn * r1;
        R(j + 1, col) = -sn * r0 + c * r1;
      }
      R(j + 1, j) = 0.0;
      rotate(J.col(j).data(), J.col(j + 1).data(), n, c, sn);
    }
  }
  //! r = R^-1 d(0..q-1) by column-oriented back substitution.
  void solve_r() {
    r.head(q) = d.head(q);
    for (int j = q - 1; j >= 0; --j) {
      r(j) /= R(j, j);
      if (j > 0) r.head(j) -= r(j) * R.col(j).head(j);
    }
  }

  //! Iterative refinement on the active set: x += J1 y with R'y = c_A - N'x (so that N'x = c_A
  //! again after rounding drift), u += R^-1 y (keeps H x + f = N u).
  void refine() {
    if (q == 0) return;
    for (int j = 0; j < q; ++j) r(j) = rhs(act[static_cast<size_t>(j)]) - normal_dot(act[static_cast<size_t>(j)], x);
    for (int j = 0; j < q; ++j) r(j) = (r(j) - R.col(j).head(j).dot(r.head(j))) / R(j, j);
    add_j_times(0, q, r.data(), x.data());
    for (int j = q - 1; j >= 0; --j) {
      r(j) /= R(j, j);
      if (j > 0) r.head(j) -= r(j) * R.col(j).head(j);
    }
    for (int j = 0; j < q; ++j) u(j) = std::max(0.0, u(j) + r(j));
  }

  //! Most violated inactive constraint at x (scaled by its normal's norm), -1 if none,
  //! -2 if a zero row of A has b < 0 (infeasible). s holds A x if s_current.
  int choose(bool s_current) {
    const double tol = settings.tolerance;
    const double xinf = x.head(n).lpNorm<Eigen::Infinity>();
    if (m > 0 && !s_current) a_times(x.data(), s.data());
    int p = -1;
    double best = 0.0;
    const VecRef& b = *b_;
    for (int j = 0; j < m; ++j) {
      const double v = s(j) - b(j);
      if (v <= 0.0 || is_active[static_cast<size_t>(j)]) continue;
      const double nr = row_norm(j);
      if (nr == 0.0) {
        if (v > tol * (1.0 + std::abs(b(j)))) return -2;
        continue;
      }
      const double sv = v / nr;
      if (sv > best && sv > tol * (1.0 + std::max(std::abs(b(j)) / nr, xinf))) {
        best = sv;
        p = j;
      }
    }
    const VecRef& lb = *lb_;
    const VecRef& ub = *ub_;
    for (int i = 0; i < n; ++i) {
      const double vl = lb(i) - x(i);
      if (vl > best && !is_active[static_cast<size_t>(m + i)] && vl > tol * (1.0 + std::max(std::abs(lb(i)), xinf))) {
        best = vl;
        p = m + i;
      }
      const double vu = x(i) - ub(i);
      if (vu > best && !is_active[static_cast<size_t>(m + n + i)] &&
          vu > tol * (1.0 + std::max(std::abs(ub(i)), xinf))) {
        best = vu;
        p = m + n + i;
      }
    }
    return p;
  }

  //! True if constraint id is violated beyond the tolerance at x (same test as choose()).
  bool violated(int id) const {
    const double tol = settings.tolerance;
    const double xinf = x.head(n).lpNorm<Eigen::Infinity>();
    const double v = rhs(id) - normal_dot(id, x);
    if (v <= 0.0) return false;
    const double nr = id < m ? A_->row(id).norm() : 1.0;
    if (nr == 0.0) return v > tol * (1.0 + std::abs(rhs(id)));
    return v / nr > tol * (1.0 + std::max(std::abs(rhs(id)) / nr, xinf));
  }

  //! Warm start: adds the stored working set, then drops constraints with negative multipliers
  //! of the equality-constrained problem until the set is dual feasible. Leaves x optimal for it.
  void warm_start() {
    ensure_j();
    for (const ActiveConstraint& c : warm) {
      if (q >= n) break;
      const int id = encode(c);
      if (id < 0 || is_active[static_cast<size_t>(id)]) continue;
      compute_d(id);
      add(id, 0.0);
    }
    // Equality-constrained optimum with N'x = c: x = x0 + J1 y, R'y = c - N'x0, u = R^-1 y.
    while (q > 0) {
      for (int j = 0; j < q; ++j) r(j) = rhs(act[static_cast<size_t>(j)]) - normal_dot(act[static_cast<size_t>(j)], x0);
      for (int j = 0; j < q; ++j) {  // forward substitution with R' (lower triangular)
        r(j) = (r(j) - R.col(j).head(j).dot(r.head(j))) / R(j, j);
      }
      z.head(q) = r.head(q);  // y
      for (int j = q - 1; j >= 0; --j) {  // u = R^-1 y
        r(j) /= R(j, j);
        if (j > 0) r.head(j) -= r(j) * R.col(j).head(j);
      }
      int kmin = -1;
      double umin = 0.0;
      for (int j = 0; j < q; ++j)
        if (r(j) < umin) {
          umin = r(j);
          kmin = j;
        }
      if (kmin < 0) {
        u.head(q) = r.head(q);
        x.head(n) = x0.head(n);
        add_j_times(0, q, z.data(), x.data());
        return;
      }
      drop(kmin);
    }
    x.head(n) = x0.head(n);
  }

  Status finish(Status st) {
    status = st;
    if (!x.head(n).allFinite()) {  // numerical breakdown guard: never hand out a non-finite x
      if (x0.head(n).allFinite()) x.head(n) = x0.head(n);
      else x.head(n).setZero();
      if (status == Status::kOptimal) status = Status::kIterationLimit;
    }
    out_n = n;
    x_out_current = bound_out_current = false;
    bmu.head(n).setZero();
    active_out.clear();
    for (int j = 0; j < q; ++j) {
      const int id = act[static_cast<size_t>(j)];
      if (id >= m && id < m + n) bmu(id - m) -= u(j);
      else if (id >= m + n) bmu(id - m - n) += u(j);
      active_out.push_back(decode(id));
    }
    warm.assign(active_out.begin(), active_out.end());
    // Objective 1/2 |L'x|^2 + f'x.
    double quad = 0.0;
    for (int i = 0; i < n; ++i) {
      const double t = L.col(i).segment(i, n - i).dot(x.segment(i, n - i));
      quad += t * t;
    }
    obj = 0.5 * quad + f_->dot(x.head(n));
    out_m = m;
    cons_mult_current = false;
    return status;
  }

  void fail(Status st, int nn) {
    status = st;
    for (int j = 0; j < q; ++j) is_active[static_cast<size_t>(act[static_cast<size_t>(j)])] = 0;
    q = 0;
    m = 0;
    iterations = 0;
    obj = 0.0;
    out_m = 0;
    active_out.clear();
    warm.clear();
    out_n = std::max(nn, 0);
    x.head(out_n).setZero();
    bmu.head(out_n).setZero();
    x_out_current = bound_out_current = false;
    cons_mult_current = false;
  }

  Status prepare_h(const MatRef& H) {
    const int nn = static_cast<int>(H.rows());
    n = 0;
    j0_cached = false;
    if (nn < 1 || nn > max_n || H.cols() != nn) return Status::kInvalidInput;
    if (!H.allFinite()) return Status::kInvalidInput;
    const double hmax = H.cwiseAbs().maxCoeff();
    for (int j = 0; j < nn; ++j)
      for (int i = j + 1; i < nn; ++i)
        if (std::abs(H(i, j) - H(j, i)) > kSymmetry * hmax) return Status::kInvalidInput;
    // Cholesky H = L L' in place (qp::dense). A pivot L_jj^2 not above kPivot H_jj (or not > 0)
    // means numerically singular or indefinite.
    auto Lb = L.topLeftCorner(nn, nn);
    Lb.triangularView<Eigen::Lower>() = H.triangularView<Eigen::Lower>();
    for (int j = 0; j < nn; ++j)
      if (!(H(j, j) > 0.0)) return Status::kNonConvex;
    if (dense::cholesky_prefix(L.data(), ld(), L.data(), ld(), nn, l_inv.data(), 0, kPivot) != nn) return Status::kNonConvex;
    for (int j = 0; j < nn; ++j) L.col(j).head(j).setZero();
    n = nn;
    j0_ready = false;
    return Status::kOptimal;
  }

  Status prepare_l(const MatRef& Lin) {
    const int nn = static_cast<int>(Lin.rows());
    const bool had_j0 = n == nn && (j0_ready || j0_cached);
    n = 0;
    j0_cached = false;
    if (nn < 1 || nn > max_n || Lin.cols() != nn) return Status::kInvalidInput;
    for (int j = 0; j < nn; ++j)
      for (int i = j; i < nn; ++i)
        if (!std::isfinite(Lin(i, j))) return Status::kInvalidInput;
    // The same factor as the one held (bit for bit): its inverse J0 stays valid.
    bool same = had_j0;
    for (int j = 0; j < nn && same; ++j)
      same = std::memcmp(L.col(j).data() + j, Lin.col(j).data() + j, sizeof(double) * static_cast<size_t>(nn - j)) == 0;
    for (int j = 0; j < nn; ++j) {
      L.col(j).head(j).setZero();
      L.col(j).segment(j, nn - j) = Lin.col(j).segment(j, nn - j);
    }
    // H_jj = sum_k L_jk^2, accumulated by columns (contiguous).
    tmp.head(nn).setZero();
    for (int k = 0; k < nn; ++k) tmp.segment(k, nn - k) += L.col(k).segment(k, nn - k).cwiseAbs2();
    for (int j = 0; j < nn; ++j) {
      const double hjj = tmp(j);
      if (!(L(j, j) * L(j, j) > kPivot * hjj) || !(hjj > 0.0)) return Status::kNonConvex;
    }
    for (int j = 0; j < nn; ++j) l_inv(j) = 1.0 / L(j, j);
    n = nn;
    j0_ready = false;
    j0_cached = same;
    return Status::kOptimal;
  }

  //! J0 = L^-T (upper triangular): solves L' J0 = I. Done lazily, when the first constraint of
  //! a solve is added: a solve whose unconstrained optimum is feasible needs only L.
  void invert_factor() {
    // Column j of L^-T (upper triangular) depends only on the leading (j+1) x (j+1) block of L.
    J0.topLeftCorner(n, n).setZero();
    for (int j = 0; j < n; ++j) {
      double* cj = J0.col(j).data();
      cj[j] = 1.0;
      dense::backward(L.data(), ld(), l_inv.data(), j + 1, cj);
    }
    j0_ready = true;
  }

  Status solve(const VecRef& f, const VecRef& lb, const VecRef& ub, const MatRef& A, const VecRef& b,
               bool warm_flag) {
    if (n < 1) {
      fail(Status::kInvalidInput, -1);
      return status;
    }
    const int mm = static_cast<int>(b.size());
    if (f.size() != n || lb.size() != n || ub.size() != n || mm > max_m || A.rows() != mm ||
        (mm > 0 && A.cols() != n)) {
      fail(Status::kInvalidInput, f.size() == n ? n : -1);
      return status;
    }
    if (!f.allFinite() || !b.allFinite()) {
      fail(Status::kInvalidInput, n);
      return status;
    }
    for (int i = 0; i < n; ++i) {
      const double l = lb(i), h = ub(i);
      if (std::isnan(l) || std::isnan(h) || l > h || l == kInf || h == -kInf) {
        fail(Status::kInvalidInput, n);
        return status;
      }
    }
    m = mm;
    f_ = &f;
    lb_ = &lb;
    ub_ = &ub;
    A_ = &A;
    b_ = &b;
    // Clear the previous solve's active flags.
    for (int j = 0; j < q; ++j) is_active[static_cast<size_t>(act[static_cast<size_t>(j)])] = 0;
    q = 0;
    iterations = 0;
    j_current = false;
    rownorm.head(m).setConstant(-1.0);

    // Unconstrained optimum x0 = -H^-1 f = -L^-T L^-1 f (two triangular solves, whether or not
    // J0 is formed: the same x0 as a caller that factored H with qp::dense, bit for bit).
    x0.head(n) = -f;
    dense::forward(L.data(), ld(), l_inv.data(), n, x0.data());
    dense::backward(L.data(), ld(), l_inv.data(), n, x0.data());
    x.head(n) = x0.head(n);
    bool s_current = false;
    if (m > 0) {
      a_times(x.data(), s.data());
      // A product with a non-finite entry of A is non-finite (x0 finite), so this checks A too.
      if (!s.head(m).allFinite()) {
        fail(Status::kInvalidInput, n);
        return status;
      }
      s_current = true;
    }
    const bool guessed = guess_given;
    guess_given = false;
    if (warm_flag && guessed && !warm.empty()) {
      if (try_guess()) return finish(Status::kOptimal);
      s_current = false;
    }
    if (warm_flag && !warm.empty()) {
      warm_start();
      s_current = false;
    }

    const int limit = settings.max_iterations > 0 ? settings.max_iterations : 5 * (n + m) + 10;
    while (true) {
      const int p = choose(s_current);
      s_current = false;
      if (p == -1) return finish(Status::kOptimal);
      if (p == -2) return finish(Status::kInfeasible);
      ensure_j();
      double up = 0.0;  // multiplier of the constraint being added
      bool refined = false;
      while (true) {
        if (iterations >= limit) return finish(Status::kIterationLimit);
        compute_d(p);
        const double dnorm = d.head(n).norm();
        const double d2norm = d.segment(q, n - q).norm();
        const bool dependent = !(d2norm > kDependent * dnorm);
        // Primal direction z = J2 J2' n_p, dual direction r = R^-1 J1' n_p.
        if (!dependent) dense::multiply(J.data() + static_cast<std::ptrdiff_t>(ld()) * q, ld(), n, n - q, d.data() + q, z.data());
        solve_r();
        // Partial step: the largest step keeping the active multipliers >= 0.
        double t1 = kInf;
        int k = -1;
        for (int j = 0; j < q; ++j) {
          if (r(j) > 0.0) {
            const double tj = u(j) / r(j);
            if (tj < t1) {
              t1 = tj;
              k = j;
            }
          }
        }
        // Full step: the step that makes constraint p active.
        double t2 = kInf;
        if (!dependent) {
          const double sp = normal_dot(p, x) - rhs(p);
          t2 = std::max(0.0, -sp / (d2norm * d2norm));
        }
        const double t = std::min(t1, t2);
        if (t == kInf) {
          // Before certifying infeasibility, remove rounding drift from x and look again.
          if (refined || q == 0) return finish(Status::kInfeasible);
          refine();
          refined = true;
          if (!violated(p)) break;
          continue;
        }
        if (!dependent && t > 0.0) x.head(n) += t * z.head(n);
        for (int j = 0; j < q; ++j) u(j) = std::max(0.0, u(j) - t * r(j));
        up += t;
        ++iterations;
        if (t2 <= t1) {
          if (!add(p, up)) return finish(Status::kIterationLimit);  // cannot happen: p independent
          refine();
          break;
        }
        drop(k);
      }
    }
  }
};

Solver::Solver(int max_n, int max_m, Settings settings) {
  if (max_n < 1) throw std::invalid_argument("qp solver: max_n " + std::to_string(max_n) + " should be >= 1");
  if (max_m < 0) throw std::invalid_argument("qp solver: max_m " + std::to_string(max_m) + " should be >= 0");
  settings.validate();
  impl_ = std::make_unique<Impl>(max_n, max_m, settings);
}
Solver::~Solver() = default;
Solver::Solver(Solver&&) noexcept = default;
Solver& Solver::operator=(Solver&&) noexcept = default;

Status Solver::solve(const MatRef& H, const VecRef& f, const VecRef& lb, const VecRef& ub, const MatRef& A,
                     const VecRef& b, bool warm_start) {
  const Status st = impl_->prepare_h(H);
  if (st != Status::kOptimal) {
    impl_->fail(st, (H.rows() >= 1 && H.rows() <= impl_->max_n && f.size() == H.rows()) ? static_cast<int>(H.rows()) : -1);
    return st;
  }
  return impl_->solve(f, lb, ub, A, b, warm_start);
}

Status Solver::prepare(const MatRef& H) {
  const Status st = impl_->prepare_h(H);
  if (st != Status::kOptimal) impl_->fail(st, -1);
  else impl_->invert_factor();  // a prepared Hessian serves many solves: form J0 now
  return st;
}
Status Solver::prepare_factor(const MatRef& L) {
  // J0 = L^-T is formed by the first solve that adds a constraint (none if the unconstrained
  // optimum or a guessed working set is the answer: those need L only).
  const Status st = impl_->prepare_l(L);
  if (st != Status::kOptimal) impl_->fail(st, -1);
  return st;
}
Status Solver::solve_prepared(const VecRef& f, const VecRef& lb, const VecRef& ub, const MatRef& A, const VecRef& b,
                              bool warm_start) {
  return impl_->solve(f, lb, ub, A, b, warm_start);
}

void Solver::set_warm_start(std::span<const ActiveConstraint> active) {
  impl_->guess_given = true;
  impl_->warm.clear();
  for (const ActiveConstraint& c : active) {
    if (static_cast<int>(impl_->warm.size()) >= impl_->max_n) break;
    impl_->warm.push_back(c);
  }
}

const Eigen::VectorXd& Solver::x() const {
  Impl& im = *impl_;
  if (!im.x_out_current) {
    if (im.x_out.size() != im.out_n) im.x_out.resize(im.out_n);
    im.x_out = im.x.head(im.out_n);
    im.x_out_current = true;
  }
  return im.x_out;
}
const Eigen::VectorXd& Solver::bound_multipliers() const {
  Impl& im = *impl_;
  if (!im.bound_out_current) {
    if (im.bound_out.size() != im.out_n) im.bound_out.resize(im.out_n);
    im.bound_out = im.bmu.head(im.out_n);
    im.bound_out_current = true;
  }
  return im.bound_out;
}
Eigen::Map<const Eigen::VectorXd> Solver::solution() const {
  return Eigen::Map<const Eigen::VectorXd>(impl_->x.data(), impl_->out_n);
}
const Eigen::VectorXd& Solver::constraint_multipliers() const {
  Impl& im = *impl_;
  if (!im.cons_mult_current) {
    if (im.cons_mult.size() != im.out_m) im.cons_mult.resize(im.out_m);
    im.cons_mult.setZero();
    for (int j = 0; j < im.q; ++j) {
      const int id = im.act[static_cast<size_t>(j)];
      if (id < im.out_m) im.cons_mult(id) = im.u(j);
    }
    im.cons_mult_current = true;
  }
  return im.cons_mult;
}
double Solver::objective() const { return impl_->obj; }
int Solver::iterations() const { return impl_->iterations; }
int Solver::active_count() const { return static_cast<int>(impl_->active_out.size()); }
std::span<const ActiveConstraint> Solver::active_set() const { return impl_->active_out; }
Eigen::Map<const Eigen::VectorXd> Solver::active_multipliers() const {
  return Eigen::Map<const Eigen::VectorXd>(impl_->u.data(), static_cast<Eigen::Index>(impl_->active_out.size()));
}
int Solver::max_n() const { return impl_->max_n; }
int Solver::max_m() const { return impl_->max_m; }

}  // namespace fmpc::qp
