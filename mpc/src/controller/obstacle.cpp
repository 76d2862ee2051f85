// Static obstacles (Assumption 4: avoided through their nearest point): the nearest ones first
// up to the capacity, each with its tangent planes (per-step form; Eq. 25 in the averaged form,
// averaged.cpp) and its soft term.
#include "impl.hpp"

#include <cmath>

namespace fmpc {

using namespace controller;

// Nearest first up to the capacity (insertion into a fixed buffer sorted by clearance).
void Controller::Impl::order_obstacles(const StepInput& in) {
  const bool planar = s.collision.plane == Plane::kXY;
  n_obs = 0;
  for (int k = 0; k < static_cast<int>(in.obstacles.size()); ++k) {
    const double c = clearance(in.obstacles[k], x0_cache, planar);
    if (!std::isfinite(c) || s.max_obstacles == 0) continue;
    if (n_obs == s.max_obstacles && c >= obs_dist[n_obs - 1]) continue;
    int at = n_obs < s.max_obstacles ? n_obs++ : n_obs - 1;
    while (at > 0 && obs_dist[at - 1] > c) {
      obs_dist[at] = obs_dist[at - 1];
      obs_idx[at] = obs_idx[at - 1];
      --at;
    }
    obs_dist[at] = c;
    obs_idx[at] = k;
  }
}

bool Controller::Impl::obstacle_pair(const Obstacle& ob, int group) {
  const auto& col = s.collision;
  const Eigen::Vector3d& x0 = x0_cache;
  const bool planar = col.plane == Plane::kXY;
  const double D = col.safety_distance;
  const double eps_col = std::min(0.1 * D, 0.5 * col.soft_range);
  const Eigen::Vector3d c0 = nearest_point(ob, x0, planar);
  Eigen::Vector3d away = model.masked(x0 - c0);
  if (away.norm() < 1e-9) {
    const Eigen::Vector3d centre = ob.type == Obstacle::Type::kBox ? Eigen::Vector3d(0.5 * (ob.min + ob.max)) : ob.center;
    away = model.masked(x0 - centre);
    if (away.norm() < 1e-9) away = Eigen::Vector3d::UnitX();
  }
  away.normalize();
  if (col.form == DistanceForm::kAveraged) {
    for (int t = 0; t < hp; ++t) e0.col(t) = model.masked(x0 - c0);
    averaged_pair(terms::Limit::kCollision, group, model.mask_col, D, col.gain, col.soft_range, eps_col, model.col_soft,
                  model.col_hard, D + col.margin);
    return false;
  }
  for (int t = 0; t < hp; ++t) scratch3.col(t) = nearest_point(ob, Xlin.col(t), planar);
  if (model.col_soft)
    per_step_soft(terms::Limit::kCollision, scratch3, model.mask_col, D, col.gain, col.soft_range, eps_col, away);
  if (model.col_hard) {
    for (int t = 0; t < hp; ++t) {
      Eigen::Vector3d d = model.masked(Xlin.col(t) - scratch3.col(t));
      const double dn = d.norm();
      d = dn > 1e-9 ? Eigen::Vector3d(d / dn) : away;
      // Tangent plane at the nearest point: d'(x - c) >= D + margin.
      add_plane_row(t, group, RowKind::kObstacle, -d, -d.dot(scratch3.col(t)) - (D + col.margin));
    }
  }
  return model.col_soft;
}

}  // namespace fmpc
