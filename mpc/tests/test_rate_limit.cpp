// Input-rate (acceleration) limits (issue 5): a_min T <= u(k+s) - u(k+s-1) <= a_max T as rows on
// U, u(k-1) the command applied at the previous step (zero before the first plan).
// Oracles: brute-force active-set enumeration of the same QP on a tiny case; the reference path
// (fast_path = false) equal to the fast path; command differences of closed loops; the rows
// built here independently of the controller found in the QP it forms.
#include "harness.hpp"

#include <fmpc/mpc/controller.hpp>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

namespace fmpc {
namespace {

//! Captures the last QP.
struct Capture : QpSink {
  Eigen::MatrixXd H, A;
  Eigen::VectorXd f, lb, ub, b, x;
  std::string status;
  void on_qp(const QpView& v) override {
    H = v.H; f = v.f; lb = v.lb; ub = v.ub; A = v.A; b = v.b; x = v.x; status = v.status;
  }
};

//! Every rate row sign (u_s - u_{s-1})_a <= bound, u_{-1} = prev, for a symmetric limit a.
struct Rows {
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
};
Rows rate_rows(int hu, double aT, const Eigen::Vector3d& prev) {
  Rows r{Eigen::MatrixXd::Zero(6 * hu, 3 * hu), Eigen::VectorXd::Zero(6 * hu)};
  int row = 0;
  for (int k = 0; k < hu; ++k)
    for (int a = 0; a < 3; ++a)
      for (double sign : {1.0, -1.0}) {
        r.A(row, 3 * k + a) = sign;
        if (k > 0) r.A(row, 3 * (k - 1) + a) = -sign;
        r.b(row) = aT + (k == 0 ? sign * prev(a) : 0.0);
        ++row;
      }
  return r;
}

//! Minimiser of 1/2 x'Hx + f'x s.t. G x <= h by enumeration: rows come in groups of which at
//! most one member is active (the two signs of a rate row; a step row alone), every choice of
//! active rows is solved as an equality-constrained QP, and the feasible candidate of least
//! cost is the optimum (the optimum is one of the candidates, every feasible point costs more).
Eigen::VectorXd brute_force(const Eigen::MatrixXd& H, const Eigen::VectorXd& f, const Eigen::MatrixXd& G,
                            const Eigen::VectorXd& h, const std::vector<std::vector<int>>& groups, int& active_rate,
                            int& active_other, int rate_count) {
  const int n = static_cast<int>(H.rows());
  double best = INFINITY;
  Eigen::VectorXd best_x = Eigen::VectorXd::Constant(n, NAN);
  std::vector<int> choice(groups.size(), -1);
  std::vector<int> active;
  auto consider = [&]() {
    active.clear();
    for (size_t g = 0; g < groups.size(); ++g)
      if (choice[g] >= 0) active.push_back(groups[g][choice[g]]);
    const int q = static_cast<int>(active.size());
    if (q > n) return;
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + q, n + q);
    Eigen::VectorXd rhs(n + q);
    K.topLeftCorner(n, n) = H;
    rhs.head(n) = -f;
    for (int i = 0; i < q; ++i) {
      K.block(0, n + i, n, 1) = G.row(active[i]).transpose();
      K.block(n + i, 0, 1, n) = G.row(active[i]);
      rhs(n + i) = h(active[i]);
    }
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(K);
    if (lu.rank() < n + q) return;
    const Eigen::VectorXd x = lu.solve(rhs).head(n);
    if (((G * x - h).array() > 1e-10).any()) return;
    const double cost = 0.5 * x.dot(H * x) + f.dot(x);
    if (cost < best - 1e-13) {
      best = cost;
      best_x = x;
      active_rate = active_other = 0;
      for (int r : active) (r < rate_count ? active_rate : active_other) += 1;
    }
  };
  // Odometer over the groups' choices (-1 = none active).
  while (true) {
    consider();
    size_t g = 0;
    while (g < groups.size() && ++choice[g] >= static_cast<int>(groups[g].size())) choice[g++] = -1;
    if (g == groups.size()) break;
  }
  return best_x;
}

TEST(RateLimit, TinyQPEqualsBruteForceOnBothPaths) {
  // One quadcopter, Hp = 3, Hu = 2, a predefined reference 4 m away behind a column: the rate
  // rows (12) and the column's tangent-plane rows (3) are active at different steps. The QP the
  // reference path forms must hold exactly the rate rows built here (u(k-1) = last command), and
  // both paths' plans must equal the brute-force optimum of that QP to 1e-9.
  ControllerSettings s;
  s.prediction_horizon = 3;
  s.control_horizon = 2;
  s.velocity_min = Eigen::Vector3d::Constant(-100);  // no bound active: the enumeration covers rows only
  s.velocity_max = Eigen::Vector3d::Constant(100);
  s.connectivity.constraints = ConstraintMode::kNone;
  s.collision.constraints = ConstraintMode::kHard;
  s.deadlock.enabled = false;
  const double a_max = 4.0;
  s.acceleration_min = Eigen::Vector3d::Constant(-a_max);
  s.acceleration_max = Eigen::Vector3d::Constant(a_max);
  s.reference = ReferenceKind::kPredefined;
  FormationData fd;
  fd.id = 0;
  fd.predefined_reference.assign(100, Eigen::Vector3d(4, 0.1, 1.5));
  ControllerSettings sref = s;
  sref.fast_path = false;
  Controller fast(s, fd), ref(sref, fd);
  Capture qp;
  ref.set_qp_sink(&qp);
  const std::vector<Obstacle> obs{Obstacle::cylinder(Eigen::Vector2d(1.6, 0.0), 0.2)};
  StepInput in;
  in.position = Eigen::Vector3d(0, 0, 1);
  in.obstacles = obs;
  Eigen::Vector3d last = Eigen::Vector3d::Zero(), last_ref = Eigen::Vector3d::Zero();
  int steps_rate_active = 0, steps_other_active = 0, compared = 0, not_optimal = 0;
  double worst = 0.0;
  for (int k = 0; k < 40; ++k) {
    in.time = k * s.period;
    const StepOutput& of = fast.step(in);
    const Eigen::Vector3d uf = of.command;
    Eigen::VectorXd plan_fast(6);
    for (int j = 0; j < 2; ++j) plan_fast.segment<3>(3 * j) = of.plan[j];
    const StepStatus status_fast = of.status;
    const StepOutput& orf = ref.step(in);
    Eigen::VectorXd plan_ref(6);
    for (int j = 0; j < 2; ++j) plan_ref.segment<3>(3 * j) = orf.plan[j];
    const Eigen::Vector3d ur = orf.command;
    const bool both_optimal = status_fast == StepStatus::kOptimal && orf.status == StepStatus::kOptimal;
    not_optimal += !both_optimal;
    if (!both_optimal) {
      // A relaxed step's slack sets may differ between the paths by construction; the loop goes on
      // from the reference path's command on both.
      last = last_ref = ur;
      in.position += s.period * ur;
      continue;
    }
    // The rate rows built here are rows of the QP handed over (exactly), and nothing else but
    // the column's rows (one per predicted step).
    // (u(k-1) of the reference path's own last command: the two paths' commands agree to 1e-9, not bit for bit)
    const Rows mine = rate_rows(2, a_max * s.period, last_ref);
    // (and, robust, the column's safety cell: one row on the first input, issue 13)
    ASSERT_EQ(qp.A.rows(), 12 + 3 + 1) << "step " << k;
    std::vector<int> order;
    for (int r = 0; r < 12; ++r) {
      int found = -1;
      for (int q = 0; q < qp.A.rows(); ++q)
        if ((qp.A.row(q) - mine.A.row(r)).norm() < 1e-12 && std::abs(qp.b(q) - mine.b(r)) < 1e-12) found = q;
      ASSERT_GE(found, 0) << "rate row " << r << " missing at step " << k;
      order.push_back(found);
    }
    // G: my rate rows first, then the QP's other rows; groups {+,-} per rate row, then singles.
    const int rows = static_cast<int>(qp.A.rows());
    Eigen::MatrixXd G(rows, 6);
    Eigen::VectorXd h(rows);
    G.topRows(12) = mine.A;
    h.head(12) = mine.b;
    int row = 12;
    for (int q = 0; q < qp.A.rows(); ++q)
      if (std::find(order.begin(), order.end(), q) == order.end()) {
        G.row(row) = qp.A.row(q);
        h(row++) = qp.b(q);
      }
    std::vector<std::vector<int>> groups;
    for (int r = 0; r < 12; r += 2) groups.push_back({r, r + 1});
    for (int r = 12; r < rows; ++r) groups.push_back({r});
    int ar = 0, ao = 0;
    const Eigen::VectorXd oracle = brute_force(qp.H, qp.f, G, h, groups, ar, ao, 12);
    ASSERT_TRUE(oracle.allFinite()) << "step " << k;
    worst = std::max({worst, (plan_fast - oracle).cwiseAbs().maxCoeff(), (plan_ref - oracle).cwiseAbs().maxCoeff()});
    steps_rate_active += ar > 0;
    steps_other_active += ao > 0;
    ++compared;
    last = uf;
    last_ref = ur;
    in.position += s.period * uf;
  }
  std::printf("tiny QP: %d steps compared (%d not optimal), rate rows active in %d, column rows in %d, worst difference %.2e\n",
              compared, not_optimal, steps_rate_active, steps_other_active, worst);
  // With Hp = 3 the plan sees the column too late to brake within the rate limit: at the column
  // the safety cell (issue 13: x(k+1) stays D + margin off the column) and the rate rows conflict,
  // and the relaxed QP keeps the cell and gives up the rate limit (3 steps). Those are skipped.
  EXPECT_LE(not_optimal, 5);
  EXPECT_EQ(compared + not_optimal, 40);
  EXPECT_GE(compared, 35);
  EXPECT_LT(worst, 1e-9);
  EXPECT_GE(steps_rate_active, 5);
  EXPECT_GE(steps_other_active, 3);
}

//! Commands of a lockstep run, from the positions: u(k) = (x(k+1) - x(k)) / T.
struct RateRun {
  double worst_excess = -INFINITY;  //!< max over agents, steps, axes of |u(k) - u(k-1)| - a_max T
  double largest_change = 0.0;
  double worst_fast_vs_ref = 0.0;
  int relaxed = 0, fallback = 0;
  bool reached = false;
  double formation_error = 0.0;
  double min_distance = 0.0;
};

RateRun run_pair(ControllerSettings s, double a_max, bool check_reference) {
  s.acceleration_min = Eigen::Vector3d::Constant(-a_max);
  s.acceleration_max = Eigen::Vector3d::Constant(a_max);
  testing::Scenario fast = testing::diagonal_cross(s, 0.01, 5);
  fast.obstacles = {Obstacle::cylinder(Eigen::Vector2d(1.0, 1.6), 0.1)};
  fast.steps = 100;
  testing::Scenario plain = fast;
  plain.settings.fast_path = false;
  testing::Loop a(fast), b(plain);
  // Inside each optimal plan: every later difference within the bound too.
  struct PlanCheck : QpSink {
    double aT = 0, worst = -INFINITY;
    void on_qp(const QpView& v) override {
      if (std::string(v.status) != "optimal") return;
      for (int k = 1; 3 * k + 2 < 30 && 3 * k + 2 < v.x.size(); ++k)
        for (int ax = 0; ax < 3; ++ax) worst = std::max(worst, std::abs(v.x(3 * k + ax) - v.x(3 * (k - 1) + ax)) - aT);
    }
  } plan_check;
  plan_check.aT = a_max * s.period;
  b.controller(0).set_qp_sink(&plan_check);
  testing::Outcome oa, ob;
  RateRun r;
  const int n = static_cast<int>(fast.starts.size());
  std::vector<Eigen::Vector3d> prev_x = a.positions(), prev_u(n, Eigen::Vector3d::Zero());
  for (int k = 0; k < fast.steps; ++k) {
    a.step(k, oa);
    if (check_reference) b.step(k, ob);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d u = (a.positions()[i] - prev_x[i]) / s.period;
      const Eigen::Vector3d du = (u - prev_u[i]).cwiseAbs();
      r.worst_excess = std::max(r.worst_excess, du.maxCoeff() - a_max * s.period);
      r.largest_change = std::max(r.largest_change, du.maxCoeff());
      prev_u[i] = u;
      prev_x[i] = a.positions()[i];
      if (check_reference) r.worst_fast_vs_ref = std::max(r.worst_fast_vs_ref, (a.positions()[i] - b.positions()[i]).norm());
    }
  }
  a.finish(oa);
  r.relaxed = oa.relaxed + ob.relaxed;
  r.fallback = oa.fallback + ob.fallback;
  r.reached = oa.reached();
  r.formation_error = oa.final_formation_error;
  r.min_distance = oa.min_distance;
  if (check_reference) r.worst_excess = std::max(r.worst_excess, plan_check.worst);
  return r;
}

