// Every family's rows together: the build order of a step, the RowKind dispatch (value, normal,
// group, selection flag), the selection handed to the solver, the checks and the screening in
// their fixed order, and the slack groups with the relaxation policy.
#include "impl.hpp"

#include <algorithm>
#include <cmath>

namespace fmpc {

using namespace controller;

// Build order (it fixes the rows' order in every check and in the QP): the other quadcopters
// (collision), the obstacles nearest first, the safety cells of the first input (robust), the
// links (connectivity), the workspace box; then the soft terms' Hessian parts.
void Controller::Impl::build_rows_and_soft(const StepInput& in, const Eigen::Vector3d& x0) {
  (void)x0;  // = x0_cache
  n_rows = n_conn = n_exp = 0;
  n_soft = 0;
  pp_soft.setZero();
  q.setZero();
  M.setZero();
  h_soft = false;
  bool any_per_step_soft = false;
  for (int i = 0; i < n_others; ++i)
    if (others[i].avoid) any_per_step_soft |= separation_pair(i, others[i], in);
  order_obstacles(in);
  for (int k = 0; k < n_obs; ++k) any_per_step_soft |= obstacle_pair(in.obstacles[obs_idx[k]], model.base_obstacle + k);
  if (model.robust_safety) cell_rows(in);
  // Connectivity with every graph neighbour heard from (3-D distance).
  int link = 0;
  for (int i = 0; i < n_others && link < s.max_neighbours; ++i)
    if (others[i].neighbour >= 0) any_per_step_soft |= connectivity_pair(others[i], model.base_link + link++);
  if (s.workspace.enabled) workspace_rows();
  add_soft_hessians(any_per_step_soft);
}

// ---- RowKind dispatch ----

double Controller::Impl::row_value(RowKind kind, int index, const VecRef& Uv) const {
  switch (kind) {
    case RowKind::kSeparation:
    case RowKind::kObstacle:
    case RowKind::kWorkspace:
    case RowKind::kCell: return plane_value(index);
    case RowKind::kAveraged: return averaged_value(index, Uv);
    case RowKind::kRate: return rate_value(index, Uv);
    case RowKind::kFace: break;
  }
  return face_value(index, normals());
}

double Controller::Impl::dense_normal_to(RowKind kind, int index, double* a) const {
  switch (kind) {
    case RowKind::kSeparation:
    case RowKind::kObstacle:
    case RowKind::kWorkspace:
    case RowKind::kCell: return plane_normal(index, a);
    case RowKind::kAveraged: return averaged_normal(index, a);
    case RowKind::kRate: return rate_normal(index, a);
    case RowKind::kFace: break;
  }
  return face_normal(index, a);
}

int Controller::Impl::row_group(RowKind kind, int index) const {
  switch (kind) {
    case RowKind::kSeparation:
    case RowKind::kObstacle:
    case RowKind::kWorkspace:
    case RowKind::kCell: return rows[index].group;
    case RowKind::kAveraged: return exp_group[index];
    case RowKind::kRate: return model.rate_group;
    case RowKind::kFace: break;
  }
  return conn[index / kNormals].group;
}

int& Controller::Impl::selected(RowKind kind, int index) {
  switch (kind) {
    case RowKind::kSeparation:
    case RowKind::kObstacle:
    case RowKind::kWorkspace:
    case RowKind::kCell: return step_in[index];
    case RowKind::kAveraged: return exp_in[index];
    case RowKind::kRate: return rate_in[index];
    case RowKind::kFace: break;
  }
  return conn_in[index];
}

// ---- the rows handed to the solver ----

void Controller::Impl::write_row(int r, RowKind kind, int index) {
  double* row_out = &Aq(r, 0);  // row-major: the row is contiguous
  std::fill(row_out + n, row_out + Aq.cols(), 0.0);  // slack columns
  bq(r) = dense_normal_to(kind, index, row_out);
}

int Controller::Impl::select(RowKind kind, int index, int group) {
  int& flag = selected(kind, index);
  if (flag) return 0;
  if (m_sel >= max_m) {
    overflow = true;  // a row that should be handed over cannot be: the result is not exact
    return 1;
  }
  flag = m_sel + 1;
  sel_kind[m_sel] = kind;
  sel_index[m_sel] = index;
  sel_group[m_sel] = group;
  write_row(m_sel, kind, index);
  ++m_sel;
  return 1;
}

// Every candidate row is checked at Uv (positions in X); violated ones join the solver's set.
// In the relaxed QP a row of a group that has a slack is satisfied up to that slack. A dry run
// (the unconstrained optimum's check: the remembered-set path needs no rows) stops at the first.
int Controller::Impl::add_violated(const VecRef& Uv, bool relaxed, bool dry) {
  int violated = check_plane_rows(relaxed, dry);
  if (dry && violated) return 1;
  violated += check_averaged(Uv, relaxed, dry);
  if (dry && violated) return 1;
  violated += check_rate(Uv, relaxed, dry);
  if (dry && violated) return 1;
  return violated + check_faces(relaxed, dry);
}

void Controller::Impl::remembered_violations(const VecRef& Uv, double tol, qp::RowVisitor& visit) const {
  remembered_plane_rows(tol, visit);
  remembered_averaged(Uv, tol, visit);
  remembered_rate(Uv, tol, visit);
  remembered_faces(tol, visit);
}

void Controller::Impl::select_all() {
  for (int i = 0; i < n_rows; ++i) select(rows[i].kind, i, rows[i].group);
  for (int i = 0; i < n_exp; ++i) select(RowKind::kAveraged, i, exp_group[i]);
  for (int i = 0; i < static_cast<int>(model.rate.size()); ++i) select(RowKind::kRate, i, model.rate_group);
  for (int bi = 0; bi < n_conn; ++bi)
    for (int k = 0; k < kNormals; ++k) select(RowKind::kFace, bi * kNormals + k, conn[bi].group);
}

// Screening: rows near activity at the linearisation positions Xref (each family's own rule).
void Controller::Impl::select_near(const Eigen::Ref<const Eigen::Matrix3Xd>& Xref) {
  X = Xref;
  screen_plane_rows();
  screen_averaged();
  screen_rate();
  screen_faces();
}

void Controller::Impl::clear_selection() {
  for (int r = 0; r < m_sel; ++r) selected(sel_kind[r], sel_index[r]) = 0;
  m_sel = 0;
  overflow = false;
  for (int g = 0; g < model.n_groups; ++g) slot_of_group[g] = -1;
  for (int& g : group_of_slot) g = -1;
  n_slots = 0;
  relaxed_active = false;
  prepared_nq = 0;
  guess_pending = false;  // set for the relaxed QP (solve_screened)
  for (auto& mem : memory) ++mem.age;
}

// ---- slack groups: the relaxation policy ----

// Which groups may get a slack in the relaxed QP: every group but the workspace box (a wall is
// never traded for a slack of the collision or connectivity rows, docs/controller.md "Workspace
// box") and the safety cells (separation is never traded for anything, "Safety at any density").
// Groups: each other quadcopter's separation rows (or its Eq. 25 row), each obstacle, each link,
// the safety cells, the rate rows, the workspace. A family that must stay hard is excluded here.
bool Controller::Impl::relaxable(int group) const { return group != model.workspace_group && group != model.cell_group; }

void Controller::Impl::assign_slot(int r, int group) {
  if (!relaxable(group)) return;
  if (slot_of_group[group] < 0) {
    if (n_slots < kMaxSlacks) {
      group_of_slot[n_slots] = group;
      slot_of_group[group] = n_slots++;
    } else {
      slot_of_group[group] = group % kMaxSlacks;  // shared slack: a coarser, still valid relaxation
    }
  }
  if (r >= 0) Aq(r, n + slot_of_group[group]) = -1.0;
}

// Slacks for every group that has a candidate row, in the order select_all() would hand the rows
// over: the relaxed QP then has the same variables on every path and in every screening pass
// (its size stays fixed, so one factorisation and the warm start serve the whole step). A group
// none of whose rows is handed over keeps its slack at 0: it does not change the optimum.
void Controller::Impl::assign_all_slots() {
  for (int i = 0; i < n_rows; ++i) assign_slot(-1, rows[i].group);
  for (int i = 0; i < n_exp; ++i) assign_slot(-1, exp_group[i]);
  if (!model.rate.empty()) assign_slot(-1, model.rate_group);
  for (int bi = 0; bi < n_conn; ++bi) assign_slot(-1, conn[bi].group);
}

}  // namespace fmpc
