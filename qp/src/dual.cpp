// qp::Solver's method (solver_impl.hpp for the workspace and the constraint numbering): a guessed
// working set checked by qp::WorkingSet, the warm start from the previous active set, and the
// dual active-set iterations of Goldfarb & Idnani (1983) on J = L^-T Q and R.
#include "solver_impl.hpp"

#include <algorithm>

namespace fmpc::qp {

namespace {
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

//! The rows of the current problem as qp::WorkingSet sees them: a row of A on demand, the check
//! of every row at a point as choose() scales it (by the row's norm).
struct Solver::Impl::DenseRows final : RowSource {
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
bool Solver::Impl::try_guess() {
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

void Solver::Impl::ensure_j() {
  if (!j0_ready) {
    if (j0_cached) j0_ready = true;
    else invert_factor();
  }
  if (!j_current) {
    J.topLeftCorner(n, n) = J0.topLeftCorner(n, n);
    j_current = true;
  }
}

//! Adds constraint id with multiplier uval, d = J' n_id already computed. One Householder
//! reflection P of J2 (J's columns q..n-1) maps d(q..n-1) onto beta e_1, so that the new
//! normal lies in span(J's first q+1 columns); R gains the column d(0..q). (The GI paper uses a
//! sequence of Givens rotations for the same purpose; the reflection is as stable and runs as
//! two matrix-vector kernels.) Uses z and tmp as scratch. Returns false (and changes nothing)
//! if n_id depends on the active normals.
bool Solver::Impl::add(int id, double uval) {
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
void Solver::Impl::drop(int k) {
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
void Solver::Impl::solve_r() {
  r.head(q) = d.head(q);
  for (int j = q - 1; j >= 0; --j) {
    r(j) /= R(j, j);
    if (j > 0) r.head(j) -= r(j) * R.col(j).head(j);
  }
}

//! Iterative refinement on the active set: x += J1 y with R'y = c_A - N'x (so that N'x = c_A
//! again after rounding drift), u += R^-1 y (keeps H x + f = N u).
void Solver::Impl::refine() {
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
int Solver::Impl::choose(bool s_current) {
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
bool Solver::Impl::violated(int id) const {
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
void Solver::Impl::warm_start() {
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

Status Solver::Impl::solve(const VecRef& f, const VecRef& lb, const VecRef& ub, const MatRef& A, const VecRef& b,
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

}  // namespace fmpc::qp