TEST(RateLimit, FastPathEqualsReferenceAndCommandDifferencesAreBounded) {
  // The four-quadcopter cross around a column (connectivity, workspace, both formulations): with
  // a rate limit the fast path equals the reference path to 1e-9 at every step, every step is
  // optimal, and every command difference (from the positions, the first against u(-1) = 0) and
  // every difference inside the reference path's plans stays within a_max T (1e-9 for the
  // position-derived ones, which carry rounding of order 1e-15 / T).
  for (auto form : {Formulation::kRobust, Formulation::kPaper}) {
    ControllerSettings s;
    s.apply_formulation_defaults(form);
    s.connectivity.max_distance = form == Formulation::kRobust ? 3.2 : 4.5;
    s.workspace.enabled = true;
    s.workspace.min = Eigen::Vector3d(-0.3, -0.3, 0.0);
    s.workspace.max = Eigen::Vector3d(2.3, 2.3, 3.0);
    const double a_max = 4.0;
    const RateRun r = run_pair(s, a_max, true);
    std::printf("%s: worst |du| - a T = %.2e (a T = %.2f), largest change %.3f, fast vs reference %.2e, min distance %.3f, formation error %.3f, relaxed %d, fallback %d\n",
                to_string(form), r.worst_excess, a_max * s.period, r.largest_change, r.worst_fast_vs_ref, r.min_distance,
                r.formation_error, r.relaxed, r.fallback);
    EXPECT_LT(r.worst_fast_vs_ref, 1e-9) << to_string(form);
    EXPECT_LT(r.worst_excess, 1e-9) << to_string(form);
    EXPECT_GT(r.largest_change, a_max * s.period - 1e-6) << "the limit must be active: " << to_string(form);
    EXPECT_EQ(r.relaxed, 0) << to_string(form);
    EXPECT_EQ(r.fallback, 0) << to_string(form);
    // Without the limit the same run changes its command by more than a_max T (the rows bite).
    ControllerSettings off = s;
    const RateRun free = run_pair(off, INFINITY, false);
    std::printf("%s without the limit: largest change %.3f, min distance %.3f, formation error %.3f\n", to_string(form),
                free.largest_change, free.min_distance, free.formation_error);
    EXPECT_GT(free.largest_change, 2.0 * a_max * s.period) << to_string(form);
  }
}

