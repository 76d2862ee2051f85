// The controller's inside (private to mpc/src/controller/): the model (what setup fixes) and the
// data of one quadcopter's steps (what every step rewrites), the row families' storage, and the
// stages of a step. Where to find what:
//   model.cpp         Model (setup constants, capacities, face normals), the buffers' sizes
//   step.cpp          Controller::step and its stages; the public Controller API
//   neighbours.cpp    neighbour predictions (Eq. 13, shared plans, Sec. 4.1.1), reference and cost
//   rows.cpp          every family's rows together: build order, RowKind dispatch, selection,
//                     checks, screening, the slack groups and the relaxation policy
//   cells.cpp         safety cells of the first input (issue 13) and the safe fallback
//   separation.cpp, obstacle.cpp, workspace.cpp   plane rows on predicted positions (their build)
//   step_rows.cpp     value / normal / check / screen of those plane rows
//   connectivity.cpp  connectivity polytope faces: build, value, normal, check, screen
//   averaged.cpp      Eq. 24-25 / 29 rows and the averaged soft terms (Eq. 26-28, 30-32)
//   rate.cpp          input-rate rows (issue 5)
//   soft.cpp          per-step soft terms (robust) and the soft terms' Hessian parts
//   solve.cpp         the screened plain / relaxed QPs, the fast path for conflicts
//   certificates.cpp  proofs that the plain QP is infeasible
//   memory.cpp        remembered active sets: kept, mapped onto a later step, tried first
//
// Adding a row family: a RowKind entry, a file with its build / value / normal / check / screen,
// its storage below, and its lines in rows.cpp (build order, dispatch, checks, screening,
// relaxation policy).
#pragma once

#include <fmpc/mpc/controller.hpp>
#include <fmpc/mpc/terms.hpp>
#include <fmpc/qp/solver.hpp>
#include <fmpc/qp/working_set.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

