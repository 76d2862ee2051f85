// Proofs that the plain QP has no solution (issue 4), so that the step goes to the relaxed QP
// without running the plain one to its failure: one row alone, the relaxed QP's multipliers
// (Farkas), the cell of one predicted step (docs/controller.md, "The fast path").
#include "impl.hpp"

#include <fmpc/mpc/polygon.hpp>

#include <algorithm>
#include <cmath>

namespace fmpc {

using namespace controller;

// Issue 4: proves the plain QP infeasible when one row alone cannot hold anywhere in the
// velocity box (min over lb <= U <= ub of a'U > b), so that the step goes to the relaxed QP
// without first running the plain one to its failure. Cheap: the box is the same for every
// input (velocity_min / velocity_max), so a step row a'x(t+1) <= b has min a'x0 + T (t+1) c with
// c = sum_d min(a_d vmin_d, a_d vmax_d). Connectivity faces are not checked (never alone
// infeasible in practice; a missed certificate only costs time).
bool Controller::Impl::certify_infeasible() const {
  const Eigen::Vector3d& vmin = s.velocity_min;
  const Eigen::Vector3d& vmax = s.velocity_max;
  for (int i = 0; i < n_rows; ++i) {
    const StepRow& r = rows[i];
    double lo = 0.0, hi = 0.0;
    for (int d = 0; d < 3; ++d) {
      lo += std::min(r.a(d) * vmin(d), r.a(d) * vmax(d));
      hi += std::max(r.a(d) * vmin(d), r.a(d) * vmax(d));
    }
    const double steps = T * (r.t + 1);  // sum_s Lhat(t, s) = t + 1
    const double at_x0 = r.a.dot(x0_cache);
    const double least = at_x0 + steps * lo - r.b;
    if (least > kCertifyMargin * (1.0 + std::abs(r.b) + std::abs(at_x0) + steps * (hi - lo))) return true;
  }
  for (int i = 0; i < n_exp; ++i) {
    double lo = 0.0, hi = 0.0;
    for (int j = 0; j < n; ++j) {
      const double a = Aexp(i, j);
      lo += std::min(a * lb(j), a * ub(j));
      hi += std::max(a * lb(j), a * ub(j));
    }
    if (lo - bexp(i) > kCertifyMargin * (1.0 + std::abs(bexp(i)) + (hi - lo))) return true;
  }
  return false;
}

// Farkas certificate from the relaxed QP just solved: its row multipliers y >= 0 aggregate the
// rows into one, y'A U <= y'b (U part); if that row alone cannot hold anywhere in the velocity
// box (min over the box of y'A U > y'b), the plain QP has no solution (LP duality).
bool Controller::Impl::certify_by_multipliers() const {
  const auto active = solver.active_set();
  const auto mult = solver.active_multipliers();
  double b_agg = 0.0;
  grad_keep.setZero();
  for (size_t k = 0; k < active.size(); ++k) {
    const auto& c = active[k];
    if (c.kind != qp::ActiveConstraint::Kind::kRow || c.index >= m_sel) continue;
    const double y = mult(static_cast<Eigen::Index>(k));
    if (!(y > 0.0)) continue;
    grad_keep += y * Aq.row(c.index).head(n).transpose();
    b_agg += y * bq(c.index);
  }
  double lo = 0.0, hi = 0.0;
  for (int j = 0; j < n; ++j) {
    const double a = grad_keep(j);
    lo += std::min(a * lb(j), a * ub(j));
    hi += std::max(a * lb(j), a * ub(j));
  }
  return std::isfinite(lo) && lo - b_agg > kCertifyMargin * (1.0 + std::abs(b_agg) + (hi - lo));
}

// Issue 4, standing deadlocks of hard rows: proves the plain QP infeasible when the step rows of
// one predicted step t have no common point among the positions reachable at t + 1,
// x0 + T (t + 1) [vmin, vmax] (each input lies in the box, sum_s Lhat(t, s) = t + 1 and
// Lhat >= 0, so that box is exactly the reachable set). In a deadlock of buffered Voronoi cells
// the cell of a quadcopter pressed by three others is empty: no single row, and no multiplier
// aggregate of the relaxed QP, shows it, and the plain QP used to be solved to its failure
// (~150 us) at every such step. Rows in the collision plane (a_z = 0) and axis-aligned rows
// (workspace) only; any other row at t leaves that t unchecked. The test is done on the rows
// loosened by kCertifyMargin (relative, as in certify_infeasible): the loosened region is a
// bounded convex polygon (box edges included), empty iff none of the intersections of two of
// its edge lines satisfies every loosened row. Empty means that no point satisfies all rows to
// within that margin, far beyond the solver's tolerance, so the plain QP fails on the reference
// path too and its relaxed QP (the one already solved) is the result.
bool Controller::Impl::certify_by_cells() {
  const Eigen::Vector3d& vmin = s.velocity_min;
  const Eigen::Vector3d& vmax = s.velocity_max;
  if (!vmin.allFinite() || !vmax.allFinite()) return false;
  // Step rows bucketed by t (counting sort; capacities sized at setup).
  std::fill(rows_t_start.begin(), rows_t_start.end(), 0);
  for (int i = 0; i < n_rows; ++i) ++rows_t_start[rows[i].t + 1];
  for (int t = 0; t < hp; ++t) rows_t_start[t + 1] += rows_t_start[t];
  for (int i = 0; i < n_rows; ++i) rows_by_t[rows_t_start[rows[i].t]++] = i;
  for (int t = hp; t > 0; --t) rows_t_start[t] = rows_t_start[t - 1];
  rows_t_start[0] = 0;
  for (int t = 0; t < hp; ++t) {
    const int first = rows_t_start[t], last = rows_t_start[t + 1];
    if (last - first < 2) continue;  // one row alone: certify_infeasible's case
    // The verdict costs O(rows^3): beyond kCertifyRows rows at one step (a dense crowd's safety
    // cells at step 0) it would cost more than the plain QP it saves; the step is left unchecked.
    if (last - first > kCertifyRows) continue;
    const double reach = T * (t + 1);
    double zlo = x0_cache.z() + reach * vmin.z(), zhi = x0_cache.z() + reach * vmax.z();
    Eigen::Vector2d lo(x0_cache.x() + reach * vmin.x(), x0_cache.y() + reach * vmin.y());
    Eigen::Vector2d hi(x0_cache.x() + reach * vmax.x(), x0_cache.y() + reach * vmax.y());
    int k = 0;
    bool usable = true;
    for (int r = first; r < last && usable; ++r) {
      const StepRow& row = rows[rows_by_t[r]];
      const double at_x0 = row.a.dot(x0_cache);
      double range = 0.0;
      for (int d = 0; d < 3; ++d) range += std::abs(row.a(d)) * (vmax(d) - vmin(d));
      const double b = row.b + kCertifyMargin * (1.0 + std::abs(row.b) + std::abs(at_x0) + reach * range);
      if (row.a.z() != 0.0) {
        if (row.a.x() != 0.0 || row.a.y() != 0.0) usable = false;  // a 3-D row: not handled
        else if (row.a.z() > 0.0) zhi = std::min(zhi, b / row.a.z());
        else zlo = std::max(zlo, b / row.a.z());
        continue;
      }
      if (k + 4 >= static_cast<int>(cell_a.size())) usable = false;  // room for the box edges
      else {
        cell_a[k] = row.a.head<2>();
        cell_b[k++] = b;
      }
    }
    if (!usable) continue;
    const double z_tol = kCertifyMargin * (1.0 + std::abs(x0_cache.z()) + reach * (vmax.z() - vmin.z()));
    if (zlo - z_tol > zhi + z_tol) return true;  // only axis-aligned z rows: certify_infeasible's case, kept for completeness
    // Box edges (the bounds are met by the solver to its tolerance: loosened too).
    const double box_tol = kCertifyMargin * (1.0 + x0_cache.head<2>().cwiseAbs().maxCoeff() + reach * (vmax - vmin).head<2>().maxCoeff());
    cell_a[k] = Eigen::Vector2d(1.0, 0.0), cell_b[k++] = hi.x() + box_tol;
    cell_a[k] = Eigen::Vector2d(-1.0, 0.0), cell_b[k++] = -lo.x() + box_tol;
    cell_a[k] = Eigen::Vector2d(0.0, 1.0), cell_b[k++] = hi.y() + box_tol;
    cell_a[k] = Eigen::Vector2d(0.0, -1.0), cell_b[k++] = -lo.y() + box_tol;
    const auto n_edges = static_cast<std::size_t>(k);
    if (polygon_verdict({cell_a.data(), n_edges}, {cell_b.data(), n_edges}) == PolygonVerdict::kEmpty) return true;
  }
  return false;
}

}  // namespace fmpc
