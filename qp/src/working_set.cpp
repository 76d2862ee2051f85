// The optimum from a guessed working set through the Schur complement of a given factor
// (working_set.hpp). Rounds as in a primal-dual active-set method; every KKT condition checked.
#include <fmpc/qp/cholesky.hpp>
#include <fmpc/qp/working_set.hpp>

#include <algorithm>
#include <cmath>

namespace fmpc::qp {

WorkingSet::WorkingSet(int max_n) {
  members_.reserve(static_cast<size_t>(max_n));
  dropped_.reserve(static_cast<size_t>(max_n));
  v_.setZero(max_n, max_n);
  s_ = Eigen::MatrixXd::Zero(max_n, max_n);
  s_inv_ = r_ = y_ = t_ = x_ = a_ = Eigen::VectorXd::Zero(max_n);
}

//! What the source's check reports: a violated row joins the set. A row that is a member already
//! (its equality missed beyond the tolerance: rounding of a nearly singular set) or that was just
//! dropped as dependent (inconsistent with the others: it would be added and dropped again every
//! round) ends the rounds.
class WorkingSet::Visitor final : public RowVisitor {
 public:
  Visitor(WorkingSet& ws, int n) : ws_(ws), n_(n) {}
  void operator()(int row) override { join({ActiveConstraint::Kind::kRow, row}); }
  void join(const ActiveConstraint& c) {
    changed = true;
    ++ws_.changes_;
    if (std::find(ws_.members_.begin(), ws_.members_.end(), c) != ws_.members_.end() ||
        std::find(ws_.dropped_.begin(), ws_.dropped_.end(), c) != ws_.dropped_.end()) {
      stuck = true;
      return;
    }
    if (static_cast<int>(ws_.members_.size()) < n_) ws_.members_.push_back(c);
  }
  bool changed = false;
  bool stuck = false;