namespace fmpc::controller {

// Tuning constants of the step (docs/controller.md, "Solving, screening and infeasibility").
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kRowTolerance = 1e-7;   //!< [m] a row counts as violated beyond this
constexpr double kScreenDistance = 0.3;  //!< [m] plane rows with less slack at the linearisation are handed over
constexpr double kScreenFaces = 0.1;     //!< [m] connectivity faces handed over within this of activity
constexpr double kScreenRate = 0.5;      //!< rate rows within this fraction of their bound are handed over
constexpr double kSlackLinear = 1e4;     //!< relaxed QP: linear penalty per slack [1/m]
constexpr double kSlackQuadratic = 1e6;  //!< relaxed QP: quadratic penalty per slack [1/m^2]
constexpr int kMaxScreenPasses = 12;
constexpr int kMaxSlacks = 16;        //!< relaxed QP: slack variables (groups beyond share them)
constexpr int kMaxSolverRows = 400;   //!< rows handed to the solver on the fast path
//! A row is certified infeasible on its own when its least value over the velocity box exceeds
//! its right-hand side by this (relative to 1 + |b| + the row's range over the box): far beyond
//! the solver's acceptance tolerance (1e-9 relative), so the plain QP is infeasible for it too.
constexpr double kCertifyMargin = 1e-6;
constexpr int kCertifyRows = 48;  //!< certify_by_cells checks steps with at most this many rows
constexpr double kZeroSlack = 1e-12;  //!< a slack at most this is 0 (its lower bound, to rounding)
//! [m] a workspace bound widened to the reachable extreme gets this much more, so that the row
//! does not pass exactly through a vertex of the velocity box (a degenerate active set).
constexpr double kReachMargin = 1e-6;
constexpr int kWarmHistory = 2;  //!< active sets remembered from the last steps (warm start)
constexpr int kWarmShift = 0;    //!< remembered rows move this many horizon steps per step of age
//! Plain QPs: an active set of at least this many members is also handed to the solver's own
//! check (set_warm_start) when the controller's check was not tried; for smaller sets a failed
//! check costs more than the cold solve.
constexpr int kPlainGuessMin = 8;
constexpr int kNormals = 96;  //!< faces of a connectivity polytope
//! Robust formulation: active-set changes a step may spend in the solver (every solve and pass
//! together) before it takes the safe fallback instead (issue 13: a bounded step cost).
constexpr int kStepIterationBudget = 200;

//! The families of hard rows. The plane rows on one predicted position (separation, obstacle,
//! workspace) share one store (`StepRow`, in build order); each other family has its own.
enum class RowKind : std::int8_t {
  kSeparation,  //!< buffered Voronoi plane between two quadcopters at step t (separation.cpp)
  kObstacle,    //!< tangent plane at an obstacle's nearest point at step t (obstacle.cpp)
  kWorkspace,   //!< a face of the workspace box at step t, never relaxed (workspace.cpp)
  kAveraged,    //!< Eq. 25 / Eq. 29 on the linearised averaged distance, a row on U (averaged.cpp)
  kFace,        //!< a face of a connectivity polytope at step t (connectivity.cpp)
  kRate,        //!< input-rate (acceleration) row on U (rate.cpp)
  kCell,        //!< safety cell of the first input, never relaxed (cells.cpp, issue 13)
};
constexpr int kRowKinds = 7;
inline bool is_plane_row(RowKind k) {
  return k == RowKind::kSeparation || k == RowKind::kObstacle || k == RowKind::kWorkspace || k == RowKind::kCell;
}
//! A row as one integer (qp::RowSource rows, working sets): index * 8 + kind.
inline int row_id(RowKind kind, int index) { return index * 8 + static_cast<int>(kind); }
inline RowKind id_kind(int id) { return static_cast<RowKind>(id & 7); }
inline int id_index(int id) { return id >> 3; }

//! a' x(k+t+1|k) <= b: a plane row on one predicted position.
struct StepRow {
  int t = 0;
  int group = 0;  //!< slack group in the relaxed QP
  int sub = 0;    //!< position among the rows of the same group and step (warm start)
  RowKind kind = RowKind::kSeparation;
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  double b = 0.0;
};

//! Input-rate row (issue 5): sign (u_var - u_prev) <= b, u_prev = U[prev], or for the first
//! input (prev < 0) the command applied last step; b = a_max T or -a_min T.
struct RateRow {
  int var = 0;
  int prev = -1;
  int axis = 0;
  double sign = 1.0;
  double b = 0.0;
};

//! Connectivity polytope of one link at one step: the fixed normals n_k, n_k'(x - center) <= h.
struct ConnBlock {
  int t = 0;
  int group = 0;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
};

//! Another quadcopter as predicted by this one.
struct Other {
  std::int32_t id = -1;
  int neighbour = -1;          //!< index in FormationData::neighbours, -1 if not a graph neighbour
  bool has_plan = false;       //!< predicted along a shared plan (distributed)
  bool avoid = false;          //!< avoided along the horizon (within the sensing radius; robust: nearest max_sensed)
  bool stale = false;          //!< known by a message older than this step
  bool sensed = false;         //!< its position this step comes from sensing (StepInput::sensed)
  double position_stamp = 0.0; //!< [s] when `now` was measured (robust: an old message is not extrapolated)
  double plan_stamp = 0.0;
  Eigen::Vector3d now = Eigen::Vector3d::Zero();  //!< x_j(k) estimate [m]
  Eigen::Matrix3Xd Y;          //!< (3 x Hp) predicted x_j(k+1..k+Hp|k) [m] (Eq. 21)
};

//! One member of a remembered active set, in terms that survive from one step to the next.
struct MemoryEntry {
  enum class Type : std::int8_t { kRow, kLower, kUpper, kSlackLower } type = Type::kRow;
  RowKind kind = RowKind::kSeparation;  //!< kRow: its family
  int index = 0;   //!< kRow: index in its store; bounds: variable; kSlackLower: group
  int group = 0;   //!< kRow: its slack group
  int t = 0;       //!< kRow, plane rows and faces: its predicted step
  int sub = 0;     //!< plane rows: StepRow::sub; faces: face normal
  int stride = 1;  //!< plane rows: rows of its group per step
};

//! The final active set of one earlier step and the unconstrained optimum of its QP (to pick
//! the earlier step whose problem is nearest to the current one).
struct ActiveMemory {
  bool valid = false;
  bool relaxed = false;
  int age = 0;  //!< steps since it was recorded (1: the previous step)
  std::vector<MemoryEntry> entries;
  Eigen::VectorXd unconstrained;
};

//! Face normals of the connectivity polytope: kNormals directions of a spherical Fibonacci set,
//! and their covering angle beta (max over unit vectors of the angle to the nearest normal), so
//! that {x : n_k'x <= R cos(beta)} lies inside the ball of radius R.
struct NormalSet {
  std::array<Eigen::Vector3d, kNormals> n;
  double cos_beta = 1.0;
  NormalSet();
};
const NormalSet& normals();

// Capacities of the QP handed to the solver, from the settings: only the kinds of row the
// settings can produce are given room (issue 4: a controller's buffers were sized for every kind,
// about 0.65 MB, and at 1000 quadcopters fell out of the cache). Group numbers do not depend on
// these capacities (slack sharing beyond kMaxSlacks follows the group number).
struct Capacity {
  int others, cells, step_rows, links, explicit_rows, conn_blocks, rate_rows, groups, n_max, m_max;
  explicit Capacity(const ControllerSettings& s);
};

//! What setup fixes: settings, formation, the prediction structure and every constant derived
//! from them. Never written after construction (Impl holds it const).
struct Model {
  Model(const ControllerSettings& settings, const FormationData& formation);
  ControllerSettings s;
  FormationData fm;
  Capacity cap;
  terms::Horizon hz;
  int hp = 0, hu = 0, n = 0;   //!< Hp, Hu, 3 Hu
  double T = 0.0;              //!< [s]
  std::int32_t agent_id = -1;
  bool col_hard = false, col_soft = false, con_hard = false, con_soft = false;
  Eigen::Vector3d mask_col = Eigen::Vector3d::Ones();  //!< collision mask (x-y mode: 1 1 0)
  Eigen::VectorXd weight_mask;  //!< (Hp) 1 from step Hw on (Eq. 7), 0 before
  Eigen::MatrixXd G;            //!< (Hu x Hu) Lhat' Lambda_1 Lhat
  Eigen::MatrixXd G_kron;       //!< (3Hu x 3Hu) G (x) I3
  //! [m] offset of the connectivity faces: 0.5 (E - margin) cos(beta) (the polytope inscribed in
  //! the ball of radius (E - margin) / 2 around the midpoint of both current positions).
  double face_offset = 0.0;
  std::vector<double> t_lhat;   //!< (Hp x Hu, row-major) T Lhat(t, s): position rows (plane_normal)
  Eigen::VectorXd lb, ub;       //!< (3Hu) velocity bounds A.16-A.17 [m/s]
  std::vector<RateRow> rate;    //!< input-rate rows (empty without acceleration limits)
  // Slack groups (relaxed QP): one per other quadcopter [0, others), obstacle, link, then the
  // safety cells, the rate rows and the workspace (last).
  int base_obstacle = 0, base_link = 0, cell_group = 0, rate_group = 0, workspace_group = 0, n_groups = 0;
  //! Robust formulation with hard per-step collision rows: plans end at rest (Horizon::rest),
  //! safety cells on the first input, the nearest max_sensed avoided along the horizon, plans
  //! older than one period not trusted, the safe fallback (docs/controller.md, "Safety at any density").
  bool robust_safety = false;
  //! [m] reach of one period: every other quadcopter closer than this (collision plane) gets a
  //! safety cell: D + margin + 2 T vmax + 0.1, vmax the fastest speed of the velocity box there.
  double reach = 0.0;
  double vmax = 0.0;  //!< [m/s] that speed
  //! N_i sorted by id: (id, index in fm.neighbours), for the lookup of a message's sender.
  std::vector<std::pair<std::int32_t, int>> neighbour_index;
  int neighbour_of(std::int32_t id) const;  //!< index in fm.neighbours, -1 if not a neighbour

