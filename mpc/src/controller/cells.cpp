// Safety at any density (issue 13, docs/controller.md): the safety cells of the first input, the
// cap on who is avoided along the horizon, and the safe fallback. Robust formulation only.
//
// A safety cell keeps x(k+1|k) = x_i + T u(k|k) in the buffered Voronoi cell of the CURRENT
// positions: for every other quadcopter j within reach, the half-space beyond the bisector of
// x_i and x_j by (D + margin)/2; for every obstacle, the half-space beyond the plane tangent at
// its nearest point by D + margin. The rows never get a slack; if no QP answers, the fallback is
// the first input nearest the desired one within the cells and the velocity box. When every
// quadcopter does so, each one's segment over the period stays in its own half-space of every
// pair, and no pair comes closer than D + margin (up to sensing errors): the argument and its
// assumptions are in docs/controller.md.
#include "impl.hpp"

#include <algorithm>
#include <cmath>

namespace fmpc {

using namespace controller;

namespace {
using Vector5d = Eigen::Matrix<double, 5, 1>;
using Matrix5d = Eigen::Matrix<double, 5, 5>;
}  // namespace

double safety_reach(const ControllerSettings& s) {
  const Eigen::Vector3d mask = s.collision.plane == Plane::kXY ? Eigen::Vector3d(1, 1, 0) : Eigen::Vector3d::Ones();
  const double vmax = mask.cwiseProduct(s.velocity_max.cwiseAbs().cwiseMax(s.velocity_min.cwiseAbs())).norm();
  return s.collision.safety_distance + s.collision.margin + 2.0 * s.period * vmax + 0.1;
}

int safety_sensing_capacity(const ControllerSettings& s) {
  // Quadcopters at least D apart within the reach r: their balls of radius D/2 are disjoint and
  // lie in the ball of radius r + D/2 around this one, so at most ((r + D/2) / (D/2))^dim - 1.
  const double D = s.collision.safety_distance;
  if (s.formulation != Formulation::kRobust || !(D > 0.0)) return std::max(0, s.max_sensed);
  const double ratio = (safety_reach(s) + 0.5 * D) / (0.5 * D);
  const double bound = std::pow(ratio, s.collision.plane == Plane::kXY ? 2.0 : 3.0) - 1.0;
  return std::max(s.max_sensed, static_cast<int>(std::min(bound, 4096.0)));
}

// Robust: only the nearest max_sensed others (collision plane) are avoided along the horizon
// (planning rows and soft terms); the safety cells cover every one within reach.
void Controller::Impl::cap_avoided(const Eigen::Vector3d& x0) {
  nearest.clear();
  for (int i = 0; i < n_others; ++i)
    if (others[i].avoid) nearest.emplace_back(model.plane_distance(others[i].now, x0), i);
  const int keep = std::max(0, s.max_sensed);
  if (static_cast<int>(nearest.size()) <= keep) return;
  std::nth_element(nearest.begin(), nearest.begin() + keep, nearest.end());
  for (size_t r = static_cast<size_t>(keep); r < nearest.size(); ++r) others[nearest[r].second].avoid = false;
}

void Controller::Impl::cell_rows(const StepInput& in) {
  const Eigen::Vector3d& x0 = x0_cache;
  const int first_cell = n_rows;
  const auto& col = s.collision;
  const double half = 0.5 * (col.safety_distance + col.margin);
  // d from p to us in the collision plane (any direction if on top of each other).
  auto away_from = [&](const Eigen::Vector3d& p, double& dist) {
    Eigen::Vector3d d = model.masked(x0 - p);
    dist = d.norm();
    return dist > 1e-9 ? Eigen::Vector3d(d / dist) : Eigen::Vector3d::UnitX();
  };
  // A quadcopter at p now (it keeps its own cell): d'(x(k+1) - mid) >= (D + margin)/2, mid the
  // midpoint of both positions (the buffered Voronoi cell).
  auto cell = [&](const Eigen::Vector3d& p) {
    double dist = 0.0;
    const Eigen::Vector3d d = away_from(p, dist);
    if (dist <= model.reach) add_plane_row(0, model.cell_group, RowKind::kCell, -d, -d.dot(0.5 * (x0 + p)) - half);
  };
  // Current positions: everyone sensed (all of in.sensed, not only those kept as others).
  for (const SensedAgent& a : in.sensed)
    if (a.id != model.agent_id && a.position.allFinite()) cell(a.position);
  // Known by a current message only (not sensed: outside the sensing radius, or the caller
  // senses nothing): its position as a sensed one.
  for (int i = 0; i < n_others; ++i)
    if (!others[i].sensed && !others[i].stale) cell(others[i].now);
  // Obstacles: the plane tangent at the nearest point, D + margin beyond it.
  for (int k = 0; k < n_obs; ++k) {
    const Obstacle& ob = in.obstacles[obs_idx[k]];
    const Eigen::Vector3d c = nearest_point(ob, x0, col.plane == Plane::kXY);
    Eigen::Vector3d d = model.masked(x0 - c);
    const double dist = d.norm();
    if (!(dist <= model.reach)) continue;
    if (dist < 1e-9) {  // on the surface (or inside): away from the centre
      const Eigen::Vector3d centre = ob.type == Obstacle::Type::kBox ? Eigen::Vector3d(0.5 * (ob.min + ob.max)) : ob.center;
      d = model.masked(x0 - centre);
      if (d.norm() < 1e-9) d = Eigen::Vector3d::UnitX();
    }
    d.normalize();
    add_plane_row(0, model.cell_group, RowKind::kCell, -d, -d.dot(c) - (col.safety_distance + col.margin));
  }
  n_firm_cells = n_rows - first_cell;
  // Known by an OLD message only, sent `age` ago from p. When the sensing radius covers the
  // reach, whoever is within reach is sensed (above), so one that is not is farther than the
  // reach now and needs no row. Otherwise its reachable set until the end of the period, a ball
  // of radius vmax (age + T) around p, is kept D + margin away like an obstacle (it may not have
  // seen us: no shared bisector). These rows are conservative, not recursively feasible: the
  // fallback gives them a slack of their own so that they never weaken the rows above.
  if (col.sensing_radius >= model.reach) return;
  for (int i = 0; i < n_others; ++i) {
    const Other& o = others[i];
    if (o.sensed || !o.stale) continue;
    const double grown = model.vmax * (std::max(0.0, in.time - o.position_stamp) + T);
    double dist = 0.0;
    const Eigen::Vector3d d = away_from(o.now, dist);
    if (dist <= model.reach + grown)
      add_plane_row(0, model.cell_group, RowKind::kCell, -d, -d.dot(o.now) - (col.safety_distance + col.margin + grown));
  }
}

// min |u - u_des|^2 + sum over two slacks of (kSlackQuadratic s^2 + kSlackLinear s) over the
// velocity box and s >= 0, subject to every safety cell a'(x0 + T u) - s <= b: the cells of
// current positions and obstacles (the first n_firm_cells) share the slack s1, with penalties
// kFirmFactor times larger, the conservative rows of old messages get s2. s1 = 0 whenever the
// firm cells and the box intersect (u = 0 does under the invariant of docs/controller.md), so
// the command keeps every firm cell whatever the conservative rows ask; otherwise it violates
// them as little as the penalty allows. Then at rest.
void Controller::Impl::safe_fallback(const Eigen::Vector3d& x0, const Eigen::Vector3d& u_des) {
  constexpr double kFirmFactor = 1e3;
  int m = 0, seen = 0;
  for (int i = 0; i < n_rows && m < proj_A.rows(); ++i) {
    const StepRow& r = rows[i];
    if (r.kind != RowKind::kCell) continue;
    proj_A.row(m).setZero();
    proj_A.row(m).head<3>() = T * r.a.transpose();
    proj_A(m, seen++ < n_firm_cells ? 3 : 4) = -1.0;
    proj_b(m) = r.b - r.a.dot(x0);
    ++m;
  }
  Vector5d f5, lb5, ub5;
  Matrix5d H5 = 2.0 * Matrix5d::Identity();
  H5(3, 3) = 2.0 * kFirmFactor * kSlackQuadratic;
  H5(4, 4) = 2.0 * kSlackQuadratic;
  f5.head<3>() = -2.0 * u_des;
  f5(3) = kFirmFactor * kSlackLinear;
  f5(4) = kSlackLinear;
  lb5.head<3>() = lb.head<3>();
  ub5.head<3>() = ub.head<3>();
  lb5.tail<2>().setZero();
  ub5.tail<2>().setConstant(kInf);
  U.setZero();
  if (projector.solve(H5, f5, lb5, ub5, proj_A.topRows(m), proj_b.head(m)) == qp::Status::kOptimal &&
      projector.solution().allFinite())
    U.head<3>() = projector.solution().head<3>();
  hz.positions(x0, U, X);
}

}  // namespace fmpc
