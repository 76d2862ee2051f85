// Setup: the model (constants of a controller's run) and the data's buffers, sized once.
#include "impl.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace fmpc::controller {

namespace {
Eigen::Vector3d fibonacci(int s, int count) {
  const double zc = 1.0 - 2.0 * (s + 0.5) / count;
  const double r = std::sqrt(std::max(0.0, 1.0 - zc * zc));
  const double phi = s * 2.399963229728653;  // golden angle
  return Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), zc);
}

[[noreturn]] void fail_formation(const std::string& field, const std::string& value, const std::string& problem) {
  throw std::invalid_argument("formation." + field + ": " + value + " " + problem);
}

std::string vec_str(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return s.str();
}

bool hard(ConstraintMode m) { return m == ConstraintMode::kHard || m == ConstraintMode::kBoth; }
bool soft(ConstraintMode m) { return m == ConstraintMode::kSoft || m == ConstraintMode::kBoth; }
}  // namespace

NormalSet::NormalSet() {
  for (int k = 0; k < kNormals; ++k) n[k] = fibonacci(k, kNormals);
  // Covering angle by a dense sampling (spacing about 0.018 rad), plus a safety of 0.02 rad.
  const int samples = 40000;
  double worst = 1.0;
  for (int s = 0; s < samples; ++s) {
    const Eigen::Vector3d d = fibonacci(s, samples);
    double best = -1.0;
    for (const auto& v : n) best = std::max(best, v.dot(d));
    worst = std::min(worst, best);
  }
  cos_beta = std::cos(std::acos(worst) + 0.02);
}

const NormalSet& normals() {
  static const NormalSet set;
  return set;
}

void validate_formation(const ControllerSettings& s, const FormationData& f) {
  if (f.id < 0) fail_formation("id", std::to_string(f.id), "must not be negative");
  if (!f.displacement.allFinite()) fail_formation("displacement", vec_str(f.displacement), "must be finite");
  if (static_cast<int>(f.neighbours.size()) > s.max_neighbours)
    fail_formation("neighbours", std::to_string(f.neighbours.size()),
                   "exceed controller.max_neighbours (" + std::to_string(s.max_neighbours) + ")");
  for (size_t a = 0; a < f.neighbours.size(); ++a) {
    const auto& nb = f.neighbours[a];
    const std::string field = "neighbours[" + std::to_string(a) + "]";
    if (nb.id < 0) fail_formation(field + ".id", std::to_string(nb.id), "must not be negative");
    if (nb.id == f.id) fail_formation(field + ".id", std::to_string(nb.id), "is the quadcopter itself");
    for (size_t b = 0; b < a; ++b)
      if (f.neighbours[b].id == nb.id) fail_formation(field + ".id", std::to_string(nb.id), "is listed twice");
    if (!nb.displacement.allFinite()) fail_formation(field + ".displacement", vec_str(nb.displacement), "must be finite");
  }
  if (s.reference == ReferenceKind::kPredefined && f.predefined_reference.empty())
    fail_formation("predefined_reference", "[]", "must not be empty with controller.reference = predefined");
  for (size_t k = 0; k < f.predefined_reference.size(); ++k)
    if (!f.predefined_reference[k].allFinite())
      fail_formation("predefined_reference[" + std::to_string(k) + "]", vec_str(f.predefined_reference[k]), "must be finite");
}