  Eigen::Vector3d masked(const Eigen::Vector3d& v) const { return mask_col.cwiseProduct(v); }
  double plane_distance(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const { return masked(a - b).norm(); }
  //! a' x(t+1) with x(t+1) = x0 + T sum_s Lhat(t,s) u_s as a row on U: the coefficients
  //! (T Lhat(t,s)) v into a (3Hu values).
  void position_row(int t, const Eigen::Vector3d& v, double* a) const {
    const double* tl = &t_lhat[static_cast<size_t>(t) * hu];
    for (int sidx = 0; sidx < hu; ++sidx) {
      a[3 * sidx] = tl[sidx] * v.x();
      a[3 * sidx + 1] = tl[sidx] * v.y();
      a[3 * sidx + 2] = tl[sidx] * v.z();
    }
  }
};

void validate_formation(const ControllerSettings& s, const FormationData& f);

}  // namespace fmpc::controller

namespace fmpc {

//! The data of one controller's steps: everything a step writes (sized at setup, never resized).
struct Controller::Impl {
  using RowKind = controller::RowKind;
  using VecRef = Eigen::Ref<const Eigen::VectorXd>;

  Impl(const ControllerSettings& settings, const FormationData& formation_data);

  const controller::Model model;
  // Shorthands for the model's most used fields.
  const ControllerSettings& s;
  const terms::Horizon& hz;
  const int hp, hu, n;
  const double T;
  const Eigen::VectorXd &lb, &ub;

