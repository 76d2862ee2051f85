// The optimum from a guessed working set through the Schur complement of a given factor
// (working_set.hpp): many fixed bounds eliminated (rows over the free variables), a few kept as
// members of S. Rounds as in a primal-dual active-set method; every KKT condition checked.
#include <fmpc/qp/cholesky.hpp>
#include <fmpc/qp/working_set.hpp>

#include <algorithm>
#include <cmath>

namespace fmpc::qp {

WorkingSet::WorkingSet(int max_n) {
  const auto cap = static_cast<size_t>(max_n);
  schur_.reserve(cap);
  dropped_.reserve(cap);
  members_.reserve(cap);
  side_.assign(cap, 0);
  order_.assign(cap, 0);
  v_.setZero(max_n, max_n);
  s_ = Eigen::MatrixXd::Zero(max_n, max_n);
  lff_ = Eigen::MatrixXd::Zero(max_n, max_n);
  r_ = y_ = t_ = x_ = a_ = s_inv_ = lff_inv_ = xr_ = ub_y_ = y_out_ = hd_ = Eigen::VectorXd::Zero(max_n);
}

//! What the checks report: a violated row joins the Schur members, a violated bound too or, when
//! bounds are eliminated, fixes its variable. A constraint that is a member already (its equality
//! missed beyond the tolerance: rounding of a nearly singular set) or that was just dropped as
//! dependent (inconsistent with the others: it would be added and dropped again every round) ends
//! the rounds.
class WorkingSet::Visitor final : public RowVisitor {
 public:
  Visitor(WorkingSet& ws, int n) : ws_(ws), n_(n) {}
  void operator()(int row) override { join({ActiveConstraint::Kind::kRow, row}); }
  void join(const ActiveConstraint& c) {
    changed = true;
    ++ws_.changes_;
    if (std::find(ws_.schur_.begin(), ws_.schur_.end(), c) != ws_.schur_.end() ||
        std::find(ws_.dropped_.begin(), ws_.dropped_.end(), c) != ws_.dropped_.end()) {
      stuck = true;
      return;
    }
    if (static_cast<int>(ws_.schur_.size()) < n_) ws_.schur_.push_back(c);
  }
  void bound(int i, ActiveConstraint::Kind kind) {
    if (!ws_.eliminating_) return join({kind, i});
    changed = bounds_changed = true;
    ++ws_.changes_;
    ws_.side_[static_cast<size_t>(i)] = kind == ActiveConstraint::Kind::kLower ? -1 : 1;
  }
  void free(int i) {
    changed = bounds_changed = true;
    ++ws_.changes_;
    ws_.side_[static_cast<size_t>(i)] = 0;
  }
  bool changed = false;
  bool bounds_changed = false;
  bool stuck = false;