Capacity::Capacity(const ControllerSettings& s) {
  const int hp = s.prediction_horizon;
  const bool col_hard = hard(s.collision.constraints), con_hard = hard(s.connectivity.constraints);
  const bool col_averaged = s.collision.form == DistanceForm::kAveraged;
  const bool con_averaged = s.connectivity.form == DistanceForm::kAveraged;
  others = s.max_neighbours + s.max_sensed;
  links = s.max_neighbours;
  // Safety cells (robust, issue 13): one per neighbour, per sensed quadcopter (as many as can be
  // within reach, safety_cell_capacity) and per obstacle.
  const bool robust_cells = s.formulation == Formulation::kRobust && col_hard && !col_averaged;
  cells = robust_cells ? s.max_neighbours + safety_sensing_capacity(s) + s.max_obstacles : 0;
  // Plane rows: buffered Voronoi cells and obstacle tangent planes (per-step collision form),
  // the workspace box; explicit rows: Eq. 25 (averaged collision form), Eq. 29 (averaged
  // connectivity form); connectivity polytopes (per-step connectivity form).
  step_rows = (col_hard && !col_averaged ? hp * (others + s.max_obstacles) : 0) + cells + (s.workspace.enabled ? 6 * hp : 0);
  explicit_rows = (col_hard && col_averaged ? others + s.max_obstacles : 0) + (con_hard && con_averaged ? links : 0);
  conn_blocks = con_hard && !con_averaged ? hp * links : 0;
  rate_rows = s.rate_limited() ? 6 * s.control_horizon : 0;
  groups = others + s.max_obstacles + links + 3;  // ..., the cells, the rate rows, the workspace (last)
  n_max = 3 * s.control_horizon + kMaxSlacks;
  // Screened rows handed to the solver (fast path); the reference path (fast_path = false)
  // hands every row and is sized for all of them.
  const int all = step_rows + explicit_rows + conn_blocks * kNormals;
  m_max = (s.fast_path ? std::min(all, kMaxSolverRows) : all) + rate_rows;
}

std::vector<RateRow> rate_rows(const ControllerSettings& s);  // rate.cpp

Model::Model(const ControllerSettings& settings, const FormationData& formation)
    : s(settings), fm(formation), cap(settings),
      hz(settings.prediction_horizon, settings.control_horizon, settings.period, settings.plans_end_at_rest()),
      hp(settings.prediction_horizon), hu(settings.control_horizon), n(3 * settings.control_horizon),
      T(settings.period), agent_id(formation.id) {
  col_hard = hard(s.collision.constraints);
  col_soft = soft(s.collision.constraints);
  con_hard = hard(s.connectivity.constraints);
  con_soft = soft(s.connectivity.constraints);
  if (s.collision.plane == Plane::kXY) mask_col = Eigen::Vector3d(1.0, 1.0, 0.0);
  weight_mask = Eigen::VectorXd::Zero(hp);
  for (int t = 0; t < hp; ++t) weight_mask(t) = (t + 1 >= s.first_penalized_step) ? 1.0 : 0.0;  // Eq. 7: from Hw
  G = hz.lhat.transpose() * weight_mask.asDiagonal() * hz.lhat;
  G_kron = Eigen::MatrixXd::Zero(n, n);
  for (int a = 0; a < hu; ++a)
    for (int b = 0; b < hu; ++b)
      for (int d = 0; d < 3; ++d) G_kron(3 * a + d, 3 * b + d) = G(a, b);
  face_offset = 0.5 * (s.connectivity.max_distance - s.collision.margin) * normals().cos_beta;
  t_lhat.assign(static_cast<size_t>(hp) * hu, 0.0);
  for (int t = 0; t < hp; ++t)
    for (int k = 0; k < hu; ++k) t_lhat[static_cast<size_t>(t) * hu + k] = T * hz.lhat(t, k);
  lb = ub = Eigen::VectorXd::Zero(n);
  for (int k = 0; k < hu; ++k) {
    lb.segment<3>(3 * k) = s.velocity_min;  // A.16-A.17 as box bounds
    ub.segment<3>(3 * k) = s.velocity_max;
  }
  rate = rate_rows(s);
  n_groups = cap.groups;
  base_obstacle = cap.others;
  base_link = base_obstacle + s.max_obstacles;
  cell_group = n_groups - 3;
  rate_group = n_groups - 2;
  workspace_group = n_groups - 1;
  robust_safety = cap.cells > 0;
  vmax = mask_col.cwiseProduct(s.velocity_max.cwiseAbs().cwiseMax(s.velocity_min.cwiseAbs())).norm();
  reach = s.collision.safety_distance + s.collision.margin + 2.0 * T * vmax + 0.1;
  for (size_t a = 0; a < fm.neighbours.size(); ++a) neighbour_index.emplace_back(fm.neighbours[a].id, static_cast<int>(a));
  std::sort(neighbour_index.begin(), neighbour_index.end());
}

int Model::neighbour_of(std::int32_t id) const {
  const auto it = std::lower_bound(neighbour_index.begin(), neighbour_index.end(), std::make_pair(id, -1));
  return it != neighbour_index.end() && it->first == id ? it->second : -1;
}

}  // namespace fmpc::controller

