// Collision with another quadcopter: the buffered Voronoi planes (robust, per-step form; the
// averaged form is Eq. 25, averaged.cpp) and the pair's soft term.
#include "impl.hpp"

#include <algorithm>
#include <cmath>

namespace fmpc {

using namespace controller;

bool Controller::Impl::separation_pair(int i, const Other& o, const StepInput& in) {
  const auto& col = s.collision;
  const Eigen::Vector3d& x0 = x0_cache;
  const double D = col.safety_distance;
  const double eps_col = std::min(0.1 * D, 0.5 * col.soft_range);
  Eigen::Vector3d away = model.masked(x0 - o.now);
  if (away.norm() < 1e-9) away = Eigen::Vector3d::UnitX();
  away.normalize();
  if (col.form == DistanceForm::kAveraged) {
    for (int t = 0; t < hp; ++t) e0.col(t) = model.masked(x0 - o.Y.col(t));  // P_X x_i(k) - Y_j (Eq. 23)
    averaged_pair(terms::Limit::kCollision, i, model.mask_col, D, col.gain, col.soft_range, eps_col, model.col_soft,
                  model.col_hard, D + col.margin);
    return false;
  }
  // Pair the neighbour's plan with our plan of the same stamp (second pass), else the committed.
  const bool same_stamp = current.valid && std::abs(current.stamp - o.plan_stamp) < 1e-9 && current.stamp >= in.time - 1e-9;
  const Eigen::Matrix3Xd& own = same_stamp ? Xlin_cur : Xlin;
  if (model.col_soft) {
    if (o.has_plan) {
      per_step_soft(terms::Limit::kCollision, o.Y, model.mask_col, D, col.gain, col.soft_range, eps_col, away);
    } else {
      for (int t = 0; t < hp; ++t) scratch3.col(t) = o.now;
      per_step_soft(terms::Limit::kCollision, scratch3, model.mask_col, D, col.gain, col.soft_range, eps_col, away);
    }
  }
  if (model.col_hard) {
    const double half = 0.5 * (D + col.margin);
    if (o.has_plan) {
      // Buffered Voronoi cell per step: plane through the midpoint of both previous plans.
      for (int t = 0; t < hp; ++t) {
        Eigen::Vector3d d = model.masked(own.col(t) - o.Y.col(t));
        const double dn = d.norm();
        d = dn > 1e-9 ? Eigen::Vector3d(d / dn) : away;
        const Eigen::Vector3d mid = 0.5 * (own.col(t) + o.Y.col(t));
        add_plane_row(t, i, RowKind::kSeparation, -d, -d.dot(mid) - half);  // d'(x - mid) >= (D + margin)/2
      }
    } else {
      // Classic buffered Voronoi cell from both current positions, held for every step.
      const Eigen::Vector3d mid = 0.5 * (x0 + o.now);
      for (int t = 0; t < hp; ++t) add_plane_row(t, i, RowKind::kSeparation, -away, -away.dot(mid) - half);
    }
  }
  return model.col_soft;
}

}  // namespace fmpc