  // ---- plans ----
  // Plans, keyed by their stamps (second pass at the same time reuses `committed`).
  struct PlanSlot {
    bool valid = false;
    double stamp = 0.0;
    Eigen::VectorXd U;  //!< (3Hu)
  };
  PlanSlot committed, current;
  Eigen::Vector3d u_prev = Eigen::Vector3d::Zero();  //!< u(k-1): first input of the committed plan
  Eigen::Vector3d x0_cache = Eigen::Vector3d::Zero();  //!< x_i(k) of this step [m]

  // ---- neighbours, reference, cost ----
  //! The formation as it is now: model.fm with the displacements and the predefined reference of
  //! the latest change (set_displacements, set_predefined_reference; issue 14). Sized at setup.
  FormationData formation;
  std::vector<controller::Other> others;
  int n_others = 0;
  Eigen::Matrix3Xd sumZ, w, Xlin, Xlin_cur, X, q, M, suffix, e0, scratch3;  //!< (3 x Hp); M, suffix (3 x 3Hp)
  Eigen::VectorXd Ulin, Ulin_cur, U, Uunc, f, grad, pair_sums, fq, lbq, ubq, xq;  //!< (3Hu); *q (n_max)
  //! (3Hu x 3Hu) the QP's Hessian. With averaged soft terms only its lower triangle is brought up
  //! to date on the fast path without a QP sink (all that the factorisation reads); the reference
  //! path and the QP dump, which read it whole, get it mirrored (add_soft_hessians).
  Eigen::MatrixXd H;
  Eigen::MatrixXd Hq;  //!< (n_max x n_max) the relaxed QP's Hessian (reference path, dump)
  //! (3Hu x 3Hu) Cholesky factor of H in its lower triangle (strict upper triangle zero); our
  //! own kernels (fmpc/qp/cholesky.hpp): Eigen's LLT takes 1.7x as long at this size (issue 4).
  Eigen::MatrixXd Lh;
  Eigen::VectorXd Lh_inv;   //!< 1 / diag(Lh)
  bool factor_ok = false;   //!< Lh is the factor of this step's H
  bool h_soft = false;      //!< a soft term was added to H this step
  bool llt_plain = false;   //!< Lh holds the factor of the soft-term-free H of llt_kc
  double llt_kc = 0.0;