namespace fmpc {

using namespace controller;

Controller::Impl::Impl(const ControllerSettings& settings, const FormationData& formation_data)
    : model(settings, formation_data), s(model.s), hz(model.hz), hp(model.hp), hu(model.hu), n(model.n), T(model.T),
      lb(model.lb), ub(model.ub), Lh(Eigen::MatrixXd::Zero(model.n, model.n)),
      solver(model.cap.n_max, model.cap.m_max), working_set(model.n), projector(5, std::max(1, model.cap.cells)) {
  const Capacity& cap = model.cap;
  formation = model.fm;
  committed.U = Eigen::VectorXd::Zero(n);
  current.U = Eigen::VectorXd::Zero(n);
  others.resize(cap.others);
  for (auto& o : others) o.Y = Eigen::Matrix3Xd::Zero(3, hp);
  sumZ = w = Xlin = Xlin_cur = X = q = Eigen::Matrix3Xd::Zero(3, hp);
  M = suffix = Eigen::Matrix3Xd::Zero(3, 3 * hp);
  e0 = scratch3 = Eigen::Matrix3Xd::Zero(3, hp);
  Ulin = Ulin_cur = U = Uunc = f = grad = pair_sums = Eigen::VectorXd::Zero(n);
  H = Eigen::MatrixXd::Zero(n, n);
  rows.resize(cap.step_rows);
  rows_by_t.assign(cap.step_rows, 0);
  rows_t_start.assign(hp + 1, 0);
  // One row per other quadcopter and obstacle at a step (and the safety cells at step 0), 4
  // workspace rows in x-y, 4 box edges.
  cell_a.assign(cap.others + s.max_obstacles + cap.cells + 8, Eigen::Vector2d::Zero());
  cell_b.assign(cap.others + s.max_obstacles + cap.cells + 8, 0.0);
  conn.resize(cap.conn_blocks);
  Aexp.setZero(cap.explicit_rows, n);
  Gsoft = Eigen::MatrixXd::Zero(n, cap.others + s.max_obstacles + cap.links);  // one per pair, hard rows or not
  bexp = Eigen::VectorXd::Zero(cap.explicit_rows);
  exp_group.assign(cap.explicit_rows, 0);
  step_in.assign(cap.step_rows, 0);
  exp_in.assign(cap.explicit_rows, 0);
  conn_in.assign(conn.size() * kNormals, 0);
  rate_in.assign(model.rate.size(), 0);
  slot_of_group.assign(model.n_groups, -1);
  max_m = cap.m_max;
  const int n_max = cap.n_max;
  Aq.resize(max_m, n_max);  // every row is zeroed when it is written (write_row)
  bq = Eigen::VectorXd::Zero(max_m);
  sel_kind.assign(max_m, RowKind::kSeparation);
  sel_index.assign(max_m, 0);
  sel_group.assign(max_m, 0);
  Hq = Eigen::MatrixXd::Zero(n_max, n_max);
  fq = lbq = ubq = xq = Eigen::VectorXd::Zero(n_max);
  obs_idx.assign(std::max(1, s.max_obstacles), 0);
  obs_dist.assign(std::max(1, s.max_obstacles), 0.0);
  plan_out.assign(hu, Eigen::Vector3d::Zero());
  predicted_out.assign(hp, Eigen::Vector3d::Zero());
  Lq = Eigen::MatrixXd::Zero(n_max, n_max);
  a_compact.reset(new double[std::max<size_t>(1, static_cast<size_t>(max_m) * n_max)]);
  U_keep = grad_keep = Eigen::VectorXd::Zero(n);
  xq_keep = Eigen::VectorXd::Zero(n_max);
  X_keep = Eigen::Matrix3Xd::Zero(3, hp);
  group_of_slot.assign(kMaxSlacks, -1);
  for (auto& mem : memory) {
    mem.entries.reserve(n_max);
    mem.unconstrained = Eigen::VectorXd::Zero(n);
  }
  warm_guess.reserve(n_max);
  Lh_inv = Eigen::VectorXd::Zero(n);
  other_of_neighbour.assign(model.fm.neighbours.size(), -1);
  non_neighbours.reserve(cap.others);
  nearest.reserve(cap.others);
  proj_A = Eigen::MatrixXd::Zero(std::max(1, cap.cells), 5);
  proj_b = Eigen::VectorXd::Zero(std::max(1, cap.cells));
  iteration_budget = model.robust_safety ? kStepIterationBudget : 0;
}

}  // namespace fmpc
