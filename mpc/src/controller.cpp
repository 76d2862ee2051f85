// The MPC of one quadcopter: Sec. 3 and Appendix A of the paper (formulation: paper) and the
// robust formulation of issue 2 (formulation: robust, the default). See docs/controller.md.
//
// Per step: neighbour predictions (Eq. 13 / shifted plans / static, Sec. 4.1.1) -> reference
// (Eq. 11-17 or Eq. 33) -> H, f (A.9-A.10, Kronecker structure) -> soft terms (Eq. 26-28, 30-32
// convexified, or the robust per-step fading potentials) -> hard rows (Eq. 25, 29, or buffered
// Voronoi cells, inscribed connectivity polytopes; workspace box) -> unconstrained optimum (A.12)
// and, if it violates a bound or a row, the QP on the screened rows -> relaxed QP -> fallback.
#include <fmpc/mpc/controller.hpp>
#include <fmpc/mpc/polygon.hpp>
#include <fmpc/mpc/terms.hpp>
#include <fmpc/qp/cholesky.hpp>
#include <fmpc/qp/solver.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace fmpc {

const char* to_string(StepStatus s) {
  switch (s) {
    case StepStatus::kOptimal: return "optimal";
    case StepStatus::kRelaxed: return "relaxed";
    case StepStatus::kFallback: return "fallback";
  }
  return "?";
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kRowTolerance = 1e-7;   //!< [m] a row counts as violated beyond this
constexpr double kScreenDistance = 0.3;  //!< [m] rows with less slack at the linearisation are handed over
constexpr double kSlackLinear = 1e4;     //!< relaxed QP: linear penalty per slack [1/m]
constexpr double kSlackQuadratic = 1e6;  //!< relaxed QP: quadratic penalty per slack [1/m^2]
constexpr int kMaxScreenPasses = 12;
constexpr int kMaxSlacks = 16;        //!< relaxed QP: slack variables (groups beyond share them)
constexpr int kMaxSolverRows = 400;   //!< rows handed to the solver on the fast path
constexpr double kScreenFaces = 0.1;  //!< [m] connectivity faces handed over within this of activity
//! A row is certified infeasible on its own when its least value over the velocity box exceeds
//! its right-hand side by this (relative to 1 + |b| + the row's range over the box): far beyond
//! the solver's acceptance tolerance (1e-9 relative), so the plain QP is infeasible for it too.
constexpr double kCertifyMargin = 1e-6;
constexpr double kZeroSlack = 1e-12;  //!< a slack at most this is 0 (its lower bound, to rounding)
//! [m] a workspace bound widened to the reachable extreme gets this much more, so that the row
//! does not pass exactly through a vertex of the velocity box (a degenerate active set).
constexpr double kReachMargin = 1e-6;
constexpr int kWarmHistory = 2;  //!< active sets remembered from the last steps (warm start)
constexpr int kWarmShift = 0;    //!< remembered rows move this many horizon steps per step of age
//! Plain QPs: an active set of at least this many members is remembered and tried first at the
//! next step (a standing deadlock of hard rows: a cold dual solve re-adds ~30 rows every step).
//! Smaller sets are not: for them a failed check costs more than the cold solve.
constexpr int kPlainGuessMin = 8;

//! One member of a remembered active set, in terms that survive from one step to the next.
struct MemoryEntry {
  enum class Type : std::int8_t { kRow, kLower, kUpper, kSlackLower } type = Type::kRow;
  int kind = 0;    //!< kRow: 0 step row, 1 explicit row, 2 connectivity face, 3 rate row
  int index = 0;   //!< kRow: index in its array; bounds: variable; kSlackLower: group
  int group = 0;   //!< kRow: its slack group
  int t = 0;       //!< kRow, kinds 0 and 2: its predicted step
  int sub = 0;     //!< kind 0: StepRow::sub; kind 2: face normal
  int stride = 1;  //!< kind 0: rows of its group per step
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

//! a' x(k+t+1|k) <= b: one hard row on one predicted position (robust rows, workspace).
struct StepRow {
  int t = 0;
  int group = 0;  //!< slack group in the relaxed QP
  int sub = 0;    //!< position among the rows of the same group and step (warm start)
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
constexpr double kScreenRate = 0.5;  //!< rate rows within this fraction of their bound are handed over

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
  bool avoid = false;          //!< within the sensing radius
  double plan_stamp = 0.0;
  Eigen::Vector3d now = Eigen::Vector3d::Zero();  //!< x_j(k) estimate [m]
  Eigen::Matrix3Xd Y;          //!< (3 x Hp) predicted x_j(k+1..k+Hp|k) [m] (Eq. 21)
};

//! Face normals of the connectivity polytope: kNormals directions of a spherical Fibonacci set,
//! and their covering angle beta (max over unit vectors of the angle to the nearest normal), so
//! that {x : n_k'x <= R cos(beta)} lies inside the ball of radius R.
constexpr int kNormals = 96;
struct NormalSet {
  std::array<Eigen::Vector3d, kNormals> n;
  double cos_beta = 1.0;
  static Eigen::Vector3d fibonacci(int s, int count) {
    const double zc = 1.0 - 2.0 * (s + 0.5) / count;
    const double r = std::sqrt(std::max(0.0, 1.0 - zc * zc));
    const double phi = s * 2.399963229728653;  // golden angle
    return Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), zc);
  }
  NormalSet() {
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
};
const NormalSet& normals() {
  static const NormalSet set;
  return set;
}

[[noreturn]] void fail_formation(const std::string& field, const std::string& value, const std::string& problem) {
  throw std::invalid_argument("formation." + field + ": " + value + " " + problem);
}

std::string vec_str(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return s.str();
}

void validate_formation(const ControllerSettings& s, const FormationData& f) {
  if (f.id < 0) fail_formation("id", std::to_string(f.id), "must not be negative");
  if (!f.displacement.allFinite()) fail_formation("displacement", vec_str(f.displacement), "must be finite");
  if (static_cast<int>(f.neighbours.size()) > s.max_neighbours)
    fail_formation("neighbours", std::to_string(f.neighbours.size()),
                   "exceed controller.max_neighbours (" + std::to_string(s.max_neighbours) + ")");
  for (size_t a = 0; a < f.neighbours.size(); ++a) {
    const auto& n = f.neighbours[a];
    const std::string field = "neighbours[" + std::to_string(a) + "]";
    if (n.id < 0) fail_formation(field + ".id", std::to_string(n.id), "must not be negative");
    if (n.id == f.id) fail_formation(field + ".id", std::to_string(n.id), "is the quadcopter itself");
    for (size_t b = 0; b < a; ++b)
      if (f.neighbours[b].id == n.id) fail_formation(field + ".id", std::to_string(n.id), "is listed twice");
    if (!n.displacement.allFinite()) fail_formation(field + ".displacement", vec_str(n.displacement), "must be finite");
  }
  if (s.reference == ReferenceKind::kPredefined && f.predefined_reference.empty())
    fail_formation("predefined_reference", "[]", "must not be empty with controller.reference = predefined");
  for (size_t k = 0; k < f.predefined_reference.size(); ++k)
    if (!f.predefined_reference[k].allFinite())
      fail_formation("predefined_reference[" + std::to_string(k) + "]", vec_str(f.predefined_reference[k]), "must be finite");
}

// Capacities of the QP handed to the solver, from the settings: only the kinds of row the
// settings can produce are given room (issue 4: a controller's buffers were sized for every kind,
// about 0.65 MB, and at 1000 quadcopters fell out of the cache). Group numbers do not depend on
// these capacities (slack sharing beyond kMaxSlacks follows the group number).
struct Capacity {
  int others, step_rows, links, explicit_rows, conn_blocks, rate_rows, groups, n_max, m_max;
  explicit Capacity(const ControllerSettings& s) {
    const int hp = s.prediction_horizon;
    auto hard = [](ConstraintMode m) { return m == ConstraintMode::kHard || m == ConstraintMode::kBoth; };
    const bool col_hard = hard(s.collision.constraints), con_hard = hard(s.connectivity.constraints);
    const bool col_averaged = s.collision.form == DistanceForm::kAveraged;
    const bool con_averaged = s.connectivity.form == DistanceForm::kAveraged;
    others = s.max_neighbours + s.max_sensed;
    links = s.max_neighbours;
    // Step rows: buffered Voronoi cells and obstacle tangent planes (per-step collision form),
    // the workspace box; explicit rows: Eq. 25 (averaged collision form), Eq. 29 (averaged
    // connectivity form); connectivity polytopes (per-step connectivity form).
    step_rows = (col_hard && !col_averaged ? hp * (others + s.max_obstacles) : 0) + (s.workspace.enabled ? 6 * hp : 0);
    explicit_rows = (col_hard && col_averaged ? others + s.max_obstacles : 0) + (con_hard && con_averaged ? links : 0);
    conn_blocks = con_hard && !con_averaged ? hp * links : 0;
    rate_rows = s.rate_limited() ? 6 * s.control_horizon : 0;
    groups = others + s.max_obstacles + links + 2;  // ..., the rate rows, the workspace (last)
    n_max = 3 * s.control_horizon + kMaxSlacks;
    // Screened rows handed to the solver (fast path); the reference path (fast_path = false)
    // hands every row and is sized for all of them.
    const int all = step_rows + explicit_rows + conn_blocks * kNormals;
    m_max = (s.fast_path ? std::min(all, kMaxSolverRows) : all) + rate_rows;
  }
};

}  // namespace

struct Controller::Impl {
  ControllerSettings s;
  FormationData fm;
  terms::Horizon hz;
  int hp = 0, hu = 0, n = 0;
  double T = 0.0;
  std::int32_t agent_id = -1;
  Eigen::Vector3d mask_col = Eigen::Vector3d::Ones();  //!< collision mask (x-y mode: 1 1 0)
  Eigen::VectorXd weight_mask;  //!< (Hp) 1 from step Hw on (Eq. 7), 0 before
  Eigen::MatrixXd G;            //!< (Hu x Hu) Lhat' Lambda_1 Lhat
  Eigen::MatrixXd G_kron;       //!< (3Hu x 3Hu) G (x) I3
  double cos_beta = 1.0;

  // Plans, keyed by their stamps (second pass at the same time reuses `committed`).
  struct PlanSlot {
    bool valid = false;
    double stamp = 0.0;
    Eigen::VectorXd U;  //!< (3Hu)
  };
  PlanSlot committed, current;