  // ---- the rows of this step, by family ----
  std::vector<controller::StepRow> rows;  //!< plane rows (separation, obstacle, workspace)
  int n_rows = 0;
  std::vector<controller::ConnBlock> conn;  //!< connectivity polytopes, kNormals faces each
  int n_conn = 0;
  //! (cap x 3Hu) explicit rows (Eq. 25, 29), row-major: each row is read whole (checks, normals)
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Aexp;
  Eigen::VectorXd bexp;
  std::vector<int> exp_group;
  int n_exp = 0;
  Eigen::MatrixXd Gsoft;        //!< (3Hu x cap) averaged soft terms: sqrt(rank1_kept) grad, one per pair
  int n_soft = 0;
  Eigen::Vector3d pp_soft = Eigen::Vector3d::Zero();  //!< their Kronecker coefficients per axis
  std::vector<int> obs_idx;       //!< obstacles considered this step, nearest first
  std::vector<double> obs_dist;
  int n_obs = 0;

  // ---- rows handed to the solver ----
  //! (max_m x n_max) rows handed to the solver, row-major: a row is written contiguously
  //! (select), and only the rows in use are ever touched (not zeroed at setup).
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Aq;
  Eigen::VectorXd bq;
  std::vector<RowKind> sel_kind;
  std::vector<int> sel_index, sel_group;
  int m_sel = 0, max_m = 0;
  bool overflow = false;  //!< a row that should have been handed over could not be
  std::vector<int> step_in, exp_in, conn_in, rate_in;  //!< 1 + position in the selection, 0 if not selected
  std::vector<int> slot_of_group;
  std::vector<int> group_of_slot;
  int n_slots = 0;
  bool relaxed_active = false;
  qp::Solver solver;
  Eigen::MatrixXd Lq;  //!< (n_max x n_max) factor of blockdiag(H, slack penalties) (relaxed QP)
  //! (max_m * n_max) the selected rows, column-major with leading dimension m_sel (what the solver
  //! reads); only its used part is ever touched (not zeroed at setup).
  std::unique_ptr<double[]> a_compact;
  int prepared_nq = 0;  //!< size of the QP whose factor the solver holds this step, 0 none

  // ---- remembered active sets (memory.cpp) ----
  //! [0, kWarmHistory) plain QPs, [kWarmHistory, 2 kWarmHistory) relaxed ones (kept apart, so
  //! that neither kind evicts the other's).
  std::array<controller::ActiveMemory, 2 * controller::kWarmHistory> memory;
  std::vector<qp::ActiveConstraint> warm_guess;  //!< (capacity n_max)
  bool guess_pending = false;  //!< the next solve of this step tries a remembered set first
  qp::WorkingSet working_set;  //!< plain QPs from a remembered set with our factor (solve_remembered_plain)
  qp::Settings qp_settings;

  // ---- scratch of the fast path's certificates and fallbacks ----
  std::vector<int> rows_by_t, rows_t_start;  //!< plane rows bucketed by predicted step (certify_by_cells)
  std::vector<Eigen::Vector2d> cell_a;       //!< edge normals of one step's cell (certify_by_cells)
  std::vector<double> cell_b;
  Eigen::VectorXd U_keep, xq_keep;
  mutable Eigen::VectorXd grad_keep;
  Eigen::Matrix3Xd X_keep;