 private:
  WorkingSet& ws_;
  int n_;
};

// Where the bound members go for this free set: eliminated (fixed, rows over H_FF) or members
// of S like rows, whichever costs fewer multiply-adds by the leading terms: a bound in S adds a
// column of V (about n^2 / 4) and a row of S; elimination forms and factors H_FF (nf^2 n / 2 +
// nf^3 / 6) and two products with L (n^2), and the rows' columns then cost nf^2 / 2, not n^2 / 2.
// Moves the bound members between side_ and schur_ accordingly.
void WorkingSet::place_bounds(const Problem& p) {
  const int n = p.n;
  int nb = 0, nr = 0;
  for (int i = 0; i < n; ++i) nb += side_[static_cast<size_t>(i)] != 0;
  for (const ActiveConstraint& c : schur_) (c.kind == ActiveConstraint::Kind::kRow ? nr : nb) += 1;
  const double dn = n, db = nb, df = n - nb, r = nr, m = r + db;
  const double schur = db * dn * dn / 4 + (m * m - r * r) * dn / 2 + (m * m * m - r * r * r) / 6;
  const double elim = df * df * dn / 2 + df * df * df / 6 + dn * dn - r * (dn * dn - df * df) / 2 - r * r * (dn - df) / 2;
  eliminating_ = nb > 0 && elim < schur;
  if (eliminating_) {
    size_t keep = 0;
    for (const ActiveConstraint& c : schur_) {
      if (c.kind == ActiveConstraint::Kind::kRow) {
        schur_[keep++] = c;
      } else if (side_[static_cast<size_t>(c.index)] == 0) {
        side_[static_cast<size_t>(c.index)] = c.kind == ActiveConstraint::Kind::kLower ? -1 : 1;
      }
    }
    schur_.resize(keep);
  } else {
    for (int i = 0; i < n; ++i) {
      const signed char sd = side_[static_cast<size_t>(i)];
      if (sd == 0) continue;
      if (static_cast<int>(schur_.size()) < n)
        schur_.push_back({sd < 0 ? ActiveConstraint::Kind::kLower : ActiveConstraint::Kind::kUpper, i});
      side_[static_cast<size_t>(i)] = 0;
    }
  }
}

// The free set from side_: order_, the factor of H_FF and the reduced unconstrained optimum xr
// (x_B at the bounds, xr_F = x_unc_F - H_FF^-1 (H (x_B - x_unc_B))_F). False if H_FF's factor fails.
bool WorkingSet::eliminate(const Problem& p) {
  const int n = p.n;
  int nf = 0;
  for (int i = 0; i < n; ++i)
    if (side_[static_cast<size_t>(i)] == 0) order_[static_cast<size_t>(nf++)] = i;
  int nb = nf;
  for (int i = 0; i < n; ++i)
    if (side_[static_cast<size_t>(i)] != 0) order_[static_cast<size_t>(nb++)] = i;
  nf_ = nf;
  lf_ = p.l;
  ldf_ = p.ldl;
  lf_inv_ = p.inv_diag;
  xr_ptr_ = p.x_unc;  // nothing fixed: xr = x_unc
  if (nf == n) return true;
  auto xr = xr_.head(n);
  xr = Eigen::Map<const Eigen::VectorXd>(p.x_unc, n);
  xr_ptr_ = xr_.data();
  const auto L = [&](int i, int j) { return p.l[static_cast<std::ptrdiff_t>(p.ldl) * j + i]; };
  // d = x_B - x_unc_B on B (0 on F), w = H d = L (L' d).
  auto d = t_.head(n);
  d.setZero();
  for (int j = nf; j < n; ++j) {
    const int i = order_[static_cast<size_t>(j)];
    d(i) = (side_[static_cast<size_t>(i)] < 0 ? p.lb[i] : p.ub[i]) - p.x_unc[i];
  }
  auto w = a_.head(n);
  dense::lower_multiply_transposed(p.l, p.ldl, n, d.data(), w.data());  // L' d
  // The factor of H_FF: L's leading block when F = 0..nf-1; L(F, F) when no fixed variable
  // couples into a free one (L(f, b) = 0 for b < f: then H_FF = L(F, F) L(F, F)'); else factored.
  const bool prefix = nf == 0 || order_[static_cast<size_t>(nf - 1)] == nf - 1;
  bool g_formed = false;
  if (!prefix) {
    bool coupled = false;
    for (int a = 0; a < nf && !coupled; ++a) {
      const int f = order_[static_cast<size_t>(a)];
      for (int j = nf; j < n && !coupled; ++j) {
        const int b = order_[static_cast<size_t>(j)];
        coupled = b < f && L(f, b) != 0.0;
      }
    }
    const int ld = static_cast<int>(lff_.rows());
    if (!coupled) {
      for (int c = 0; c < nf; ++c) {
        const int fc = order_[static_cast<size_t>(c)];
        for (int a = c; a < nf; ++a) lff_(a, c) = L(order_[static_cast<size_t>(a)], fc);
        lff_inv_(c) = p.inv_diag[fc];
      }
    } else {
      // G = L(F, :) (nf x n, in s_, free before the Schur complement; zero where k > F_a) and
      // H_FF = G G'. Column k of G is zero above its first row a with F_a >= k: columns are taken
      // in chunks of at least eight (or to the last free variable), each updating the trailing
      // block from its first column's first row.
      const int lds = static_cast<int>(s_.rows());
      for (int k = 0, a0 = 0; k < n; ++k) {
        while (a0 < nf && order_[static_cast<size_t>(a0)] < k) ++a0;
        const double* lk = p.l + static_cast<std::ptrdiff_t>(p.ldl) * k;
        double* gk = &s_(0, k);
        for (int a = 0; a < a0; ++a) gk[a] = 0.0;
        for (int a = a0; a < nf; ++a) gk[a] = lk[order_[static_cast<size_t>(a)]];
      }
      for (int c = 0; c < nf; ++c) lff_.col(c).segment(c, nf - c).setZero();
      const int kend = order_[static_cast<size_t>(nf - 1)] + 1;  // columns from here on are zero in G
      for (int k = 0, a0 = 0; k < kend;) {
        while (order_[static_cast<size_t>(a0)] < k) ++a0;
        int k1 = order_[static_cast<size_t>(a0)] + 1;  // the columns whose first row is a0
        for (int a1 = a0 + 1; a1 < nf && k1 - k < 8; ++a1) k1 = order_[static_cast<size_t>(a1)] + 1;
        dense::rank_update_lower(&s_(a0, k), lds, nf - a0, k1 - k, &lff_(a0, a0), ld);
        k = k1;
      }
      if (!dense::cholesky(lff_.data(), ld, lff_.data(), ld, nf, lff_inv_.data())) return false;
    }
    lf_ = lff_.data();
    ldf_ = ld;
    lf_inv_ = lff_inv_.data();
  }
  // xr: the bounds on B, x_unc_F - H_FF^-1 (L L' d)_F on F (G (L' d) where G = L(F, :) is formed).
  auto wf = y_.head(nf);
  if (g_formed) {
    dense::multiply(s_.data(), static_cast<int>(s_.rows()), nf, n, w.data(), wf.data());
  } else if (prefix) {
    dense::lower_multiply(p.l, p.ldl, nf, w.data(), wf.data());
  } else {
    for (int a = 0; a < nf; ++a) {
      const int fa = order_[static_cast<size_t>(a)];
      double acc = 0.0;
      for (int k = 0; k <= fa; ++k) acc += L(fa, k) * w(k);
      wf(a) = acc;
    }
  }
  if (nf > 0) {
    dense::forward(lf_, ldf_, lf_inv_, nf, wf.data());
    dense::backward(lf_, ldf_, lf_inv_, nf, wf.data());
  }
  for (int a = 0; a < nf; ++a) xr(order_[static_cast<size_t>(a)]) -= wf(a);
  for (int j = nf; j < n; ++j) {
    const int i = order_[static_cast<size_t>(j)];
    xr(i) = side_[static_cast<size_t>(i)] < 0 ? p.lb[i] : p.ub[i];
  }
  return true;
}

// The normals of rows first..nr-1 as columns of V (row-major, so that one forward substitution
// serves them all: the free entries in rows 0..nf-1, then the fixed ones) and their residuals at
// xr. Rows kept from the last round keep theirs (while the free set, hence the factor, is the same).
void WorkingSet::add_columns(const Problem& p, int first, int nr) {
  const int n = p.n, ldv = static_cast<int>(v_.cols());
  auto a = a_.head(n);
  const Eigen::Map<const Eigen::VectorXd> xr(xr_ptr_, n);
  for (int k = first; k < nr; ++k) {
    const ActiveConstraint& c = schur_[static_cast<size_t>(k)];
    double b;
    if (c.kind == ActiveConstraint::Kind::kRow) {
      b = p.rows->normal(c.index, a.data());
    } else {  // a lower bound is the row -x_i <= -lb_i, an upper one x_i <= ub_i
      const bool upper = c.kind == ActiveConstraint::Kind::kUpper;
      a.setZero();
      a(c.index) = upper ? 1.0 : -1.0;
      b = upper ? p.ub[c.index] : -p.lb[c.index];
    }
    r_(k) = a.dot(xr) - b;
    for (int j = 0; j < n; ++j) v_(j, k) = a(order_[static_cast<size_t>(j)]);
  }
  if (nr > first && nf_ > 0) dense::forward_rows(lf_, ldf_, lf_inv_, nf_, &v_(0, first), nr - first, ldv);
}

// S = V'V (lower triangle, free rows of V), then its Cholesky factor in place. A row whose pivot
// fails depends on the earlier ones (or on the fixed variables): with may_drop it leaves
// (removing member k leaves the factor's columns before k valid, without row k, so the
// factorisation resumes at k); otherwise the rounds end. Returns the rows left, -1 to give up.
int WorkingSet::factor_schur(const Problem& p, bool may_drop, int nr) {
  const int n = p.n, nf = nf_, ldv = static_cast<int>(v_.cols()), lds = static_cast<int>(s_.rows());
  if (nr > 0 && nf > 0) dense::gram_lower_rows(v_.data(), ldv, nf, nr, s_.data(), lds);
  else if (nr > 0) return may_drop ? 0 : -1;
  for (int k = 0; k < nr; ++k)
    if (!std::isfinite(s_(k, k))) return -1;  // a non-finite normal
  dropped_.clear();
  int first = 0;
  while (nr > 0) {
    // The first row whose pivot fails (nr if none); the columns after it are untouched S.
    const int k = dense::cholesky_prefix(s_.data(), lds, s_.data(), lds, nr, s_inv_.data(), first, p.settings->guess_pivot);
    if (k == nr) break;
    if (!may_drop) return -1;
    // Row k leaves: its column of V and residual, its row and column of S and the factor.
    dropped_.push_back(schur_[static_cast<size_t>(k)]);
    dense::remove_row_column_lower(s_.data(), lds, nr, k);
    for (int j = k; j + 1 < nr; ++j) {
      schur_[static_cast<size_t>(j)] = schur_[static_cast<size_t>(j + 1)];
      r_(j) = r_(j + 1);
      for (int i = 0; i < n; ++i) v_(i, j) = v_(i, j + 1);
    }
    schur_.pop_back();
    --nr;
    first = k;
    ++changes_;
  }
  return nr;
}

// y = S^-1 r, x_F = xr_F - L_FF^-T V y, x_B = xr_B. False if x is not finite.
bool WorkingSet::point(const Problem& p, int nr) {
  const int n = p.n, nf = nf_, lds = static_cast<int>(s_.rows());
  auto y = y_.head(nr);
  y = r_.head(nr);
  if (nr > 0) {
    dense::forward(s_.data(), lds, s_inv_.data(), nr, y.data());
    dense::backward(s_.data(), lds, s_inv_.data(), nr, y.data());
  }
  auto t = t_.head(nf);
  t.setZero();  // member by member: independent sums (a dot product per row is latency-bound)
  for (int k = 0; k < nr; ++k) {
    const double yk = y(k);
    for (int i = 0; i < nf; ++i) t(i) += v_(i, k) * yk;
  }
  if (nf > 0) dense::backward(lf_, ldf_, lf_inv_, nf, t.data());
  auto x = x_.head(n);
  const Eigen::Map<const Eigen::VectorXd> xr(xr_ptr_, n);
  if (nf == n) {
    x = xr - t;
  } else {
    x = xr;
    for (int a = 0; a < nf; ++a) x(order_[static_cast<size_t>(a)]) -= t(a);
  }
  return x.allFinite();
}

// The multipliers of the fixed bounds (ub_y_, by position in order_[nf..n)): with f = -H x_unc,
// g = H (x - x_unc) + sum_k y_k a_k; a lower bound's multiplier is g_i, an upper one's -g_i.
void WorkingSet::bound_multipliers(const Problem& p, int nr) {
  const int n = p.n, nf = nf_;
  if (nf == n) return;
  auto d = t_.head(n);
  for (int i = 0; i < n; ++i) d(i) = x_(i) - p.x_unc[i];
  auto w = a_.head(n), hd = hd_.head(n);  // L' d, then H d = L (L' d)
  dense::lower_multiply_transposed(p.l, p.ldl, n, d.data(), w.data());
  dense::lower_multiply(p.l, p.ldl, n, w.data(), hd.data());
  for (int j = nf; j < n; ++j) {
    const int i = order_[static_cast<size_t>(j)];
    double g = hd(i);
    for (int k = 0; k < nr; ++k) g += y_(k) * v_(j, k);
    ub_y_(j) = side_[static_cast<size_t>(i)] < 0 ? g : -g;
  }
}

// Dual check: rows with a multiplier below -tolerance leave (their columns move with the rest),
// fixed bounds with one below it are freed.
void WorkingSet::drop_negative(const Problem& p, int nr, Visitor& visit) {
  const int n = p.n, nf = nf_;
  double ymax = nr > 0 ? y_.head(nr).cwiseAbs().maxCoeff() : 0.0;
  if (nf < n) ymax = std::max(ymax, ub_y_.segment(nf, n - nf).cwiseAbs().maxCoeff());
  const double dtol = p.settings->guess_dual_tolerance * (1.0 + ymax);
  int keep = 0;
  for (int k = 0; k < nr; ++k) {
    if (y_(k) < -dtol) {
      visit.changed = true;
      ++changes_;
      continue;
    }
    if (keep != k) {
      schur_[static_cast<size_t>(keep)] = schur_[static_cast<size_t>(k)];
      r_(keep) = r_(k);
      y_(keep) = y_(k);
      for (int i = 0; i < n; ++i) v_(i, keep) = v_(i, k);
    }
    ++keep;
  }
  schur_.resize(static_cast<size_t>(keep));
  for (int j = nf; j < n; ++j)
    if (ub_y_(j) < -dtol) visit.free(order_[static_cast<size_t>(j)]);
}

// members_ and y_out_: the fixed bounds by variable index (order_[nf..n) is ascending), then the rows.
void WorkingSet::write_members(int n, int nr) {
  members_.clear();
  int out = 0;
  for (int j = nf_; j < n; ++j) {
    const int i = order_[static_cast<size_t>(j)];
    members_.push_back({side_[static_cast<size_t>(i)] < 0 ? ActiveConstraint::Kind::kLower : ActiveConstraint::Kind::kUpper, i});
    y_out_(out++) = ub_y_(j);
  }
  for (int k = 0; k < nr; ++k) {
    members_.push_back(schur_[static_cast<size_t>(k)]);
    y_out_(out++) = y_(k);
  }
}

bool WorkingSet::solve(const double* l, int ldl, const double* inv_diag, int n, const double* x_unc,
                       const double* lb, const double* ub, RowSource& rows, std::span<const ActiveConstraint> guess,
                       const Settings& settings) {
  const int max_n = static_cast<int>(v_.rows());
  changes_ = 0;
  schur_.clear();
  members_.clear();
  if (n < 1 || n > max_n) return false;
  std::fill(side_.begin(), side_.begin() + n, static_cast<signed char>(0));
  for (const ActiveConstraint& c : guess) {
    if (static_cast<int>(schur_.size()) >= n) break;
    if (c.kind == ActiveConstraint::Kind::kRow) {
      schur_.push_back(c);
    } else if (c.index >= 0 && c.index < n &&
               std::isfinite(c.kind == ActiveConstraint::Kind::kLower ? lb[c.index] : ub[c.index])) {
      schur_.push_back(c);
    }
  }
  const Problem p{l, ldl, inv_diag, n, x_unc, lb, ub, &rows, &settings};
  const double primal_tol = settings.guess_primal_tolerance;
  int computed = 0;   // Schur members 0..computed-1 have their column of V and residual
  bool fresh = true;  // the free set changed: eliminate again, dependent members may leave
  for (int round = 0; round < settings.guess_rounds; ++round) {
    if (fresh) {
      place_bounds(p);
      if (!eliminate(p)) return false;
      computed = 0;
    }
    int nr = static_cast<int>(schur_.size());

    add_columns(p, computed, nr);
    nr = factor_schur(p, fresh, nr);
    if (nr < 0 || !point(p, nr)) return false;
    bound_multipliers(p, nr);
    Visitor visit(*this, n);
    drop_negative(p, nr, visit);
    computed = static_cast<int>(schur_.size());
    // Primal: free variables within their bounds, then every row of the source (members hold
    // with equality, to rounding).
    const auto x = x_.head(n);
    for (int a = 0; a < nf_; ++a) {
      const int i = order_[static_cast<size_t>(a)];
      if (x(i) < lb[i] - primal_tol * (1.0 + std::abs(lb[i]))) visit.bound(i, ActiveConstraint::Kind::kLower);
      else if (x(i) > ub[i] + primal_tol * (1.0 + std::abs(ub[i]))) visit.bound(i, ActiveConstraint::Kind::kUpper);
    }
    rows.violated(x.data(), primal_tol, visit);
    if (visit.stuck) return false;
    if (!visit.changed) {
      write_members(n, computed);
      return true;
    }
    fresh = visit.bounds_changed;
  }
  return false;
}

}  // namespace fmpc::qp