  // Per-step buffers (sized at setup).
  std::vector<Other> others;
  int n_others = 0;
  Eigen::Matrix3Xd sumZ, w, Xlin, Xlin_cur, X, q, M, suffix, e0, scratch3;
  Eigen::VectorXd Ulin, Ulin_cur, U, Uunc, f, lb, ub, grad, pair_sums, fq, lbq, ubq, xq;
  //! (3Hu x 3Hu) the QP's Hessian. With averaged soft terms only its lower triangle is brought up
  //! to date on the fast path without a QP sink (all that the factorisation reads); the reference
  //! path and the QP dump, which read it whole, get it mirrored (build_rows_and_soft).
  Eigen::MatrixXd H;
  Eigen::MatrixXd Hq;
  //! (3Hu x 3Hu) Cholesky factor of H in its lower triangle (strict upper triangle zero); our
  //! own kernels (fmpc/qp/cholesky.hpp): Eigen's LLT takes 1.7x as long at this size (issue 4).
  Eigen::MatrixXd Lh;
  Eigen::VectorXd Lh_inv;   //!< 1 / diag(Lh)
  bool factor_ok = false;   //!< Lh is the factor of this step's H
  bool h_soft = false;      //!< a soft term was added to H this step
  bool llt_plain = false;   //!< Lh holds the factor of the soft-term-free H of llt_kc
  double llt_kc = 0.0;
  std::vector<StepRow> rows;
  int n_rows = 0;
  std::vector<ConnBlock> conn;
  int n_conn = 0;
  //! (cap x 3Hu) explicit rows (Eq. 25, 29), row-major: each row is read whole (checks, normals)
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Aexp;
  Eigen::MatrixXd Gsoft;        //!< (3Hu x cap) averaged soft terms: sqrt(rank1_kept) grad, one per pair
  int n_soft = 0;
  Eigen::Vector3d pp_soft = Eigen::Vector3d::Zero();  //!< their Kronecker coefficients per axis
  Eigen::VectorXd bexp;
  std::vector<int> exp_group;
  int n_exp = 0;
  std::vector<RateRow> rate;    //!< input-rate rows (empty without acceleration limits)
  std::vector<int> rate_in;  //!< as step_in
  int rate_group = 0;
  int workspace_group = 0;  //!< the workspace rows' group: hard, never given a slack
  Eigen::Vector3d u_prev = Eigen::Vector3d::Zero();  //!< u(k-1): first input of the committed plan
  // Rows handed to the solver.
  //! (max_m x n_max) rows handed to the solver, row-major: a row is written contiguously
  //! (select), and only the rows in use are ever touched (not zeroed at setup).
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Aq;
  Eigen::VectorXd bq;
  std::vector<int> sel_kind, sel_index, sel_group;  //!< kind 0 step row, 1 explicit, 2 conn (block*kNormals+k), 3 rate
  int m_sel = 0, max_m = 0;
  std::vector<int> step_in, exp_in, conn_in;  //!< 1 + position in the selection, 0 if not selected
  std::vector<int> slot_of_group;
  int n_groups = 0, n_slots = 0;
  qp::Solver solver;
  // Solver fast path (issue 4): our Cholesky factor handed to the solver once per step and QP.
  Eigen::MatrixXd Lq;  //!< (n_max x n_max) factor of H (plain) or of blockdiag(H, slack penalties)
  //! (max_m * n_max) the selected rows, column-major with leading dimension m_sel (what the solver
  //! reads); only its used part is ever touched (not zeroed at setup).
  std::unique_ptr<double[]> a_compact;
  int prepared_nq = 0;  //!< size of the QP whose factor the solver holds this step, 0 none
  //! The m_sel selected rows, first cols columns, copied into a_compact (no allocation).
  Eigen::Map<Eigen::MatrixXd> compact_rows(int cols) {
    Eigen::Map<Eigen::MatrixXd> A(a_compact.get(), m_sel, cols);
    A = Aq.topLeftCorner(m_sel, cols);
    return A;
  }
  std::vector<int> group_of_slot;
  // Warm start from earlier steps' active sets.
  //! Remembered active sets: [0, kWarmHistory) plain QPs, [kWarmHistory, 2 kWarmHistory) relaxed
  //! ones (kept apart, so that neither kind evicts the other's).
  std::array<ActiveMemory, 2 * kWarmHistory> memory;
  ActiveMemory& memory_slot(bool relaxed) {
    ActiveMemory* slot = &memory[relaxed ? kWarmHistory : 0];
    for (int k = 0; k < kWarmHistory; ++k) {
      ActiveMemory& mem = memory[(relaxed ? kWarmHistory : 0) + k];
      if (!mem.valid || mem.age > slot->age) slot = &mem;
    }
    return *slot;
  }
  std::vector<qp::ActiveConstraint> warm_guess;
  bool guess_pending = false;  //!< the next solve of this step tries a remembered set first

  std::vector<int> obs_idx;       //!< obstacles considered this step, nearest first
  std::vector<double> obs_dist;
  std::vector<Eigen::Vector3d> plan_out, predicted_out;
  StepOutput out;
  QpSink* sink = nullptr;

  Impl(const ControllerSettings& settings, const FormationData& formation);