  // ---- safety cells and the safe fallback (cells.cpp) ----
  std::vector<int> other_of_neighbour;  //!< (|N_i|) index in `others` this step, -1 if none
  std::vector<int> non_neighbours;      //!< (capacity others) indices in `others` of non-neighbours this step
  std::vector<std::pair<double, int>> nearest;  //!< (capacity others) distance, index in others
  qp::Solver projector;          //!< the fallback's 5-variable QP (first input, two slacks)
  Eigen::MatrixXd proj_A;        //!< (cells x 5) its rows
  int n_firm_cells = 0;          //!< cell rows of current positions and obstacles (the rest: old messages)
  Eigen::VectorXd proj_b;        //!< (cells)
  int iteration_budget = 0;      //!< kStepIterationBudget (robust), 0: none

  // ---- outputs ----
  std::vector<Eigen::Vector3d> plan_out, predicted_out;
  StepOutput out;
  QpSink* sink = nullptr;

  // ---- stages of a step (step.cpp, neighbours.cpp) ----
  void begin_step(const StepInput& in, const Eigen::Vector3d& x0);
  void gather(const StepInput& in);
  int known_other(std::int32_t id) const;
  //! Reference (Eq. 11-17 / Eq. 33, 34, right-hand rule) and cost (A.9-A.10): H, f; returns kc.
  double reference_and_cost(const StepInput& in, const Eigen::Vector3d& x0);
  bool unconstrained_optimum(double kc);
  bool unconstrained_feasible();
  bool solve_reference_path(int& iterations, StepStatus& status);
  void fallback(const Eigen::Vector3d& x0);
  //! The robust fallback: the first input nearest u_des within the safety cells and the velocity
  //! box (a slack only if they do not intersect), then at rest. Writes U and X.
  void safe_fallback(const Eigen::Vector3d& x0, const Eigen::Vector3d& u_des);
  //! Robust: the QP's first input is in the box and every firm cell (else the step falls back).
  bool first_input_keeps_cells(const Eigen::Vector3d& x0) const;
  //! Robust: only the nearest max_sensed others are avoided along the horizon.
  void cap_avoided(const Eigen::Vector3d& x0);
  void publish(const StepInput& in, StepStatus status, int iterations);

  // ---- rows (rows.cpp and the family files) ----
  void build_rows_and_soft(const StepInput& in, const Eigen::Vector3d& x0);
  void add_plane_row(int t, int group, RowKind kind, const Eigen::Vector3d& a, double b) {
    if (n_rows >= static_cast<int>(rows.size())) return;
    int sub = 0;
    if (n_rows > 0 && rows[n_rows - 1].group == group && rows[n_rows - 1].t == t) sub = rows[n_rows - 1].sub + 1;
    rows[n_rows++] = controller::StepRow{t, group, sub, kind, a, b};
  }
  //! The pair terms of the family files: soft terms and hard rows of one other quadcopter, obstacle
  //! or link; they return whether a per-step soft term was accumulated (q, M).
  bool separation_pair(int i, const controller::Other& o, const StepInput& in);
  void order_obstacles(const StepInput& in);
  bool obstacle_pair(const Obstacle& ob, int group);
  bool connectivity_pair(const controller::Other& o, int group);
  void workspace_rows();
  void cell_rows(const StepInput& in);
  void averaged_pair(terms::Limit kind, int group, const Eigen::Vector3d& mask3, double limit, double gain,
                     double range, double eps, bool soft, bool hard, double hard_limit);
  //! Per-step soft term (robust) of one pair predicted at Y (3 x Hp), accumulated into q, M.
  void per_step_soft(terms::Limit kind, const Eigen::Ref<const Eigen::Matrix3Xd>& Y, const Eigen::Vector3d& mask3,
                     double limit, double gain, double range, double eps, const Eigen::Vector3d& direction);
  void add_soft_hessians(bool any_per_step_soft);