TEST(RateLimit, AnInfeasibleCombinationRelaxesAndTheFallbackIsRateLimited) {
  // Starting inside D of another quadcopter and a column, moving at 3 m/s, with a tight rate
  // limit: the hard rows cannot all hold; the step is relaxed, finite, within the box, and never
  // throws. A non-finite position then gives the fallback, also within the rate band around
  // the last command.
  ControllerSettings s;
  s.acceleration_min = Eigen::Vector3d::Constant(-1.0);
  s.acceleration_max = Eigen::Vector3d::Constant(1.0);
  FormationData f;
  f.id = 0;
  f.neighbours.push_back({1, Eigen::Vector3d(-1, 0, 0)});
  Controller c(s, f);
  AgentMessage m;
  m.id = 1;
  m.position = Eigen::Vector3d(0.6, 0, 1);
  std::vector<AgentMessage> msgs{m};
  std::vector<Obstacle> obs{Obstacle::cylinder(Eigen::Vector2d(0, 0.3), 0.1)};
  StepInput in;
  in.position = Eigen::Vector3d(0, 0, 1);
  in.messages = msgs;
  in.obstacles = obs;
  Eigen::Vector3d last = Eigen::Vector3d::Zero();
  int not_optimal = 0;
  for (int k = 0; k < 30; ++k) {
    in.time = k * s.period;
    m.stamp = in.time;
    m.position.x() -= 0.1;  // the other closes in at 1 m/s
    msgs[0] = m;
    const StepOutput& out = c.step(in);
    ASSERT_TRUE(out.command.allFinite()) << "step " << k;
    for (const auto& p : out.plan) ASSERT_TRUE(p.allFinite());
    EXPECT_TRUE((out.command.array() <= s.velocity_max.array() + 1e-12).all());
    EXPECT_TRUE((out.command.array() >= s.velocity_min.array() - 1e-12).all());
    if (out.status == StepStatus::kOptimal) {
      EXPECT_LE((out.command - last).cwiseAbs().maxCoeff(), 0.1 + 1e-9) << "step " << k;
    }
    not_optimal += out.status != StepStatus::kOptimal;
    last = out.command;
    in.position += s.period * out.command;
  }
  EXPECT_GT(not_optimal, 0) << "the run must exercise the relaxation";
  in.time += s.period;
  in.position = Eigen::Vector3d(NAN, 0, 1);
  const StepOutput& out = c.step(in);
  EXPECT_EQ(out.status, StepStatus::kFallback);
  EXPECT_LE((out.command - last).cwiseAbs().maxCoeff(), 0.1 + 1e-12);
  for (size_t k = 1; k < out.plan.size(); ++k)
    EXPECT_LE((out.plan[k] - out.plan[k - 1]).cwiseAbs().maxCoeff(), 0.1 + 1e-12);
}

TEST(RateLimit, BadLimitsNameTheFieldAndValue) {
  auto expect_bad = [](auto mutate, const std::string& field) {
    ControllerSettings s;
    mutate(s);
    FormationData f;
    f.id = 0;
    try {
      Controller c(s, f);
      ADD_FAILURE() << "accepted bad " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  expect_bad([](ControllerSettings& s) { s.acceleration_max.x() = 0.0; }, "controller.acceleration_limit: 0");
  expect_bad([](ControllerSettings& s) { s.acceleration_max.y() = NAN; }, "controller.acceleration_limit: nan");
  expect_bad([](ControllerSettings& s) { s.acceleration_min.z() = 2.0; }, "controller.acceleration_limit: 2");
  expect_bad([](ControllerSettings& s) { s.acceleration_min.z() = NAN; }, "controller.acceleration_limit: nan");
  ControllerSettings ok;
  EXPECT_FALSE(ok.rate_limited());
  ok.acceleration_max.x() = 2.0;
  EXPECT_TRUE(ok.rate_limited());
  FormationData f;
  f.id = 0;
  EXPECT_NO_THROW(Controller(ok, f));
}

}  // namespace
}  // namespace fmpc