  void shifted(const PlanSlot& slot, double time, Eigen::Ref<Eigen::VectorXd> dst) const {
    if (!slot.valid) {
      dst.setZero();
      return;
    }
    const long shift = std::max(0L, std::lround((time - slot.stamp) / T));
    for (int k = 0; k < hu; ++k) dst.segment<3>(3 * k) = slot.U.segment<3>(3 * std::min<long>(k + shift, hu - 1));
  }
  Eigen::Vector3d masked(const Eigen::Vector3d& v) const { return mask_col.cwiseProduct(v); }
  double plane_distance(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const { return masked(a - b).norm(); }

  void gather(const StepInput& in);
  void add_row(int t, int group, const Eigen::Vector3d& a, double b) {
    if (n_rows >= static_cast<int>(rows.size())) return;
    int sub = 0;
    if (n_rows > 0 && rows[n_rows - 1].group == group && rows[n_rows - 1].t == t) sub = rows[n_rows - 1].sub + 1;
    rows[n_rows++] = StepRow{t, group, sub, a, b};
  }
  void add_averaged_rows(terms::Limit kind, int group, const Eigen::Vector3d& mask3, double limit, double gain,
                         double range, double eps, bool soft, bool hard, double hard_limit);
  void build_rows_and_soft(const StepInput& in, const Eigen::Vector3d& x0);
  double row_value(int kind, int index, const Eigen::Ref<const Eigen::VectorXd>& Uv) const;
  int select(int kind, int index, int group);  //!< 1 if the row is new to the set
  bool overflow = false;
  //! dry: select nothing, return 1 at the first row that would be selected (0 if none).
  int add_violated(const Eigen::Ref<const Eigen::VectorXd>& Uv, bool relaxed, bool dry = false);
  //! Whether add_violated(Uv, false) would select a row, selecting none (positions in X).
  bool any_violated(const Eigen::Ref<const Eigen::VectorXd>& Uv) { return add_violated(Uv, false, true) > 0; }
  bool solve_screened(bool relaxed, bool screen, int& iterations);
  void write_row(int r, int kind, int index);
  double dense_normal(int kind, int index, Eigen::Ref<Eigen::VectorXd> a) const;
  double dense_normal_to(int kind, int index, double* a) const;
  std::vector<double> t_lhat;  //!< (Hp x Hu, row-major) T Lhat(t, s): position rows (dense_normal)
  Eigen::VectorXd row_scratch;  //!< (3Hu) one dense row
  // Remembered plain active sets checked with our own factor (issue 4, solve_remembered_plain).
  struct GuessMember {
    int kind = 0;   //!< 0-3 row kinds as sel_kind, 4 lower bound, 5 upper bound
    int index = 0;  //!< row index in its array, or the variable
  };
  std::vector<GuessMember> gmem;  //!< (capacity 3Hu) the working set
  std::vector<GuessMember> gdropped;  //!< (capacity 3Hu) members dropped as dependent this round
  //! (3Hu x 3Hu) V = L^-1 N_W, one column per member (row-major: dense::forward_rows)
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Vg;
  Eigen::MatrixXd Sg;             //!< (3Hu x 3Hu) Schur complement N_W' H^-1 N_W = V'V, then its factor
  Eigen::VectorXd sg_inv;         //!< (3Hu) 1 / diag of the factor of S
  Eigen::VectorXd rg, yg, tg;     //!< (3Hu) residuals at the unconstrained optimum, multipliers, scratch
  bool solve_remembered_plain(int& iterations);
  int row_group(int kind, int index) const;
  MemoryEntry memory_entry(int kind, int index, int group) const;
  int find_entry(const MemoryEntry& e, int shift) const;
  void assign_slot(int r, int group);
  Eigen::Vector3d x0_cache = Eigen::Vector3d::Zero();
  void emit(double time, bool relaxed, const char* status);
  void select_all();
  int& selected(int kind, int index) {
    return kind == 0 ? step_in[index] : kind == 1 ? exp_in[index] : kind == 2 ? conn_in[index] : rate_in[index];
  }
  void build_rate_rows();
  void select_near_rate();
  void rate_project(Eigen::Ref<Eigen::VectorXd> Uv) const;
  void select_near(const Eigen::Ref<const Eigen::Matrix3Xd>& Xref);
  void clear_selection();
  void enter_relaxed();
  void finish(const Eigen::Vector3d& x0, double time);
  bool relaxed_active = false;
  // Issue 4 fast path for conflicting constraints.
  bool certify_infeasible() const;
  bool certify_by_multipliers() const;
  bool certify_by_cells();
  std::vector<int> rows_by_t, rows_t_start;  //!< step rows bucketed by predicted step (certify_by_cells)
  std::vector<Eigen::Vector2d> cell_a;       //!< edge normals of one step's cell (certify_by_cells)
  std::vector<double> cell_b;
  bool slacks_zero() const;
  bool recently_relaxed() const;
  bool plain_guess_available(int min_size) const;  //!< a plain active set of min_size or more from a recent step
  bool solve_fast(int& iterations, StepStatus& status);
  Eigen::VectorXd U_keep, xq_keep;
  mutable Eigen::VectorXd grad_keep;
  Eigen::Matrix3Xd X_keep;
  void assign_all_slots();
  bool prepare_solver(int nq);
  ActiveMemory& begin_memory(bool relaxed);
  void remember_active(bool relaxed);
  void propose_guess(bool relaxed);
  int map_entry(const MemoryEntry& e, int shift, bool relaxed);
};

Controller::Impl::Impl(const ControllerSettings& settings, const FormationData& formation)
    : s(settings), fm(formation),
      hz(settings.prediction_horizon, settings.control_horizon, settings.period),
      hp(settings.prediction_horizon), hu(settings.control_horizon), n(3 * settings.control_horizon),
      T(settings.period), agent_id(formation.id), Lh(Eigen::MatrixXd::Zero(3 * settings.control_horizon, 3 * settings.control_horizon)),
      solver(Capacity(settings).n_max, Capacity(settings).m_max) {
  const Capacity cap(settings);
  if (s.collision.plane == Plane::kXY) mask_col = Eigen::Vector3d(1.0, 1.0, 0.0);
  weight_mask = Eigen::VectorXd::Zero(hp);
  for (int t = 0; t < hp; ++t) weight_mask(t) = (t + 1 >= s.first_penalized_step) ? 1.0 : 0.0;  // Eq. 7: from Hw
  G = hz.lhat.transpose() * weight_mask.asDiagonal() * hz.lhat;
  G_kron = Eigen::MatrixXd::Zero(n, n);
  for (int a = 0; a < hu; ++a)
    for (int b = 0; b < hu; ++b)
      for (int d = 0; d < 3; ++d) G_kron(3 * a + d, 3 * b + d) = G(a, b);
  cos_beta = normals().cos_beta;
  committed.U = Eigen::VectorXd::Zero(n);
  current.U = Eigen::VectorXd::Zero(n);
  others.resize(cap.others);
  for (auto& o : others) o.Y = Eigen::Matrix3Xd::Zero(3, hp);
  sumZ = w = Xlin = Xlin_cur = X = q = Eigen::Matrix3Xd::Zero(3, hp);
  M = suffix = Eigen::Matrix3Xd::Zero(3, 3 * hp);
  e0 = scratch3 = Eigen::Matrix3Xd::Zero(3, hp);
  Ulin = Ulin_cur = U = Uunc = f = lb = ub = grad = pair_sums = Eigen::VectorXd::Zero(n);
  for (int k = 0; k < hu; ++k) {
    lb.segment<3>(3 * k) = s.velocity_min;  // A.16-A.17 as box bounds
    ub.segment<3>(3 * k) = s.velocity_max;
  }
  H = Eigen::MatrixXd::Zero(n, n);
  rows.resize(cap.step_rows);
  rows_by_t.assign(cap.step_rows, 0);
  rows_t_start.assign(hp + 1, 0);
  t_lhat.assign(static_cast<size_t>(hp) * hu, 0.0);
  for (int t = 0; t < hp; ++t)
    for (int k = 0; k < hu; ++k) t_lhat[static_cast<size_t>(t) * hu + k] = T * hz.lhat(t, k);
  // One row per other quadcopter and obstacle at a step, 4 workspace rows in x-y, 4 box edges.
  cell_a.assign(cap.others + s.max_obstacles + 8, Eigen::Vector2d::Zero());
  cell_b.assign(cap.others + s.max_obstacles + 8, 0.0);
  conn.resize(cap.conn_blocks);
  Aexp.setZero(cap.explicit_rows, n);
  Gsoft = Eigen::MatrixXd::Zero(n, cap.others + s.max_obstacles + cap.links);  // one per pair, hard rows or not
  bexp = Eigen::VectorXd::Zero(cap.explicit_rows);
  exp_group.assign(cap.explicit_rows, 0);
  step_in.assign(cap.step_rows, 0);
  exp_in.assign(cap.explicit_rows, 0);
  conn_in.assign(conn.size() * kNormals, 0);
  n_groups = cap.groups;
  rate_group = n_groups - 2;
  workspace_group = n_groups - 1;
  build_rate_rows();
  slot_of_group.assign(n_groups, -1);
  max_m = cap.m_max;
  const int n_max = cap.n_max;
  Aq.resize(max_m, n_max);  // every row is zeroed when it is written (write_row)
  bq = Eigen::VectorXd::Zero(max_m);
  sel_kind.assign(max_m, 0);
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
  row_scratch = Eigen::VectorXd::Zero(n);
  gmem.reserve(n);
  gdropped.reserve(n);
  Vg.setZero(n, n);
  Sg = Eigen::MatrixXd::Zero(n, n);
  rg = yg = tg = sg_inv = Eigen::VectorXd::Zero(n);
  Lh_inv = Eigen::VectorXd::Zero(n);
}

// Neighbour predictions: Eq. 13 (first_input), shifted shared plans (plan), static (Sec. 4.1.1).
void Controller::Impl::gather(const StepInput& in) {
  n_others = 0;
  const int cap = static_cast<int>(others.size());
  const bool distributed = s.architecture == Architecture::kDistributed;
  for (const AgentMessage& m : in.messages) {
    if (m.id == agent_id || n_others >= cap) continue;
    bool duplicate = false;
    for (int o = 0; o < n_others; ++o) duplicate |= others[o].id == m.id;
    if (duplicate) continue;
    Other& o = others[n_others];
    o.id = m.id;
    o.neighbour = -1;
    for (size_t a = 0; a < fm.neighbours.size(); ++a)
      if (fm.neighbours[a].id == m.id) o.neighbour = static_cast<int>(a);
    const int len = std::clamp<int>(m.plan_length, 0, kMaxHorizon);
    o.has_plan = distributed && len > 0;
    o.plan_stamp = m.plan_stamp;
    auto plan_at = [&](long idx) -> const Eigen::Vector3d& { return m.plan[std::clamp<long>(idx, 0, len - 1)]; };
    // Position now: extrapolate a stale position along the plan.
    o.now = m.position;
    if (len > 0 && m.stamp < in.time - 1e-9) {
      const long stale = std::lround((in.time - m.stamp) / T);
      const long offset = std::lround((m.stamp - m.plan_stamp) / T);
      for (long k = 0; k < stale; ++k) o.now += T * plan_at(offset + k);
    }
    if (!o.now.allFinite()) continue;
    if (o.has_plan && s.neighbour_prediction == NeighbourPrediction::kPlan) {
      const long shift = std::lround((in.time - m.plan_stamp) / T);
      Eigen::Vector3d x = o.now;
      for (int t = 0; t < hp; ++t) {
        x += T * plan_at(shift + t);
        o.Y.col(t) = x;
      }
    } else if (o.has_plan) {
      // Eq. 13: the latest received first input u_j*(k-1|k-1) held over the horizon.
      for (int t = 0; t < hp; ++t) o.Y.col(t) = o.now + (t + 1) * T * m.plan[0];
    } else {
      for (int t = 0; t < hp; ++t) o.Y.col(t) = o.now;  // Sec. 4.1.1: static neighbour
    }
    if (!o.Y.allFinite()) continue;
    o.avoid = plane_distance(o.now, in.position) <= s.collision.sensing_radius;
    ++n_others;
  }
  for (const SensedAgent& a : in.sensed) {
    if (a.id == agent_id || n_others >= cap || !a.position.allFinite()) continue;
    bool known = false;
    for (int o = 0; o < n_others; ++o) known |= others[o].id == a.id;
    if (known) continue;
    if (plane_distance(a.position, in.position) > s.collision.sensing_radius) continue;
    Other& o = others[n_others++];
    o.id = a.id;
    o.neighbour = -1;
    o.has_plan = false;
    o.avoid = true;
    o.now = a.position;
    for (int t = 0; t < hp; ++t) o.Y.col(t) = a.position;
  }
}

Controller::Controller(const ControllerSettings& settings, const FormationData& formation) {
  settings.validate();
  validate_formation(settings, formation);
  impl_ = std::make_unique<Impl>(settings, formation);
}
Controller::~Controller() = default;
Controller::Controller(Controller&&) noexcept = default;
Controller& Controller::operator=(Controller&&) noexcept = default;

void Controller::Impl::build_rows_and_soft(const StepInput& in, const Eigen::Vector3d& x0) {
  const auto& col = s.collision;
  const auto& con = s.connectivity;
  const bool col_hard = col.constraints == ConstraintMode::kHard || col.constraints == ConstraintMode::kBoth;
  const bool col_soft = col.constraints == ConstraintMode::kSoft || col.constraints == ConstraintMode::kBoth;
  const bool con_hard = con.constraints == ConstraintMode::kHard || con.constraints == ConstraintMode::kBoth;
  const bool con_soft = con.constraints == ConstraintMode::kSoft || con.constraints == ConstraintMode::kBoth;
  const bool planar = col.plane == Plane::kXY;
  const Eigen::Vector3d full = Eigen::Vector3d::Ones();
  const double D = col.safety_distance, E = con.max_distance;
  const double eps_col = std::min(0.1 * D, 0.5 * col.soft_range);
  const double eps_con = std::min(0.1 * D, 0.5 * con.soft_range);
  const double per_step_scale = 1.0 / hp;  // per-step potentials averaged over the horizon
  const int base_obstacle = static_cast<int>(others.size());
  const int base_link = base_obstacle + s.max_obstacles;
  n_rows = n_conn = n_exp = 0;
  n_soft = 0;
  pp_soft.setZero();
  q.setZero();
  M.setZero();
  bool any_per_step_soft = false;

  auto own_plan_for = [&](const Other& o) -> const Eigen::Matrix3Xd& {
    // Pair the neighbour's plan with our plan of the same stamp (second pass), else the committed.
    if (current.valid && std::abs(current.stamp - o.plan_stamp) < 1e-9 && current.stamp >= in.time - 1e-9)
      return Xlin_cur;
    return Xlin;
  };

  // Collision with other quadcopters.
  for (int i = 0; i < n_others; ++i) {
    const Other& o = others[i];
    if (!o.avoid) continue;
    Eigen::Vector3d away = masked(x0 - o.now);
    if (away.norm() < 1e-9) away = Eigen::Vector3d::UnitX();
    away.normalize();
    if (col.form == DistanceForm::kAveraged) {
      for (int t = 0; t < hp; ++t) e0.col(t) = masked(x0 - o.Y.col(t));  // P_X x_i(k) - Y_j (Eq. 23)
      add_averaged_rows(terms::Limit::kCollision, i, mask_col, D, col.gain, col.soft_range, eps_col, col_soft,
                        col_hard, D + col.margin);
    } else {
      const Eigen::Matrix3Xd& own = own_plan_for(o);
      if (col_soft) {
        if (o.has_plan) {
          terms::accumulate_per_step_soft(terms::Limit::kCollision, x0, Xlin, o.Y, mask_col, D, col.gain,
                                          col.soft_range, eps_col, per_step_scale, away, q, M);
        } else {
          for (int t = 0; t < hp; ++t) scratch3.col(t) = o.now;
          terms::accumulate_per_step_soft(terms::Limit::kCollision, x0, Xlin, scratch3, mask_col, D, col.gain,
                                          col.soft_range, eps_col, per_step_scale, away, q, M);
        }
        any_per_step_soft = true;
      }
      if (col_hard) {
        const double half = 0.5 * (D + col.margin);
        if (o.has_plan) {
          // Buffered Voronoi cell per step: plane through the midpoint of both previous plans.
          for (int t = 0; t < hp; ++t) {
            Eigen::Vector3d d = masked(own.col(t) - o.Y.col(t));
            const double dn = d.norm();
            d = dn > 1e-9 ? Eigen::Vector3d(d / dn) : away;
            const Eigen::Vector3d mid = 0.5 * (own.col(t) + o.Y.col(t));
            add_row(t, i, -d, -d.dot(mid) - half);  // d'(x - mid) >= (D + margin)/2
          }
        } else {
          // Classic buffered Voronoi cell from both current positions, held for every step.
          const Eigen::Vector3d mid = 0.5 * (x0 + o.now);
          for (int t = 0; t < hp; ++t) add_row(t, i, -away, -away.dot(mid) - half);
        }
      }
    }
  }

  // Obstacles (Assumption 4: through the nearest point), nearest first up to the capacity
  // (insertion into a fixed buffer sorted by clearance).
  int n_obs = 0;
  for (int k = 0; k < static_cast<int>(in.obstacles.size()); ++k) {
    const double c = clearance(in.obstacles[k], x0, planar);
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
  for (int k = 0; k < n_obs; ++k) {
    const Obstacle& ob = in.obstacles[obs_idx[k]];
    const int group = base_obstacle + k;
    const Eigen::Vector3d c0 = nearest_point(ob, x0, planar);
    Eigen::Vector3d away = masked(x0 - c0);
    if (away.norm() < 1e-9) {
      const Eigen::Vector3d centre = ob.type == Obstacle::Type::kBox ? Eigen::Vector3d(0.5 * (ob.min + ob.max)) : ob.center;
      away = masked(x0 - centre);
      if (away.norm() < 1e-9) away = Eigen::Vector3d::UnitX();
    }
    away.normalize();
    if (col.form == DistanceForm::kAveraged) {
      for (int t = 0; t < hp; ++t) e0.col(t) = masked(x0 - c0);
      add_averaged_rows(terms::Limit::kCollision, group, mask_col, D, col.gain, col.soft_range, eps_col, col_soft,
                        col_hard, D + col.margin);
    } else {
      for (int t = 0; t < hp; ++t) scratch3.col(t) = nearest_point(ob, Xlin.col(t), planar);
      if (col_soft) {
        terms::accumulate_per_step_soft(terms::Limit::kCollision, x0, Xlin, scratch3, mask_col, D, col.gain,
                                        col.soft_range, eps_col, per_step_scale, away, q, M);
        any_per_step_soft = true;
      }
      if (col_hard) {
        for (int t = 0; t < hp; ++t) {
          Eigen::Vector3d d = masked(Xlin.col(t) - scratch3.col(t));
          const double dn = d.norm();
          d = dn > 1e-9 ? Eigen::Vector3d(d / dn) : away;
          // Tangent plane at the nearest point: d'(x - c) >= D + margin.
          add_row(t, group, -d, -d.dot(scratch3.col(t)) - (D + col.margin));
        }
      }
    }
  }

  // Connectivity with every graph neighbour heard from (3-D distance).
  int link = 0;
  for (int i = 0; i < n_others && link < s.max_neighbours; ++i) {
    const Other& o = others[i];
    if (o.neighbour < 0) continue;
    const int group = base_link + link++;
    Eigen::Vector3d towards = o.now - x0;
    if (towards.norm() < 1e-9) towards = Eigen::Vector3d::UnitX();
    towards.normalize();
    (void)own_plan_for;
    if (con.form == DistanceForm::kAveraged) {
      for (int t = 0; t < hp; ++t) e0.col(t) = x0 - o.Y.col(t);
      add_averaged_rows(terms::Limit::kConnectivity, group, full, E, con.gain, con.soft_range, eps_con, con_soft,
                        con_hard, E);
    } else {
      if (con_soft) {
        if (o.has_plan) {
          terms::accumulate_per_step_soft(terms::Limit::kConnectivity, x0, Xlin, o.Y, full, E, con.gain,
                                          con.soft_range, eps_con, per_step_scale, -towards, q, M);
        } else {
          for (int t = 0; t < hp; ++t) scratch3.col(t) = o.now;
          terms::accumulate_per_step_soft(terms::Limit::kConnectivity, x0, Xlin, scratch3, full, E, con.gain,
                                          con.soft_range, eps_con, per_step_scale, -towards, q, M);
        }
        any_per_step_soft = true;
      }
      if (con_hard) {
        for (int t = 0; t < hp && n_conn < static_cast<int>(conn.size()); ++t) {
          ConnBlock& b = conn[n_conn++];
          b.t = t;
          b.group = group;
          // Centre: the midpoint of both CURRENT positions (a centre moving with the previous
          // plans would drag a quadcopter pinned on its face along with them).
          b.center = 0.5 * (x0 + o.now);
        }
      }
    }
  }

  // Workspace box (Sec. 4.3) on every predicted position: hard rows, never relaxed (no slack in
  // the relaxed QP), so that a wall is never traded for a slack of the collision or connectivity
  // rows (the paper formulation's closed loop used to leave the box so, docs/controller.md
  // "Workspace box"). Each bound is widened around one input sequence that the velocity box
  // allows, per axis: towards the box at full speed, stopping on its face, the last free input
  // (held to Hp, Eq. A.3) chosen so that the held steps end on the face. Inside the box that
  // sequence is u = 0 and the rows are the box itself; outside they demand the way back; and the
  // sequence holds every workspace row, so these rows never make the plain or relaxed QP
  // infeasible, however far outside x0 is and however long the held tail.
  if (s.workspace.enabled) {
    Eigen::Vector3d p = x0, u = Eigen::Vector3d::Zero();  // the sequence's position and input
    for (int t = 0; t < hp; ++t)
      for (int a = 0; a < 3; ++a) {
        const double lo_box = s.workspace.min(a), hi_box = s.workspace.max(a);
        if (t < hu) {
          const int held = t == hu - 1 ? hp - hu + 1 : 1;  // steps this input is applied for
          const double target = std::clamp(p(a), lo_box, hi_box);
          u(a) = std::clamp((target - p(a)) / (T * held), s.velocity_min(a), s.velocity_max(a));
        }
        p(a) += T * u(a);
        const double hi = p(a) > hi_box ? p(a) + kReachMargin : hi_box;
        const double lo = p(a) < lo_box ? p(a) - kReachMargin : lo_box;
        add_row(t, workspace_group, Eigen::Vector3d::Unit(a), hi);
        add_row(t, workspace_group, -Eigen::Vector3d::Unit(a), -lo);
      }
  }

  if (any_per_step_soft) {
    h_soft = true;
    hz.add_kron_blocks(M, 1.0, H, suffix);
    hz.transpose_apply(q, f, 1.0, true);
  }
  // The averaged soft terms' Hessian parts (Eq. 28 / 32 convexified), all pairs at once: one
  // rank-k update and one pass for the Kronecker part, on the lower triangle, then mirrored where
  // the upper triangle is read (per pair, 7 full rank-one updates and 7 passes cost 0.8 us more
  // at Hp 15).
  if (n_soft > 0 || pp_soft.any()) {
    h_soft = true;
    // Our kernel on contiguous columns (Eigen's per-column block expressions cost 1.4 us more).
    double* h = H.data();
    qp::dense::rank_update_lower(Gsoft.data(), static_cast<int>(Gsoft.rows()), n, n_soft, h, n);
    if (pp_soft.any())
      for (int b = 0; b < hu; ++b)
        for (int a = b; a < hu; ++a) {
          const double l = hz.ltl(a, b);
          for (int d = 0; d < 3; ++d) h[static_cast<std::ptrdiff_t>(n) * (3 * b + d) + 3 * a + d] += pp_soft(d) * l;
        }
    if (!s.fast_path || sink)
      for (int j = 0; j < n; ++j)
        for (int i = j + 1; i < n; ++i) h[static_cast<std::ptrdiff_t>(n) * i + j] = h[static_cast<std::ptrdiff_t>(n) * j + i];
  }
}

// The horizon-averaged terms of one pair (quadcopter or obstacle), e0 = P_X x_i(k) - Y (Eq. 23)
// already in `e0`: the soft term (Eq. 26-28 collision, Eq. 30-32 connectivity, convexified) and
// the hard row on the linearised squared average distance (Eq. 24), stored as an explicit row:
// Eq. 25 (collision): delta_bar^2 >= r^2, i.e. -grad'U <= ||e0||^2/Hp - r^2, r = D + margin;
// Eq. 29 (connectivity): delta_bar^2 <= E^2, i.e. grad'U <= E^2 - ||e0||^2/Hp.
void Controller::Impl::add_averaged_rows(terms::Limit kind, int group, const Eigen::Vector3d& mask3, double limit,
                                         double gain, double range, double eps, bool soft, bool hard,
                                         double hard_limit) {
  // What the soft term and the hard row share: ||e0||^2 and the sums of P_U' e0 (once per pair).
  const double e0_squared = e0.squaredNorm();
  hz.transpose_sums(e0, pair_sums);
  if (soft) {
    // Eq. 26-28 / 30-32 convexified (terms::add_averaged_soft), its Hessian terms accumulated:
    // rank-one parts as columns of Gsoft, Kronecker parts as per-axis coefficients, added to H
    // once for all pairs at the end of build_rows_and_soft.
    h_soft = true;
    const terms::QuadraticModel qm =
        terms::averaged_soft_model(hz, kind, e0_squared, pair_sums, limit, gain, range, eps, grad);
    if (qm.active) {
      f += qm.potential.d1 * grad;  // Eq. 27 / 31
      if (qm.rank1_kept > 0.0 && n_soft < Gsoft.cols()) Gsoft.col(n_soft++) = std::sqrt(qm.rank1_kept) * grad;
      if (qm.pp_kept > 0.0) pp_soft += (qm.pp_kept * T * T / hp) * mask3;
    }
  }
  if (!hard || n_exp >= Aexp.rows()) return;
  const double v = terms::linearised_average_distance(hz, e0_squared, pair_sums, grad);
  const bool collision = kind == terms::Limit::kCollision;
  Aexp.row(n_exp) = (collision ? -1.0 : 1.0) * grad.transpose();
  bexp(n_exp) = collision ? v - hard_limit * hard_limit : hard_limit * hard_limit - v;
  exp_group[n_exp] = group;
  ++n_exp;
}

double Controller::Impl::row_value(int kind, int index, const Eigen::Ref<const Eigen::VectorXd>& Uv) const {
  // Violation (> 0 violated) of one candidate row at the input sequence whose positions are in X.
  switch (kind) {
    case 0: {
      const StepRow& r = rows[index];
      return r.a.dot(X.col(r.t)) - r.b;
    }
    case 1: return Aexp.row(index).dot(Uv) - bexp(index);
    case 3: {
      const RateRow& r = rate[index];
      return r.sign * (Uv(r.var) - (r.prev >= 0 ? Uv(r.prev) : u_prev(r.axis))) - r.b;
    }
    default: {
      const ConnBlock& b = conn[index / kNormals];
      const double h = 0.5 * (s.connectivity.max_distance - s.collision.margin) * cos_beta;
      return normals().n[index % kNormals].dot(X.col(b.t) - b.center) - h;
    }
  }
}

// The row (kind, index) as a dense normal on U: a'U <= returned right-hand side (a: n entries).
double Controller::Impl::dense_normal(int kind, int index, Eigen::Ref<Eigen::VectorXd> a) const {
  return dense_normal_to(kind, index, a.data());
}

// dense_normal into n contiguous doubles (a row of the row-major Aq, or a vector).
double Controller::Impl::dense_normal_to(int kind, int index, double* a) const {
  // a' x(t+1) with x(t+1) = x0 + T sum_s Lhat(t,s) u_s: the coefficients (T Lhat(t,s)) a.
  auto position_row = [&](int t, const Eigen::Vector3d& v) {
    const double* tl = &t_lhat[static_cast<size_t>(t) * hu];
    for (int sidx = 0; sidx < hu; ++sidx) {
      a[3 * sidx] = tl[sidx] * v.x();
      a[3 * sidx + 1] = tl[sidx] * v.y();
      a[3 * sidx + 2] = tl[sidx] * v.z();
    }
  };
  switch (kind) {
    case 0: {
      const StepRow& row = rows[index];
      position_row(row.t, row.a);
      return row.b - row.a.dot(x0_cache);
    }
    case 1:
      for (int j = 0; j < n; ++j) a[j] = Aexp(index, j);
      return bexp(index);
    case 3: {
      const RateRow& row = rate[index];
      std::fill(a, a + n, 0.0);
      a[row.var] = row.sign;
      if (row.prev >= 0) a[row.prev] = -row.sign;
      return row.b + (row.prev >= 0 ? 0.0 : row.sign * u_prev(row.axis));
    }
    default: {
      const ConnBlock& b = conn[index / kNormals];
      const Eigen::Vector3d& nk = normals().n[index % kNormals];
      const double h = 0.5 * (s.connectivity.max_distance - s.collision.margin) * cos_beta;
      position_row(b.t, nk);
      return h + nk.dot(b.center) - nk.dot(x0_cache);
    }
  }
}

void Controller::Impl::write_row(int r, int kind, int index) {
  double* row_out = &Aq(r, 0);  // row-major: the row is contiguous
  std::fill(row_out + n, row_out + Aq.cols(), 0.0);  // slack columns
  bq(r) = dense_normal_to(kind, index, row_out);
}

// Input-rate rows (issue 5): a_min T <= u(k+s) - u(k+s-1) <= a_max T per axis, s = 0..Hu-1, as
// rows on U; only finite bounds give rows. u(k-1) enters the right-hand side of the s = 0 rows.
void Controller::Impl::build_rate_rows() {
  rate.clear();
  if (!s.rate_limited()) return;
  for (int k = 0; k < hu; ++k)
    for (int a = 0; a < 3; ++a) {
      const int var = 3 * k + a, prev = k == 0 ? -1 : 3 * (k - 1) + a;
      if (std::isfinite(s.acceleration_max(a))) rate.push_back(RateRow{var, prev, a, 1.0, s.acceleration_max(a) * T});
      if (std::isfinite(s.acceleration_min(a))) rate.push_back(RateRow{var, prev, a, -1.0, -s.acceleration_min(a) * T});
    }
  rate_in.assign(rate.size(), 0);
}

void Controller::Impl::select_near_rate() {
  // Screening at the shifted previous plan: rows within kScreenRate of their bound.
  for (int i = 0; i < static_cast<int>(rate.size()); ++i)
    if (row_value(3, i, Ulin) > -kScreenRate * rate[i].b) select(3, i, rate_group);
}

void Controller::Impl::rate_project(Eigen::Ref<Eigen::VectorXd> Uv) const {
  // Fallback plans: clip each input into the rate band around the previous one (and the box;
  // the intersection is never empty because the previous input lies in the box).
  if (rate.empty()) return;
  for (int k = 0; k < hu; ++k)
    for (int a = 0; a < 3; ++a) {
      const double prev = k == 0 ? u_prev(a) : Uv(3 * (k - 1) + a);
      double v = std::clamp(Uv(3 * k + a), prev + s.acceleration_min(a) * T, prev + s.acceleration_max(a) * T);
      Uv(3 * k + a) = std::clamp(v, lb(3 * k + a), ub(3 * k + a));
    }
}

void Controller::Impl::assign_slot(int r, int group) {
  if (group == workspace_group) return;  // the workspace rows are never relaxed (build_rows_and_soft)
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
  if (!rate.empty()) assign_slot(-1, rate_group);
  for (int bi = 0; bi < n_conn; ++bi) assign_slot(-1, conn[bi].group);
}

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

// Hands our Cholesky factor of H (computed for the unconstrained optimum) to the solver, for the
// plain QP (nq = n) or the relaxed one (blockdiag(H, kSlackQuadratic I), factor
// blockdiag(L, sqrt(kSlackQuadratic) I)): no second factorisation, and one per step, not one per
// screening pass.
bool Controller::Impl::prepare_solver(int nq) {
  qp::Status st;
  if (nq == n) {
    st = solver.prepare_factor(Lh);
  } else {
    auto L = Lq.topLeftCorner(nq, nq);
    L.topLeftCorner(n, n) = Lh;
    L.bottomRows(nq - n).setZero();
    for (int g = n; g < nq; ++g) L(g, g) = std::sqrt(kSlackQuadratic);
    st = solver.prepare_factor(L);
  }
  prepared_nq = st == qp::Status::kOptimal ? nq : 0;
  return prepared_nq == nq;
}

// Records the active set of the solution used this step, in terms of rows and variables that
// can be found again in a later step (issue 4: warm start from the previous active set).
// A fresh memory slot for this step's final active set (entries to be filled by the caller).
ActiveMemory& Controller::Impl::begin_memory(bool relaxed) {
  ActiveMemory& slot = memory_slot(relaxed);
  slot.valid = true;
  slot.relaxed = relaxed;
  slot.age = 0;
  slot.unconstrained = Uunc;
  slot.entries.clear();
  return slot;
}

void Controller::Impl::remember_active(bool relaxed) {
  ActiveMemory* slot = &begin_memory(relaxed);
  for (const qp::ActiveConstraint& c : solver.active_set()) {
    if (slot->entries.size() == slot->entries.capacity()) break;
    MemoryEntry e;
    if (c.kind == qp::ActiveConstraint::Kind::kRow) {
      if (c.index >= m_sel) continue;
      e = memory_entry(sel_kind[c.index], sel_index[c.index], sel_group[c.index]);
    } else if (c.index < n) {
      e.type = c.kind == qp::ActiveConstraint::Kind::kLower ? MemoryEntry::Type::kLower : MemoryEntry::Type::kUpper;
      e.index = c.index;
    } else {
      if (c.kind != qp::ActiveConstraint::Kind::kLower || c.index - n >= n_slots) continue;
      e.type = MemoryEntry::Type::kSlackLower;
      e.index = group_of_slot[c.index - n];
      if (e.index < 0) continue;
    }
    slot->entries.push_back(e);
  }
}

// A row of this step as a memory entry (kind, index, group and, for step rows and connectivity
// faces, where it sits in the horizon), to be found again at a later step (find_entry).
MemoryEntry Controller::Impl::memory_entry(int kind, int index, int group) const {
  MemoryEntry e;
  e.type = MemoryEntry::Type::kRow;
  e.kind = kind;
  e.index = index;
  e.group = group;
  if (kind == 0) {
    const StepRow& r = rows[index];
    e.t = r.t;
    e.sub = r.sub;
    e.stride = 1;
    for (int k = index + 1; k < n_rows && rows[k].group == r.group && rows[k].t == r.t; ++k) ++e.stride;
    e.stride += r.sub;
  } else if (kind == 2) {
    e.t = conn[index / kNormals].t;
    e.sub = index % kNormals;
  }
  return e;
}

int Controller::Impl::row_group(int kind, int index) const {
  switch (kind) {
    case 0: return rows[index].group;
    case 1: return exp_group[index];
    case 3: return rate_group;
    default: return conn[index / kNormals].group;
  }
}

// The row of this step that corresponds to a remembered one `shift` steps later in the horizon
// (its step t - shift), selected for the solver; returns its position in the selection or -1.
int Controller::Impl::map_entry(const MemoryEntry& e, int shift, bool relaxed) {
  const int index = find_entry(e, shift);
  if (index < 0) return -1;
  select(e.kind, index, e.group);
  const int pos = selected(e.kind, index) - 1;
  if (pos >= 0 && relaxed) assign_slot(pos, e.group);
  return pos;
}

// The index of the row of this step that corresponds to a remembered one `shift` steps later in
// the horizon (its step t - shift), or -1.
int Controller::Impl::find_entry(const MemoryEntry& e, int shift) const {
  int index = -1;
  switch (e.kind) {
    case 0: {
      const int t = e.t - shift;
      const int i = e.index - shift * e.stride;
      if (t >= 0 && i >= 0 && i < n_rows && rows[i].group == e.group && rows[i].t == t && rows[i].sub == e.sub) index = i;
      break;
    }
    case 1:
      if (e.index < n_exp && exp_group[e.index] == e.group) index = e.index;
      break;
    case 3: {
      // Rate rows are fixed at setup, ordered by input step: the same axis and sign on the input
      // `shift` steps earlier.
      const int count = static_cast<int>(rate.size());
      if (e.index >= count) break;
      const int per_step = count / hu;
      const int i = e.index - shift * per_step;
      if (i >= 0 && rate[i].axis == rate[e.index].axis && rate[i].sign == rate[e.index].sign) index = i;
      break;
    }
    default: {
      const int b = e.index / kNormals - shift;
      if (b >= 0 && b < n_conn && conn[b].group == e.group && conn[b].t == e.t - shift) index = b * kNormals + e.sub;
      break;
    }
  }
  return index;
}

// Warm start (issue 4): the remembered active set of the earlier step whose unconstrained optimum
// is nearest to this one, shifted by kWarmShift steps per step of age, mapped onto this step's
// rows and variables and given to the solver as its first working set. Any guess is safe: the
// solver drops what does not belong and adds what is missing (the optimum is the same).
void Controller::Impl::propose_guess(bool relaxed) {
  guess_pending = false;
  const ActiveMemory* best = nullptr;
  double best_distance = kInf;
  for (const auto& mem : memory) {
    if (!mem.valid || mem.relaxed != relaxed || mem.age > kWarmHistory) continue;
    if (!relaxed && static_cast<int>(mem.entries.size()) < kPlainGuessMin) continue;  // small plain sets: our check only
    const double dist = (mem.unconstrained - Uunc).squaredNorm();
    if (dist < best_distance) {
      best_distance = dist;
      best = &mem;
    }
  }
  warm_guess.clear();
  if (!best) return;
  const int shift = kWarmShift * best->age;
  for (const MemoryEntry& e : best->entries) {
    switch (e.type) {
      case MemoryEntry::Type::kRow: {
        const int pos = map_entry(e, shift, relaxed);
        if (pos >= 0) warm_guess.push_back({qp::ActiveConstraint::Kind::kRow, pos});
        break;
      }
      case MemoryEntry::Type::kLower:
      case MemoryEntry::Type::kUpper: {
        const int i = e.index - 3 * shift;
        if (i >= 0)
          warm_guess.push_back({e.type == MemoryEntry::Type::kLower ? qp::ActiveConstraint::Kind::kLower
                                                                    : qp::ActiveConstraint::Kind::kUpper, i});
        break;
      }
      case MemoryEntry::Type::kSlackLower:
        if (relaxed && slot_of_group[e.index] >= 0)
          warm_guess.push_back({qp::ActiveConstraint::Kind::kLower, n + slot_of_group[e.index]});
        break;
    }
  }
  solver.set_warm_start(warm_guess);
}

int Controller::Impl::select(int kind, int index, int group) {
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

int Controller::Impl::add_violated(const Eigen::Ref<const Eigen::VectorXd>& Uv, bool relaxed, bool dry) {
  // Every candidate row is checked at Uv (positions in X); violated ones join the solver's set.
  // In the relaxed QP a row of a group that has a slack is satisfied up to that slack. A dry run
  // (the unconstrained optimum's check: the remembered-set path needs no rows) stops at the first.
  int violated = 0;
  auto allowed = [&](int group) {
    if (!relaxed || slot_of_group[group] < 0) return kRowTolerance;
    return kRowTolerance + std::max(0.0, xq(n + slot_of_group[group]));
  };
  for (int i = 0; i < n_rows; ++i) {
    if (step_in[i] || !(row_value(0, i, Uv) > allowed(rows[i].group))) continue;
    if (dry) return 1;
    violated += select(0, i, rows[i].group);
  }
  for (int i = 0; i < n_exp; ++i) {
    if (exp_in[i] || !(row_value(1, i, Uv) > allowed(exp_group[i]))) continue;
    if (dry) return 1;
    violated += select(1, i, exp_group[i]);
  }
  for (int i = 0; i < static_cast<int>(rate.size()); ++i) {
    if (rate_in[i] || !(row_value(3, i, Uv) > allowed(rate_group))) continue;
    if (dry) return 1;
    violated += select(3, i, rate_group);
  }
  const double h = 0.5 * (s.connectivity.max_distance - s.collision.margin) * cos_beta;
  for (int bi = 0; bi < n_conn; ++bi) {
    const ConnBlock& b = conn[bi];
    if ((X.col(b.t) - b.center).norm() <= h) continue;  // inside the inscribed ball: every face holds
    // Only the most violated face of a block joins per pass (its neighbours usually follow).
    int worst = -1;
    double worst_value = 0.0;
    for (int k = 0; k < kNormals; ++k) {
      if (conn_in[bi * kNormals + k]) continue;
      const double v = row_value(2, bi * kNormals + k, Uv) - allowed(b.group);
      if (v > worst_value) {
        worst_value = v;
        worst = k;
      }
    }
    if (worst >= 0) {
      if (dry) return 1;
      violated += select(2, bi * kNormals + worst, b.group);
    }
  }
  return violated;
}

void Controller::Impl::clear_selection() {
  for (int r = 0; r < m_sel; ++r) {
    const int k = sel_kind[r], i = sel_index[r];
    selected(k, i) = 0;
  }
  m_sel = 0;
  overflow = false;
  for (int g = 0; g < n_groups; ++g) slot_of_group[g] = -1;
  for (int& g : group_of_slot) g = -1;
  n_slots = 0;
  relaxed_active = false;
  prepared_nq = 0;
  guess_pending = false;  // set for the relaxed QP (solve_screened)
  for (auto& mem : memory) ++mem.age;
}

void Controller::Impl::select_all() {
  for (int i = 0; i < n_rows; ++i) select(0, i, rows[i].group);
  for (int i = 0; i < n_exp; ++i) select(1, i, exp_group[i]);
  for (int i = 0; i < static_cast<int>(rate.size()); ++i) select(3, i, rate_group);
  for (int bi = 0; bi < n_conn; ++bi)
    for (int k = 0; k < kNormals; ++k) select(2, bi * kNormals + k, conn[bi].group);
}

void Controller::Impl::select_near(const Eigen::Ref<const Eigen::Matrix3Xd>& Xref) {
  // Screening: rows within kScreenDistance of activity at the linearisation positions.
  X = Xref;
  for (int i = 0; i < n_rows; ++i)
    if (row_value(0, i, U) > -kScreenDistance) select(0, i, rows[i].group);
  for (int i = 0; i < n_exp; ++i) select(1, i, exp_group[i]);  // few (Eq. 25, 29): all of them
  select_near_rate();
  const double h = 0.5 * (s.connectivity.max_distance - s.collision.margin) * cos_beta;
  for (int bi = 0; bi < n_conn; ++bi) {
    const ConnBlock& b = conn[bi];
    if ((X.col(b.t) - b.center).norm() <= h - kScreenFaces) continue;
    int best = -1;
    double best_value = -kScreenFaces;
    for (int k = 0; k < kNormals; ++k) {
      const double v = row_value(2, bi * kNormals + k, U);
      if (v > best_value) {
        best_value = v;
        best = k;
      }
    }
    if (best >= 0) select(2, bi * kNormals + best, b.group);
  }
}

void Controller::Impl::enter_relaxed() {
  relaxed_active = true;
  overflow = false;
  const int n_max = static_cast<int>(Hq.rows());
  if (!s.fast_path || sink) {  // the fast path hands the solver its factor; Hq is for the dump
    Hq.setZero();
    Hq.topLeftCorner(n, n) = H;
    for (int g = n; g < n_max; ++g) Hq(g, g) = kSlackQuadratic;
  }
  fq.head(n) = f;
  fq.tail(n_max - n).setConstant(kSlackLinear);
  lbq.head(n) = lb;
  ubq.head(n) = ub;
  lbq.tail(n_max - n).setZero();
  ubq.tail(n_max - n).setConstant(kInf);
  xq.setZero();
}

bool Controller::Impl::solve_screened(bool relaxed, bool screen, int& iterations) {
  if (relaxed && !relaxed_active) {
    enter_relaxed();
    assign_all_slots();
    guess_pending = s.fast_path;
  }
  int last_nq = -1;
  for (int pass = 0; pass < kMaxScreenPasses; ++pass) {
    const int nq = relaxed ? n + n_slots : n;
    // Fast path: the first pass starts from an earlier step's active set; later passes only
    // append rows, so the previous pass's active set is still valid (warm start).
    bool warm = nq == last_nq;
    if (guess_pending) {
      propose_guess(relaxed);
      warm = !warm_guess.empty();
    } else if (warm && s.fast_path) {
      // The rows just appended are violated at the last pass's optimum: its active set plus them
      // is checked as a whole first (one reduced KKT solve), as a guess.
      solver.set_warm_start(solver.active_set());
    }
    if (relaxed)
      for (int r = 0; r < m_sel; ++r) assign_slot(r, sel_group[r]);
    last_nq = nq;
    qp::Status st;
    if (s.fast_path) {
      // Our Cholesky factor, handed over once per step (issue 4).
      if (prepared_nq != nq && !prepare_solver(nq)) return false;
      // The selected rows copied column-major with leading dimension m_sel (the solver's layout).
      const auto A = compact_rows(nq);
      if (relaxed)
        st = solver.solve_prepared(fq.head(nq), lbq.head(nq), ubq.head(nq), A, bq.head(m_sel), warm);
      else
        st = solver.solve_prepared(f, lb, ub, A, bq.head(m_sel), warm);
    } else if (relaxed) {
      st = solver.solve(Hq.topLeftCorner(nq, nq), fq.head(nq), lbq.head(nq), ubq.head(nq), compact_rows(nq),
                        bq.head(m_sel), warm);
    } else {
      st = solver.solve(H, f, lb, ub, compact_rows(n), bq.head(m_sel), warm);
    }
    iterations += solver.iterations();
    if (st != qp::Status::kOptimal) return false;
    const auto x = solver.solution();  // a view: no copy, no allocation whatever nq
    xq.head(nq) = x;
    U = x.head(n);
    if (!U.allFinite()) return false;
    hz.positions(x0_cache, U, X);
    bool done = false;
    if (!screen) {
      done = !overflow;
    } else if (add_violated(U, relaxed) == 0) {
      done = true;
    } else if (overflow) {
      return false;
    }
    if (done) {
      // Relaxed QPs, and plain QPs with large active sets: for the plain QPs with few active rows
      // (robust formulation) a remembered set that fails its check costs more than the cold solve
      // (measured: p99 +30 %).
      // Every final active set is remembered: the next plain QP checks it with our own factor
      // first (solve_remembered_plain, cheap); the solver's own check of a remembered set is
      // tried only for sets of at least kPlainGuessMin members (plain_guess_available).
      remember_active(relaxed);
      return true;
    }
    if (!screen) return false;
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

bool Controller::Impl::slacks_zero() const {
  for (int g = 0; g < n_slots; ++g)
    if (xq(n + g) > kZeroSlack) return false;
  return true;
}

bool Controller::Impl::plain_guess_available(int min_size) const {
  for (const auto& mem : memory)
    if (mem.valid && !mem.relaxed && mem.age <= kWarmHistory && static_cast<int>(mem.entries.size()) >= min_size)
      return true;
  return false;
}

bool Controller::Impl::recently_relaxed() const {
  for (const auto& mem : memory)
    if (mem.valid && mem.relaxed && mem.age <= kWarmHistory) return true;
  return false;
}

// Issue 4: the plain QP from the remembered active set of a recent step, with our own Cholesky
// factor of H and no solver. On the working set W (rows as equalities, bounds fixed; normals N,
// right-hand sides c) the equality-constrained optimum is
//     U = Uunc - H^-1 N y,   (N' H^-1 N) y = N' Uunc - c,
// computed as V = L^-1 N, S = V'V (Cholesky), U = Uunc - L^-T V y. It is the optimum of the
// full QP when every KKT condition holds: y >= 0 (dual), every bound and every candidate row
// outside W satisfied (primal; stationarity and complementarity hold by construction). Rounds:
// negative multipliers leave W, violated bounds and rows join it (kGuessRounds at most). Strict
// tolerances (1e-10 on rows and bounds, 1e-9 relative on multipliers), tighter than the solver's
// acceptance, so the answer is the plain path's to rounding. A member whose normal depends on
// the earlier ones leaves (below). False if no remembered plain set, a non-finite normal, a
// violated member or dependent row, or no convergence within the rounds: the solver decides
// (only U and X have changed then, and every later path overwrites them).
bool Controller::Impl::solve_remembered_plain(int& iterations) {
  constexpr int kGuessRounds = 8;
  constexpr double kPrimalTol = 1e-10;
  constexpr double kDualTol = 1e-9;
  constexpr double kPivot = 1e-12;
  const ActiveMemory* best = nullptr;
  double best_distance = kInf;
  for (const auto& mem : memory) {
    if (!mem.valid || mem.relaxed || mem.age > kWarmHistory) continue;
    const double dist = (mem.unconstrained - Uunc).squaredNorm();
    if (dist < best_distance) {
      best_distance = dist;
      best = &mem;
    }
  }
  if (!best) return false;
  gmem.clear();
  const int shift = kWarmShift * best->age;
  for (const MemoryEntry& e : best->entries) {
    if (static_cast<int>(gmem.size()) >= n) break;
    if (e.type == MemoryEntry::Type::kRow) {
      const int index = find_entry(e, shift);
      if (index >= 0) gmem.push_back({e.kind, index});
    } else if (e.type == MemoryEntry::Type::kLower || e.type == MemoryEntry::Type::kUpper) {
      const int i = e.index - 3 * shift;
      if (i >= 0 && i < n) gmem.push_back({e.type == MemoryEntry::Type::kLower ? 4 : 5, i});
    }
  }
  int changes = 0;
  int computed = 0;  // members 0..computed-1 have their column of V (L^-1 normal) and residual
  const int ldv = static_cast<int>(Vg.cols());
  for (int round = 0; round < kGuessRounds; ++round) {
    int nw = static_cast<int>(gmem.size());
    if (nw > n) return false;
    // New members: normals as columns of V (row-major, so that one forward substitution serves
    // them all), residuals at the unconstrained optimum. Members kept from the last round keep
    // theirs (the factor is the same all step).
    for (int k = computed; k < nw; ++k) {
      const GuessMember& g = gmem[k];
      double c;
      if (g.kind >= 4) {
        row_scratch.setZero();
        row_scratch(g.index) = g.kind == 5 ? 1.0 : -1.0;
        c = g.kind == 5 ? ub(g.index) : -lb(g.index);
      } else {
        c = dense_normal(g.kind, g.index, row_scratch);
      }
      rg(k) = row_scratch.dot(Uunc) - c;
      for (int i = 0; i < n; ++i) Vg(i, k) = row_scratch(i);
    }
    if (nw > computed) qp::dense::forward_rows(Lh.data(), n, Lh_inv.data(), n, &Vg(0, computed), nw - computed, ldv);
    computed = nw;
    // S = V'V (lower triangle), then its Cholesky factor in place. In the first round, a member of
    // the remembered set whose normal depends on the earlier members' (squared pivot L_kk^2 not
    // above 1e-12 S_kk: a standing deadlock's rows on the held tail, where two rows of one
    // direction span the rest) leaves: if its row is consistent with the rest it holds at the
    // solution anyway (multiplier 0); if not, the primal check below finds it violated and ends
    // the rounds. Removing member k leaves the factor's columns before k valid (without row k), so
    // the factorisation resumes at k. In later rounds a dependent member ends them (the solver
    // decides: dropping there made rounds that failed anyway longer, robust Hp 25 p99 3x).
    if (nw > 0) qp::dense::gram_lower_rows(Vg.data(), ldv, n, nw, Sg.data(), n);
    for (int k = 0; k < nw; ++k)
      if (!std::isfinite(Sg(k, k))) return false;  // a non-finite normal: the solver decides
    gdropped.clear();
    int first = 0;
    while (nw > 0) {
      // The first member whose pivot fails (nw if none); the columns after it are untouched S.
      const int k = qp::dense::cholesky_prefix(Sg.data(), n, Sg.data(), n, nw, sg_inv.data(), first, kPivot);
      if (k == nw) break;
      if (round > 0) return false;
      // Member k leaves: its column of V and residual, its row and column of S and the factor.
      gdropped.push_back(gmem[k]);
      qp::dense::remove_row_column_lower(Sg.data(), n, nw, k);
      for (int j = k; j + 1 < nw; ++j) {
        gmem[j] = gmem[j + 1];
        rg(j) = rg(j + 1);
        for (int i = 0; i < n; ++i) Vg(i, j) = Vg(i, j + 1);
      }
      gmem.pop_back();
      computed = --nw;
      first = k;
      ++changes;
    }
    auto y = yg.head(nw);
    y = rg.head(nw);
    if (nw > 0) {
      qp::dense::forward(Sg.data(), n, sg_inv.data(), nw, y.data());
      qp::dense::backward(Sg.data(), n, sg_inv.data(), nw, y.data());
    }
    // U = Uunc - L^-T V y.
    tg.setZero();  // member by member: independent sums (a dot product per row is latency-bound)
    for (int k = 0; k < nw; ++k) {
      const double yk = y(k);
      for (int i = 0; i < n; ++i) tg(i) += Vg(i, k) * yk;
    }
    qp::dense::backward(Lh.data(), n, Lh_inv.data(), n, tg.data());
    U = Uunc - tg;
    if (!U.allFinite()) return false;
    hz.positions(x0_cache, U, X);
    // Dual: negative multipliers leave.
    bool changed = false;
    const double dtol = kDualTol * (1.0 + (nw > 0 ? y.cwiseAbs().maxCoeff() : 0.0));
    int keep = 0;
    for (int k = 0; k < nw; ++k) {
      if (y(k) < -dtol) {
        changed = true;
        ++changes;
        continue;
      }
      if (keep != k) {  // the member's column of V and residual move with it
        gmem[keep] = gmem[k];
        rg(keep) = rg(k);
        for (int i = 0; i < n; ++i) Vg(i, keep) = Vg(i, k);
      }
      ++keep;
    }
    gmem.resize(keep);
    computed = keep;
    // Primal: bounds, then every candidate row (members hold with equality, to rounding).
    // A violated member (its equality missed beyond the tolerance: rounding of a nearly singular
    // set), or a row just dropped as dependent that is violated (inconsistent with the others: it
    // would be added and dropped again every round), ends the rounds: the solver decides.
    bool stuck = false;
    auto join = [&](int kind, int index) {
      changed = true;
      ++changes;
      auto same = [&](const GuessMember& g) { return g.kind == kind && g.index == index; };
      if (std::any_of(gmem.begin(), gmem.end(), same) || std::any_of(gdropped.begin(), gdropped.end(), same)) {
        stuck = true;
        return;
      }
      if (static_cast<int>(gmem.size()) < n) gmem.push_back({kind, index});
    };
    for (int i = 0; i < n; ++i) {
      if (U(i) < lb(i) - kPrimalTol * (1.0 + std::abs(lb(i)))) join(4, i);
      else if (U(i) > ub(i) + kPrimalTol * (1.0 + std::abs(ub(i)))) join(5, i);
    }
    for (int i = 0; i < n_rows; ++i)
      if (row_value(0, i, U) > kPrimalTol * (1.0 + std::abs(rows[i].b))) join(0, i);
    for (int i = 0; i < n_exp; ++i)
      if (row_value(1, i, U) > kPrimalTol * (1.0 + std::abs(bexp(i)))) join(1, i);
    for (int i = 0; i < static_cast<int>(rate.size()); ++i)
      if (row_value(3, i, U) > kPrimalTol * (1.0 + std::abs(rate[i].b))) join(3, i);
    const double h = 0.5 * (s.connectivity.max_distance - s.collision.margin) * cos_beta;
    for (int bi = 0; bi < n_conn; ++bi) {
      const ConnBlock& b = conn[bi];
      if ((X.col(b.t) - b.center).norm() <= h) continue;
      int worst = -1;
      double worst_value = kPrimalTol * (1.0 + h);
      for (int k = 0; k < kNormals; ++k) {
        const double v = row_value(2, bi * kNormals + k, U);
        if (v > worst_value) {
          worst_value = v;
          worst = k;
        }
      }
      if (worst >= 0) join(2, bi * kNormals + worst);
    }
    if (stuck) return false;
    if (!changed) {
      iterations += changes;
      // Remember this set for the next step (as remember_active does for the solver's).
      ActiveMemory* slot = &begin_memory(false);
      for (const GuessMember& g : gmem) {
        if (slot->entries.size() == slot->entries.capacity()) break;
        MemoryEntry e;
        if (g.kind >= 4) {
          e.type = g.kind == 4 ? MemoryEntry::Type::kLower : MemoryEntry::Type::kUpper;
          e.index = g.index;
        } else {
          e = memory_entry(g.kind, g.index, row_group(g.kind, g.index));
        }
        slot->entries.push_back(e);
      }
      return true;
    }
  }
  return false;
}

// The fast path once the unconstrained optimum is known to violate something (issue 4). The
// result is the one of the reference path (plain QP; if it has no solution, the relaxed QP):
// - a row alone infeasible in the velocity box (certify_infeasible) proves the plain QP
//   infeasible: the relaxed QP only;
// - after a relaxed step the relaxed QP is solved first: if every slack is 0 its solution is
//   feasible for the plain QP and satisfies its KKT conditions (exact penalty), so it is the plain
//   optimum; if not, the multipliers may prove the plain QP infeasible (Farkas); otherwise the
//   plain QP decides, as on the reference path, and the relaxed solution is used if it fails;
// - otherwise the plain QP first, and the relaxed QP if it fails.
bool Controller::Impl::solve_fast(int& iterations, StepStatus& status) {
  auto relaxed_screened = [&] {
    if (solve_screened(true, true, iterations)) return true;
    select_all();
    return solve_screened(true, false, iterations);
  };
  const bool certified = certify_infeasible();
  const bool relaxed_first = certified || recently_relaxed();
  // The plain QP first: a remembered active set checked with our factor, without the solver
  // (not with a QP sink: the dump shows the rows handed to the solver).
  bool plain_tried = false;
  if (!relaxed_first && !sink && plain_guess_available(1)) {
    if (solve_remembered_plain(iterations)) {
      status = StepStatus::kOptimal;
      return true;
    }
    plain_tried = true;  // the solver's check of the same set would fail alike: start it cold
  }
  // The rows the unconstrained optimum violates go to the solver first, then the screened ones.
  hz.positions(x0_cache, Uunc, X);
  add_violated(Uunc, false);
  select_near(Xlin);
  if (relaxed_first) {
    if (relaxed_screened()) {
      if (!certified && slacks_zero()) {
        status = StepStatus::kOptimal;
        return true;
      }
      status = StepStatus::kRelaxed;
      if (certified || certify_by_multipliers()) return true;
      if (certify_by_cells()) return true;
      U_keep = U;
      xq_keep = xq;
      X_keep = X;
      if (solve_screened(false, true, iterations)) {
        status = StepStatus::kOptimal;
        return true;
      }
      U = U_keep;
      xq = xq_keep;
      X = X_keep;
      return true;
    }
    if (certified) return false;
  }
  guess_pending = !plain_tried && plain_guess_available(kPlainGuessMin);
  if (solve_screened(false, true, iterations)) {
    status = StepStatus::kOptimal;
    return true;
  }
  status = StepStatus::kRelaxed;
  return relaxed_screened();
}

void Controller::Impl::emit(double time, bool relaxed, const char* status) {
  if (!sink) return;
  const int nq = relaxed ? n + n_slots : n;
  QpView v{agent_id,
           static_cast<std::int64_t>(std::llround(time / T)),
           relaxed ? Eigen::Ref<const Eigen::MatrixXd>(Hq.topLeftCorner(nq, nq)) : Eigen::Ref<const Eigen::MatrixXd>(H),
           relaxed ? Eigen::Ref<const Eigen::VectorXd>(fq.head(nq)) : Eigen::Ref<const Eigen::VectorXd>(f),
           relaxed ? Eigen::Ref<const Eigen::VectorXd>(lbq.head(nq)) : Eigen::Ref<const Eigen::VectorXd>(lb),
           relaxed ? Eigen::Ref<const Eigen::VectorXd>(ubq.head(nq)) : Eigen::Ref<const Eigen::VectorXd>(ub),
           compact_rows(nq),
           bq.head(m_sel),
           relaxed ? Eigen::Ref<const Eigen::VectorXd>(xq.head(nq)) : Eigen::Ref<const Eigen::VectorXd>(U),
           status};
  sink->on_qp(v);
}

const StepOutput& Controller::step(const StepInput& in) {
  Impl& m = *impl_;
  const auto t_start = std::chrono::steady_clock::now();
  const auto& s = m.s;
  const int hp = m.hp, hu = m.hu;
  const double T = m.T;
  m.clear_selection();
  int iterations = 0;
  StepStatus status = StepStatus::kOptimal;
  bool solved = false;
  const bool finite_input = in.position.allFinite() && std::isfinite(in.time);
  const Eigen::Vector3d x0 = finite_input ? in.position : Eigen::Vector3d::Zero();
  m.x0_cache = x0;

  // Plans keyed by stamp: a later time promotes the last plan to `committed`.
  if (m.current.valid && m.current.stamp < in.time - 1e-9) {
    m.committed.valid = true;
    m.committed.stamp = m.current.stamp;
    m.committed.U = m.current.U;
  }
  m.shifted(m.committed, in.time, m.Ulin);
  // u(k-1) for the rate rows: the first input of the committed plan (the command applied at the
  // previous step); zero before the first plan (the quadcopters start at rest).
  m.u_prev = m.committed.valid ? Eigen::Vector3d(m.committed.U.head<3>()) : Eigen::Vector3d::Zero();
  m.hz.positions(x0, m.Ulin, m.Xlin);
  if (m.current.valid && std::abs(m.current.stamp - in.time) < 1e-9) {
    m.shifted(m.current, in.time, m.Ulin_cur);
    m.hz.positions(x0, m.Ulin_cur, m.Xlin_cur);
  } else {
    m.Xlin_cur = m.Xlin;
  }

  if (finite_input) {
    m.gather(in);
    // Reference: Eq. 11-17 (dynamic) or Eq. 33 (predefined); w = constant part of z_i - r_i.
    const Eigen::Vector3d zi = x0 - m.fm.displacement;  // Eq. 2
    int N = 0;
    Eigen::Vector3d sum_now = Eigen::Vector3d::Zero();
    m.sumZ.setZero();
    for (int i = 0; i < m.n_others; ++i) {
      const Other& o = m.others[i];
      if (o.neighbour < 0) continue;
      const Eigen::Vector3d& dj = m.fm.neighbours[o.neighbour].displacement;
      for (int t = 0; t < hp; ++t) m.sumZ.col(t) += o.Y.col(t) - dj;  // z_j = x_j - d_j (Eq. 21)
      sum_now += o.now - dj;
      ++N;
    }
    double alpha;
    Eigen::Vector3d ref_now;
    if (s.reference == ReferenceKind::kDynamic) {
      // Eq. 16-17: R = Q + S U with S = P_U/(N+1), so z_i - r_i = (N/(N+1)) (P_X z_i + P_U U) - sum_j z_j/(N+1).
      alpha = static_cast<double>(N) / (N + 1);
      for (int t = 0; t < hp; ++t) m.w.col(t) = alpha * zi - m.sumZ.col(t) / (N + 1);
      ref_now = (zi + sum_now) / (N + 1);
    } else {
      // Eq. 33 reference, S = 0 (A.6-A.7).
      alpha = 1.0;
      const auto& R = m.fm.predefined_reference;
      const long k = std::max(0L, std::lround(in.time / T));
      const long last = static_cast<long>(R.size()) - 1;
      for (int t = 0; t < hp; ++t) m.w.col(t) = zi - R[std::min(k + t + 1, last)];
      ref_now = R[std::min(k, last)];
    }
    const double e = (zi - ref_now).norm();
    // Eq. 34: adaptive consensus weight.
    double lambda = s.consensus_weight.max;
    if (s.consensus_weight.min != s.consensus_weight.max) {
      const double er = s.consensus_weight.error_threshold;
      lambda = e < er ? s.consensus_weight.max - (s.consensus_weight.max - s.consensus_weight.min) / er * e
                      : s.consensus_weight.min;
    }
    // Right-hand-rule deadlock breaking (robust): shift the reference to the right of the way to it.
    if (s.deadlock.enabled) {
      double dmin = kInf;
      for (int i = 0; i < m.n_others; ++i)
        if (m.others[i].avoid) dmin = std::min(dmin, m.plane_distance(m.others[i].now, x0));
      if (dmin < s.collision.safety_distance + s.deadlock.activation_range && e > s.deadlock.error_threshold) {
        const Eigen::Vector3d v = ref_now - zi;
        const Eigen::Vector3d shift = s.deadlock.shift * Eigen::Vector3d(v.y(), -v.x(), 0.0);
        m.w.colwise() -= shift;
      }
    }
    // A.9-A.10 with the Kronecker structure: H = 2 (lambda alpha^2 T^2 G (x) I3 + gamma I),
    // f = 2 lambda alpha P_U' Lambda_1 w.
    const double kc = 2.0 * lambda * alpha * alpha * T * T;
    m.H.noalias() = kc * m.G_kron;  // entry by entry kc G(a, b) on the blocks' diagonals, 0 elsewhere
    m.H.diagonal().array() += 2.0 * std::max(s.control_weight, 1e-8);
    for (int t = 0; t < hp; ++t) m.scratch3.col(t) = m.weight_mask(t) * m.w.col(t);
    m.hz.transpose_apply(m.scratch3, m.f, 2.0 * lambda * alpha, false);

    m.h_soft = false;
    m.build_rows_and_soft(in, x0);

    // Unconstrained optimum (A.12 when there is no soft term) by Cholesky. Without a soft term
    // H is a pure function of kc (G, T and gamma are constant): when kc is the one of the last
    // factorisation, which had no soft term either, H is bit for bit that matrix and its factor
    // is kept (hard-constraint runs and quadcopters far from everyone: most steps).
    if (!(m.llt_plain && !m.h_soft && kc == m.llt_kc)) {
      m.factor_ok = qp::dense::cholesky(m.H.data(), m.n, m.Lh.data(), m.n, m.n, m.Lh_inv.data());
      m.llt_plain = !m.h_soft && m.factor_ok;
      m.llt_kc = kc;
    }
    if (m.factor_ok && m.f.allFinite()) {
      m.Uunc = -m.f;
      qp::dense::forward(m.Lh.data(), m.n, m.Lh_inv.data(), m.n, m.Uunc.data());
      qp::dense::backward(m.Lh.data(), m.n, m.Lh_inv.data(), m.n, m.Uunc.data());
      if (s.fast_path) {
        m.hz.positions(x0, m.Uunc, m.X);
        bool in_bounds = true;
        for (int i = 0; i < m.n; ++i)
          in_bounds &= m.Uunc(i) >= m.lb(i) - 1e-12 && m.Uunc(i) <= m.ub(i) + 1e-12;
        if (in_bounds && !m.any_violated(m.Uunc) && m.Uunc.allFinite()) {
          m.U = m.Uunc;
          solved = true;
        } else {
          solved = m.solve_fast(iterations, status);
        }
      } else {
        // Reference path: every row, the plain QP, and if it has no solution the relaxed one.
        m.select_all();
        solved = m.solve_screened(false, false, iterations);
        if (!solved) {
          solved = m.solve_screened(true, false, iterations);
          if (solved) status = StepStatus::kRelaxed;
        }
      }
    }
  }
  if (!solved || !m.U.allFinite()) {
    // Fallback: the shifted previous plan at half speed, within the bounds.
    status = StepStatus::kFallback;
    m.U = (0.5 * m.Ulin).cwiseMax(m.lb).cwiseMin(m.ub);
    if (!m.U.allFinite()) m.U.setZero();
    m.rate_project(m.U);
    m.hz.positions(x0, m.U, m.X);
  }
  m.U = m.U.cwiseMax(m.lb).cwiseMin(m.ub);  // solver tolerance: stay inside the bounds exactly
  for (int k = 0; k < hu; ++k) m.plan_out[k] = m.U.segment<3>(3 * k);
  for (int t = 0; t < hp; ++t) m.predicted_out[t] = m.X.col(t);
  m.current.valid = true;
  m.current.stamp = in.time;
  m.current.U = m.U;
  m.out.command = m.plan_out[0];
  m.out.plan = m.plan_out;
  m.out.predicted = m.predicted_out;
  m.out.status = status;
  m.out.iterations = iterations;
  m.out.constraints = m.m_sel;
  m.emit(in.time, m.relaxed_active && status == StepStatus::kRelaxed, to_string(status));
  m.out.solve_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t_start).count();
  return m.out;
}

AgentMessage Controller::message(const StepInput& in) const {
  AgentMessage msg;
  msg.id = impl_->fm.id;
  msg.stamp = in.time;
  msg.position = in.position;
  msg.plan_stamp = impl_->current.valid ? impl_->current.stamp : in.time;
  msg.plan_length = impl_->s.architecture == Architecture::kDistributed ? impl_->hu : 0;
  for (int k = 0; k < msg.plan_length; ++k) msg.plan[k] = impl_->plan_out[k];
  return msg;
}

void Controller::set_qp_sink(QpSink* sink) { impl_->sink = sink; }
const ControllerSettings& Controller::settings() const { return impl_->s; }
const FormationData& Controller::formation() const { return impl_->fm; }

// Eq. 33: r_i(k+1) = r_i(k) + Tr sum_j a_ij (r_j(k) - r_i(k)), Euler at Tr, sampled every T.
std::vector<std::vector<Eigen::Vector3d>> predefined_references(const Eigen::MatrixXi& adjacency,
                                                                const std::vector<Eigen::Vector3d>& z0,
                                                                double period, double euler_step, int steps) {
  const int n = static_cast<int>(z0.size());
  if (adjacency.rows() != n || adjacency.cols() != n)
    throw std::invalid_argument("predefined_references: adjacency is " + std::to_string(adjacency.rows()) + " x " +
                                std::to_string(adjacency.cols()) + ", expected " + std::to_string(n) + " x " + std::to_string(n));
  if (!(period > 0.0) || !(euler_step > 0.0) || steps < 0)
    throw std::invalid_argument("predefined_references: period, euler_step must be > 0 and steps >= 0");
  const long sub = std::max(1L, std::lround(period / euler_step));
  const double h = period / sub;
  std::vector<std::vector<Eigen::Vector3d>> r(n, std::vector<Eigen::Vector3d>(steps + 1));
  std::vector<Eigen::Vector3d> cur = z0, next(n);
  for (int i = 0; i < n; ++i) r[i][0] = cur[i];
  for (int k = 1; k <= steps; ++k) {
    for (long e = 0; e < sub; ++e) {
      for (int i = 0; i < n; ++i) {
        Eigen::Vector3d u = Eigen::Vector3d::Zero();
        for (int j = 0; j < n; ++j)
          if (adjacency(i, j) != 0 && j != i) u += cur[j] - cur[i];  // Eq. 4
        next[i] = cur[i] + h * u;
      }
      cur.swap(next);
    }
    for (int i = 0; i < n; ++i) r[i][k] = cur[i];
  }
  return r;
}

}  // namespace fmpc