  // Values (> 0 violated; plane rows and faces at the positions in X), normals, groups.
  double row_value(RowKind kind, int index, const VecRef& Uv) const;
  double plane_value(int index) const;
  double averaged_value(int index, const VecRef& Uv) const;
  double face_value(int index, const controller::NormalSet& normal_set) const;
  double rate_value(int index, const VecRef& Uv) const;
  //! The row as a dense normal on U into n contiguous doubles: a'U <= returned right-hand side.
  double dense_normal_to(RowKind kind, int index, double* a) const;
  double plane_normal(int index, double* a) const;
  double averaged_normal(int index, double* a) const;
  double face_normal(int index, double* a) const;
  double rate_normal(int index, double* a) const;
  int row_group(RowKind kind, int index) const;
  int& selected(RowKind kind, int index);

  // Selection and checks (each family: check_* for add_violated, screen_* for select_near,
  // remembered_* for the remembered-set check).
  int select(RowKind kind, int index, int group);  //!< 1 if the row is new to the set
  void write_row(int r, RowKind kind, int index);
  //! Allowed violation of a row of `group` at a point: kRowTolerance, plus the group's slack in
  //! the relaxed QP.
  double allowed(int group, bool relaxed) const {
    if (!relaxed || slot_of_group[group] < 0) return controller::kRowTolerance;
    return controller::kRowTolerance + std::max(0.0, xq(n + slot_of_group[group]));
  }
  //! dry: select nothing, return 1 at the first row that would be selected (0 if none).
  int add_violated(const VecRef& Uv, bool relaxed, bool dry = false);
  int check_plane_rows(bool relaxed, bool dry);
  int check_averaged(const VecRef& Uv, bool relaxed, bool dry);
  int check_rate(const VecRef& Uv, bool relaxed, bool dry);
  int check_faces(bool relaxed, bool dry);
  //! Whether add_violated(Uv, false) would select a row, selecting none (positions in X).
  bool any_violated(const VecRef& Uv) { return add_violated(Uv, false, true) > 0; }
  //! The rows violated at U by more than tol (1 + |b|) (faces: tol (1 + h)), positions in X.
  void remembered_violations(const VecRef& Uv, double tol, qp::RowVisitor& visit) const;
  void remembered_plane_rows(double tol, qp::RowVisitor& visit) const;
  void remembered_averaged(const VecRef& Uv, double tol, qp::RowVisitor& visit) const;
  void remembered_rate(const VecRef& Uv, double tol, qp::RowVisitor& visit) const;
  void remembered_faces(double tol, qp::RowVisitor& visit) const;
  void select_all();
  void select_near(const Eigen::Ref<const Eigen::Matrix3Xd>& Xref);
  void screen_plane_rows();
  void screen_averaged();
  void screen_rate();
  void screen_faces();
  void clear_selection();
  void rate_project(Eigen::Ref<Eigen::VectorXd> Uv) const;

  // Slack groups and the relaxation policy.
  bool relaxable(int group) const;
  void assign_slot(int r, int group);
  void assign_all_slots();

  // ---- solving (solve.cpp, certificates.cpp) ----
  Eigen::Map<Eigen::MatrixXd> compact_rows(int cols);
  bool prepare_solver(int nq);
  void enter_relaxed();
  bool solve_screened(bool relaxed, bool screen, int& iterations);
  bool solve_fast(int& iterations, StepStatus& status);
  bool certify_infeasible() const;
  bool certify_by_multipliers() const;
  bool certify_by_cells();
  bool slacks_zero() const;
  void emit(double time, bool relaxed, const char* status);

  // ---- remembered active sets (memory.cpp) ----
  controller::ActiveMemory& memory_slot(bool relaxed);
  controller::ActiveMemory& begin_memory(bool relaxed);
  void remember_active(bool relaxed);
  void propose_guess(bool relaxed);
  bool recently_relaxed() const;
  bool plain_guess_available(int min_size) const;  //!< a plain active set of min_size or more from a recent step
  controller::MemoryEntry memory_entry(RowKind kind, int index, int group) const;
  int find_entry(const controller::MemoryEntry& e, int shift) const;
  int map_entry(const controller::MemoryEntry& e, int shift, bool relaxed);
  bool solve_remembered_plain(int& iterations);
};

}  // namespace fmpc