 private:
  WorkingSet& ws_;
  int n_;
};

// The normals of members first..nw-1 as columns of V (row-major, so that one forward
// substitution serves them all) and their residuals at the unconstrained optimum. Members kept
// from the last round keep theirs (the factor is the same throughout).
void WorkingSet::add_columns(const Problem& p, int first, int nw) {
  const int n = p.n, ldv = static_cast<int>(v_.cols());
  auto a = a_.head(n);
  const Eigen::Map<const Eigen::VectorXd> xu(p.x_unc, n);
  for (int k = first; k < nw; ++k) {
    const ActiveConstraint& c = members_[static_cast<size_t>(k)];
    double b;
    if (c.kind == ActiveConstraint::Kind::kRow) {
      b = p.rows->normal(c.index, a.data());
    } else {
      const bool upper = c.kind == ActiveConstraint::Kind::kUpper;
      a.setZero();
      a(c.index) = upper ? 1.0 : -1.0;
      b = upper ? p.ub[c.index] : -p.lb[c.index];
    }
    r_(k) = a.dot(xu) - b;
    for (int i = 0; i < n; ++i) v_(i, k) = a(i);
  }
  if (nw > first) dense::forward_rows(p.l, p.ldl, p.inv_diag, n, &v_(0, first), nw - first, ldv);
}

// S = V'V (lower triangle), then its Cholesky factor in place. A member whose pivot fails depends
// on the earlier ones: in the first round it leaves (removing member k leaves the factor's
// columns before k valid, without row k, so the factorisation resumes at k); in later rounds the
// rounds end. Returns the members left, -1 to give up.
int WorkingSet::factor_schur(const Problem& p, int round, int nw) {
  const int n = p.n, ldv = static_cast<int>(v_.cols()), lds = static_cast<int>(s_.rows());
  if (nw > 0) dense::gram_lower_rows(v_.data(), ldv, n, nw, s_.data(), lds);
  for (int k = 0; k < nw; ++k)
    if (!std::isfinite(s_(k, k))) return -1;  // a non-finite normal
  dropped_.clear();
  int first = 0;
  while (nw > 0) {
    // The first member whose pivot fails (nw if none); the columns after it are untouched S.
    const int k = dense::cholesky_prefix(s_.data(), lds, s_.data(), lds, nw, s_inv_.data(), first, p.settings->guess_pivot);
    if (k == nw) break;
    if (round > 0) return -1;
    // Member k leaves: its column of V and residual, its row and column of S and the factor.
    dropped_.push_back(members_[static_cast<size_t>(k)]);
    dense::remove_row_column_lower(s_.data(), lds, nw, k);
    for (int j = k; j + 1 < nw; ++j) {
      members_[static_cast<size_t>(j)] = members_[static_cast<size_t>(j + 1)];
      r_(j) = r_(j + 1);
      for (int i = 0; i < n; ++i) v_(i, j) = v_(i, j + 1);
    }
    members_.pop_back();
    --nw;
    first = k;
    ++changes_;
  }
  return nw;
}

// y = S^-1 r, x = x_unc - L^-T V y. False if x is not finite.
bool WorkingSet::point(const Problem& p, int nw) {
  const int n = p.n, lds = static_cast<int>(s_.rows());
  auto y = y_.head(nw);
  y = r_.head(nw);
  if (nw > 0) {
    dense::forward(s_.data(), lds, s_inv_.data(), nw, y.data());
    dense::backward(s_.data(), lds, s_inv_.data(), nw, y.data());
  }
  auto t = t_.head(n);
  t.setZero();  // member by member: independent sums (a dot product per row is latency-bound)
  for (int k = 0; k < nw; ++k) {
    const double yk = y(k);
    for (int i = 0; i < n; ++i) t(i) += v_(i, k) * yk;
  }
  dense::backward(p.l, p.ldl, p.inv_diag, n, t.data());
  auto x = x_.head(n);
  x = Eigen::Map<const Eigen::VectorXd>(p.x_unc, n) - t;
  return x.allFinite();
}

// Dual check: members with a multiplier below -tolerance leave (their columns move with the rest).
void WorkingSet::drop_negative(const Problem& p, int nw, Visitor& visit) {
  const int n = p.n;
  const auto y = y_.head(nw);
  const double dtol = p.settings->guess_dual_tolerance * (1.0 + (nw > 0 ? y.cwiseAbs().maxCoeff() : 0.0));
  int keep = 0;
  for (int k = 0; k < nw; ++k) {
    if (y_(k) < -dtol) {
      visit.changed = true;
      ++changes_;
      continue;
    }
    if (keep != k) {
      members_[static_cast<size_t>(keep)] = members_[static_cast<size_t>(k)];
      r_(keep) = r_(k);
      y_(keep) = y_(k);
      for (int i = 0; i < n; ++i) v_(i, keep) = v_(i, k);
    }
    ++keep;
  }
  members_.resize(static_cast<size_t>(keep));
}

bool WorkingSet::solve(const double* l, int ldl, const double* inv_diag, int n, const double* x_unc,
                       const double* lb, const double* ub, RowSource& rows, std::span<const ActiveConstraint> guess,
                       const Settings& settings) {
  const int max_n = static_cast<int>(v_.rows());
  changes_ = 0;
  members_.clear();
  if (n < 1 || n > max_n) return false;
  for (const ActiveConstraint& c : guess) {
    if (static_cast<int>(members_.size()) >= n) break;
    if (c.kind == ActiveConstraint::Kind::kRow) {
      members_.push_back(c);
    } else if (c.index >= 0 && c.index < n &&
               std::isfinite(c.kind == ActiveConstraint::Kind::kLower ? lb[c.index] : ub[c.index])) {
      members_.push_back(c);
    }
  }
  const Problem p{l, ldl, inv_diag, n, x_unc, lb, ub, &rows, &settings};
  const double primal_tol = settings.guess_primal_tolerance;
  int computed = 0;  // members 0..computed-1 have their column of V (L^-1 normal) and residual
  for (int round = 0; round < settings.guess_rounds; ++round) {
    int nw = static_cast<int>(members_.size());
    if (nw > n) return false;
    add_columns(p, computed, nw);
    nw = factor_schur(p, round, nw);
    if (nw < 0 || !point(p, nw)) return false;
    Visitor visit(*this, n);
    drop_negative(p, nw, visit);
    computed = static_cast<int>(members_.size());
    // Primal: bounds, then every row of the source (members hold with equality, to rounding).
    const auto x = x_.head(n);
    for (int i = 0; i < n; ++i) {
      if (x(i) < lb[i] - primal_tol * (1.0 + std::abs(lb[i]))) visit.join({ActiveConstraint::Kind::kLower, i});
      else if (x(i) > ub[i] + primal_tol * (1.0 + std::abs(ub[i]))) visit.join({ActiveConstraint::Kind::kUpper, i});
    }
    rows.violated(x.data(), primal_tol, visit);
    if (visit.stuck) return false;
    if (!visit.changed) return true;
  }
  return false;
}

}  // namespace fmpc::qp
