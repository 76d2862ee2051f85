// The controller against Appendix A's closed forms, its validation, and its step contract.
#include "harness.hpp"

#include <cstdio>
#include <fmpc/mpc/controller.hpp>
#include <fmpc/mpc/terms.hpp>
#include <fmpc/mpc/workload.hpp>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace fmpc {
namespace {

constexpr unsigned kSeed = 777;

ControllerSettings unconstrained() {
  ControllerSettings s;
  s.collision.constraints = ConstraintMode::kNone;
  s.connectivity.constraints = ConstraintMode::kNone;
  s.deadlock.enabled = false;
  s.velocity_min = Eigen::Vector3d::Constant(-100);
  s.velocity_max = Eigen::Vector3d::Constant(100);
  return s;
}

//! Captures the last QP.
struct Capture : QpSink {
  Eigen::MatrixXd H, A;
  Eigen::VectorXd f, lb, ub, b, x;
  std::string status;
  int count = 0;
  void on_qp(const QpView& v) override {
    H = v.H; f = v.f; lb = v.lb; ub = v.ub; A = v.A; b = v.b; x = v.x; status = v.status;
    ++count;
  }
};

// A.12 computed literally with dense matrices: U* = -Psi (P_X z - Q).
Eigen::VectorXd a12(const ControllerSettings& s, const Eigen::Vector3d& zi, const std::vector<Eigen::VectorXd>& Zj,
                    double lambda) {
  const terms::Horizon h(s.prediction_horizon, s.control_horizon, s.period, s.plans_end_at_rest());
  const int hp = h.hp, n = 3 * h.hu;
  const int N = static_cast<int>(Zj.size());
  const Eigen::MatrixXd PU = terms::dense_pu(h);
  const Eigen::MatrixXd PX = Eigen::MatrixXd::Identity(3, 3).replicate(hp, 1);
  const Eigen::MatrixXd S = PU / (N + 1);  // Eq. 17
  Eigen::VectorXd Q = PX * zi / (N + 1);
  for (const auto& z : Zj) Q += z / (N + 1);
  Eigen::VectorXd lam(3 * hp);
  for (int r = 0; r < 3 * hp; ++r) lam(r) = (r / 3 + 1 >= s.first_penalized_step) ? lambda : 0.0;
  const Eigen::MatrixXd L = lam.asDiagonal();
  const Eigen::MatrixXd G = s.control_weight * Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd P = PU - S;
  const Eigen::MatrixXd Psi = (P.transpose() * L * P + G).ldlt().solve(P.transpose() * L);
  return -Psi * (PX * zi - Q);
}

TEST(Controller, UnconstrainedOptimumEqualsA12) {
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int hw : {1, 4}) {
    for (auto pred : {NeighbourPrediction::kFirstInput, NeighbourPrediction::kPlan}) {
      ControllerSettings s = unconstrained();
      s.first_penalized_step = hw;
      s.neighbour_prediction = pred;
      s.consensus_weight = {7.0, 7.0, 0.0};
      s.control_weight = 0.8;
      FormationData f;
      f.id = 0;
      f.displacement = Eigen::Vector3d(0.5, -0.2, 0.1);
      std::vector<AgentMessage> msgs;
      std::vector<Eigen::VectorXd> Zj;
      const terms::Horizon h(s.prediction_horizon, s.control_horizon, s.period, s.plans_end_at_rest());
      const Eigen::MatrixXd PU = terms::dense_pu(h);
      for (int j = 1; j <= 3; ++j) {
        FormationData::Neighbour nb{j, Eigen::Vector3d(u(rng), u(rng), u(rng))};
        f.neighbours.push_back(nb);
        AgentMessage m;
        m.id = j;
        m.stamp = 1.0;
        m.position = Eigen::Vector3d(3 * u(rng), 3 * u(rng), u(rng));
        m.plan_stamp = 0.9;  // one step old: shifted by one
        m.plan_length = s.control_horizon;
        for (int k = 0; k < m.plan_length; ++k) m.plan[k] = Eigen::Vector3d(u(rng), u(rng), u(rng));
        msgs.push_back(m);
        // Eq. 13 (first input held over Hp: the held P_U) or the plan shifted by one, ending at
        // rest in the robust formulation (its own P_U), through P_U literally.
        Eigen::VectorXd Uj(3 * s.control_horizon);
        for (int k = 0; k < s.control_horizon; ++k)
          Uj.segment<3>(3 * k) = pred == NeighbourPrediction::kFirstInput ? m.plan[0]
                                 : k + 1 < m.plan_length                  ? m.plan[k + 1]
                                 : h.rest                                 ? Eigen::Vector3d::Zero()
                                                                          : m.plan[m.plan_length - 1];
        const Eigen::MatrixXd PUj = terms::dense_pu(
            terms::Horizon(s.prediction_horizon, s.control_horizon, s.period, pred == NeighbourPrediction::kPlan && h.rest));
        Eigen::VectorXd Z = PUj * Uj;
        for (int t = 0; t < h.hp; ++t) Z.segment<3>(3 * t) += m.position - nb.displacement;
        Zj.push_back(Z);
      }
      Controller c(s, f);
      Capture cap;
      c.set_qp_sink(&cap);
      StepInput in;
      in.time = 1.0;
      in.position = Eigen::Vector3d(0.2, 0.4, 1.0);
      in.messages = msgs;
      const StepOutput& out = c.step(in);
      ASSERT_EQ(out.status, StepStatus::kOptimal);
      const Eigen::VectorXd expected = a12(s, in.position - f.displacement, Zj, 7.0);
      Eigen::VectorXd got(3 * s.control_horizon);
      for (int k = 0; k < s.control_horizon; ++k) got.segment<3>(3 * k) = out.plan[k];
      EXPECT_LT((got - expected).norm(), 1e-9 * (1 + expected.norm())) << "Hw " << hw;
      // The QP handed out is A.9-A.10: its unconstrained solution is the same.
      ASSERT_EQ(cap.count, 1);
      const Eigen::VectorXd from_qp = cap.H.ldlt().solve(-cap.f);
      EXPECT_LT((from_qp - expected).norm(), 1e-9 * (1 + expected.norm()));
      // Predicted positions follow Eq. A.3 from the command.
      EXPECT_LT((out.predicted[0] - (in.position + s.period * out.command)).norm(), 1e-12);
    }
  }
}

TEST(Controller, PredefinedReferenceIsA6A7) {
  ControllerSettings s = unconstrained();
  s.reference = ReferenceKind::kPredefined;
  FormationData f;
  f.id = 0;
  f.displacement = Eigen::Vector3d(1, 0, 0);
  for (int k = 0; k < 100; ++k) f.predefined_reference.push_back(Eigen::Vector3d(0.01 * k, -0.02 * k, 0.5));
  Controller c(s, f);
  StepInput in;
  in.time = 0.3;  // step 3
  in.position = Eigen::Vector3d(2, 1, 0);
  const StepOutput& out = c.step(in);
  const terms::Horizon h(s.prediction_horizon, s.control_horizon, s.period, s.plans_end_at_rest());
  const Eigen::MatrixXd PU = terms::dense_pu(h);
  Eigen::VectorXd R(3 * h.hp), PXz(3 * h.hp);
  for (int t = 0; t < h.hp; ++t) {
    R.segment<3>(3 * t) = f.predefined_reference[3 + t + 1];
    PXz.segment<3>(3 * t) = in.position - f.displacement;
  }
  const double lambda = s.consensus_weight.max, gamma = s.control_weight;
  const Eigen::MatrixXd Hd = 2 * (lambda * PU.transpose() * PU + gamma * Eigen::MatrixXd::Identity(PU.cols(), PU.cols()));
  const Eigen::VectorXd fd = 2 * lambda * PU.transpose() * (PXz - R);
  const Eigen::VectorXd expected = Hd.ldlt().solve(-fd);
  for (int k = 0; k < h.hu; ++k) EXPECT_LT((out.plan[k] - expected.segment<3>(3 * k)).norm(), 1e-9);
}

TEST(Controller, Eq33PredefinedReferencesAreEulerConsensus) {
  Eigen::MatrixXi A(3, 3);
  A << 0, 1, 0, 1, 0, 1, 0, 1, 0;
  std::vector<Eigen::Vector3d> z0 = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(3, 0, 0), Eigen::Vector3d(0, 6, 0)};
  const auto r = predefined_references(A, z0, 0.1, 0.01, 200);
  // One Euler step by hand: r_0(0.01) = r_0 + 0.01 (r_1 - r_0).
  const auto r1 = predefined_references(A, z0, 0.01, 0.01, 1);
  EXPECT_LT((r1[0][1] - Eigen::Vector3d(0.03, 0, 0)).norm(), 1e-15);
  // Undirected graph: the average is kept and reached.
  const Eigen::Vector3d avg = (z0[0] + z0[1] + z0[2]) / 3;
  for (int i = 0; i < 3; ++i) EXPECT_LT((r[i][200] - avg).norm(), 1e-3);
  EXPECT_THROW(predefined_references(Eigen::MatrixXi::Zero(2, 2), z0, 0.1, 0.01, 5), std::invalid_argument);
}

TEST(Controller, AdaptiveLambdaEq34) {
  // With lambda(e) the unconstrained optimum equals A.12 evaluated at lambda(e_i).
  ControllerSettings s = unconstrained();
  s.consensus_weight = {2.0, 20.0, 3.0};
  FormationData f;
  f.id = 0;
  f.neighbours.push_back({1, Eigen::Vector3d::Zero()});
  Controller c(s, f);
  AgentMessage m;
  m.id = 1;
  m.stamp = 0.0;
  m.position = Eigen::Vector3d(2.0, 0, 0);
  StepInput in;
  in.position = Eigen::Vector3d::Zero();
  std::vector<AgentMessage> msgs{m};
  in.messages = msgs;
  const StepOutput& out = c.step(in);
  const double e = 1.0;  // |z_i - (z_i + z_j)/2|
  const double lambda = 20.0 - (20.0 - 2.0) / 3.0 * e;
  const terms::Horizon h(s.prediction_horizon, s.control_horizon, s.period);
  std::vector<Eigen::VectorXd> Zj{Eigen::VectorXd(Eigen::Vector3d(2, 0, 0).replicate(h.hp, 1))};
  const Eigen::VectorXd expected = a12(s, Eigen::Vector3d::Zero(), Zj, lambda);
  EXPECT_LT((out.plan[0] - expected.head<3>()).norm(), 1e-9);
}

TEST(Controller, ConsensusConvergesToTheAverageOnARegularGraph) {
  for (auto arch : {Architecture::kDistributed, Architecture::kDecentralized}) {
    testing::Scenario sc;
    sc.settings = unconstrained();
    sc.settings.architecture = arch;
    sc.settings.neighbour_prediction = NeighbourPrediction::kFirstInput;
    const int n = 5;
    sc.adjacency = Eigen::MatrixXi::Zero(n, n);
    for (int i = 0; i < n; ++i) {
      sc.adjacency(i, (i + 1) % n) = sc.adjacency((i + 1) % n, i) = 1;  // ring: undirected, 2-regular
      sc.starts.push_back(Eigen::Vector3d(std::cos(i), 3 * std::sin(2 * i), i));
      sc.goals.push_back(Eigen::Vector3d::Zero());  // d = 0: positions themselves reach consensus
    }
    sc.steps = 400;
    testing::Loop loop(sc);
    const testing::Outcome o = loop.run();
    Eigen::Vector3d avg = Eigen::Vector3d::Zero();
    for (const auto& x : sc.starts) avg += x / n;
    for (const auto& x : loop.positions()) EXPECT_LT((x - avg).norm(), 1e-3) << to_string(arch);
    EXPECT_TRUE(o.finite);
  }
}

TEST(Controller, SecondPassAtTheSameTimeUsesTheStampedPlans) {
  // Stepping twice at the same time with the same input gives the same answer (state keyed by
  // stamp, not by call count), and a later step shifts the plan of the earlier time.
  ControllerSettings s;
  FormationData f;
  f.id = 0;
  f.neighbours.push_back({1, Eigen::Vector3d(1, 0, 0)});
  Controller a(s, f), b(s, f);
  AgentMessage m;
  m.id = 1;
  m.position = Eigen::Vector3d(3, 1, 1);
  std::vector<AgentMessage> msgs{m};
  StepInput in;
  in.position = Eigen::Vector3d(0, 0, 1);
  in.messages = msgs;
  for (int k = 0; k < 5; ++k) {
    in.time = k * s.period;
    msgs[0].stamp = in.time;
    const Eigen::Vector3d first = a.step(in).command;
    const Eigen::Vector3d again = a.step(in).command;
    const Eigen::Vector3d single = b.step(in).command;
    EXPECT_LT((first - again).norm(), 1e-12);
    EXPECT_LT((first - single).norm(), 1e-12);
    in.position += s.period * first;
  }
  const AgentMessage out = a.message(in);
  EXPECT_EQ(out.plan_length, s.control_horizon);
  EXPECT_DOUBLE_EQ(out.plan_stamp, in.time);
}

TEST(Controller, StartingInsideTheSafetyDistanceRelaxesAndStaysFinite) {
  ControllerSettings s;
  FormationData f;
  f.id = 0;
  f.neighbours.push_back({1, Eigen::Vector3d(-1, 0, 0)});
  Controller c(s, f);
  AgentMessage m;
  m.id = 1;
  m.position = Eigen::Vector3d(0.1, 0, 1);  // 0.1 m away, D = 0.5
  std::vector<AgentMessage> msgs{m};
  std::vector<Obstacle> obs{Obstacle::cylinder(Eigen::Vector2d(0, 0.2), 0.1)};  // also inside
  StepInput in;
  in.position = Eigen::Vector3d(0, 0, 1);
  in.messages = msgs;
  in.obstacles = obs;
  const StepOutput& out = c.step(in);
  EXPECT_NE(out.status, StepStatus::kOptimal);
  EXPECT_TRUE(out.command.allFinite());
  EXPECT_TRUE((out.command.array() <= s.velocity_max.array() + 1e-12).all());
  EXPECT_TRUE((out.command.array() >= s.velocity_min.array() - 1e-12).all());
}

TEST(Controller, NearestObstaclesFirstWhenBeyondCapacity) {
  // Capacity 1: the near column must be the one avoided, whatever the order of the list.
  ControllerSettings s;
  s.max_obstacles = 1;
  s.deadlock.enabled = false;
  FormationData f;
  f.id = 0;
  f.predefined_reference.assign(200, Eigen::Vector3d(4, 0, 1));
  s.reference = ReferenceKind::kPredefined;
  Controller c(s, f);
  std::vector<Obstacle> obs{Obstacle::cylinder(Eigen::Vector2d(50, 50), 0.1), Obstacle::cylinder(Eigen::Vector2d(2, 0.05), 0.2)};
  StepInput in;
  in.position = Eigen::Vector3d(0, 0, 1);
  in.obstacles = obs;
  double min_clear = 1e9;
  for (int k = 0; k < 80; ++k) {
    in.time = k * s.period;
    const StepOutput& out = c.step(in);
    in.position += s.period * out.command;
    min_clear = std::min(min_clear, clearance(obs[1], in.position, true));
  }
  EXPECT_GE(min_clear, s.collision.safety_distance);
  EXPECT_GT(in.position.x(), 3.0);  // got past it
}

TEST(Controller, GarbageInputGivesAFiniteFallbackNeverThrows) {
  ControllerSettings s;
  FormationData f;
  f.id = 0;
  f.neighbours.push_back({1, Eigen::Vector3d::Zero()});
  Controller c(s, f);
  AgentMessage m;
  m.id = 1;
  m.position = Eigen::Vector3d(NAN, 0, 0);
  std::vector<AgentMessage> msgs{m};
  StepInput in;
  in.position = Eigen::Vector3d(0, 0, 1);
  in.messages = msgs;
  EXPECT_TRUE(c.step(in).command.allFinite());  // the NaN neighbour is ignored
  in.position = Eigen::Vector3d(NAN, 1, 1);
  const StepOutput& out = c.step(in);
  EXPECT_EQ(out.status, StepStatus::kFallback);
  EXPECT_TRUE(out.command.allFinite());
  for (const auto& p : out.plan) EXPECT_TRUE(p.allFinite());
}

//! Two identical closed loops, `fast` as given and a copy with fast_path = false (every row to
//! a cold solver every step); `sink` watches quadcopter 0 of the fast loop. Returns the largest
//! position difference over the run.
struct FastPlainRun {
  double worst = 0.0;
  testing::Outcome fast, plain;
};
FastPlainRun run_fast_and_plain(const testing::Scenario& fast, QpSink& sink) {
  testing::Scenario plain = fast;
  plain.settings.fast_path = false;
  testing::Loop a(fast), b(plain);
  a.controller(0).set_qp_sink(&sink);
  FastPlainRun r;
  for (int k = 0; k < fast.steps; ++k) {
    a.step(k, r.fast);
    b.step(k, r.plain);
    double step_worst = 0.0;
    for (size_t i = 0; i < a.positions().size(); ++i)
      step_worst = std::max(step_worst, (a.positions()[i] - b.positions()[i]).norm());
    if (std::getenv("FMPC_TRACE_FAST_PLAIN")) std::printf("step %d: %.3e\n", k, step_worst);
    r.worst = std::max(r.worst, step_worst);
  }
  return r;
}

TEST(Controller, FastPathEqualsThePlainPathOnTheSameQPs) {
  // Two identical closed loops, one with the fast path (solver skipped when the unconstrained
  // optimum is feasible, screened rows) and one handing every row to the solver every step: the
  // solutions agree to 1e-9 at every step, on runs where constraints are active.
  for (auto form : {Formulation::kRobust, Formulation::kPaper}) {
    for (auto arch : {Architecture::kDistributed, Architecture::kDecentralized}) {
      ControllerSettings s;
      s.apply_formulation_defaults(form);
      s.architecture = arch;
      // The paper's linearised Eq. 29 conflicts with Eq. 25 at E = 3.2 here (relaxed steps, whose
      // slack sets differ between the paths by construction); E = 4.5 keeps its QPs feasible.
      s.connectivity.max_distance = form == Formulation::kRobust ? 3.2 : 4.5;
      s.workspace.enabled = true;
      s.workspace.min = Eigen::Vector3d(-0.3, -0.3, 0.0);
      s.workspace.max = Eigen::Vector3d(2.3, 2.3, 3.0);
      testing::Scenario fast = testing::diagonal_cross(s, 0.01, 5);
      // A column on the way; the robust formulation (plans at rest, safety cells) is nearly
      // unconstrained around one (5 steps of quadcopter 0 with rows), so it gets a second.
      fast.obstacles = {Obstacle::cylinder(Eigen::Vector2d(1.0, 1.6), 0.1)};
      if (form == Formulation::kRobust) fast.obstacles.push_back(Obstacle::cylinder(Eigen::Vector2d(1.0, 0.4), 0.1));
      fast.steps = 100;
      struct Count : QpSink {
        int with_rows = 0;
        void on_qp(const QpView& v) override { with_rows += v.A.rows() > 0; }
      } count;
      const FastPlainRun r = run_fast_and_plain(fast, count);
      EXPECT_LT(r.worst, 1e-9) << to_string(form) << " " << to_string(arch);
      std::printf("%s %s: %d constrained steps of quadcopter 0, worst difference %.2e\n", to_string(form), to_string(arch),
                  count.with_rows, r.worst);
      EXPECT_GT(count.with_rows, 5) << "the run must exercise constrained steps";
      EXPECT_EQ(r.fast.relaxed, 0);
      EXPECT_EQ(r.plain.relaxed, 0);
    }
  }
}

TEST(Controller, FastPathEqualsThePlainPathInAHardConstraintDeadlock) {
  // Robust formulation, hard rows only, four quadcopters crossing the diagonals: they stall
  // around the centre with many rows active step after step, and the fast path tries the
  // previous step's (large) plain active set first (kPlainGuessMin). Same positions as the plain
  // path, which hands every row to a cold solver, to 1e-9 at every step.
  for (auto arch : {Architecture::kDistributed, Architecture::kDecentralized}) {
    ControllerSettings s;
    s.apply_formulation_defaults(Formulation::kRobust);
    s.architecture = arch;
    s.collision.constraints = ConstraintMode::kHard;
    s.connectivity.constraints = ConstraintMode::kHard;
    testing::Scenario fast = testing::diagonal_cross(s, 0.01, 7);
    fast.steps = 150;
    struct Count : QpSink {
      int large = 0;
      void on_qp(const QpView& v) override { large += v.A.rows() >= 8; }
    } count;
    const double worst = run_fast_and_plain(fast, count).worst;
    std::printf("%s: %d steps of quadcopter 0 with >= 8 rows handed over, worst difference %.2e\n",
                to_string(arch), count.large, worst);
    EXPECT_LT(worst, 1e-9) << to_string(arch);
    EXPECT_GT(count.large, 20) << "the run must exercise steps with many rows (seed 7)";
  }
}

TEST(Controller, FastPathEqualsThePlainPathInADeadlockOfEmptyCells) {
  // Twelve quadcopters swapping antipodes on a circle of radius 2 m, robust, distributed, hard
  // rows only: they jam around the centre, where the rows of some predicted step have no common
  // point in the reachable box (the buffered Voronoi planes of several others' plans), so the
  // plain QP has no solution while no single row, and no multiplier aggregate of the relaxed QP,
  // proves it. The fast path then proves it by the cell of one predicted step (certify_by_cells:
  // 13 times in this run, counted when the test was written) instead of running the plain QP to
  // its failure. Same positions as the plain path (every row, plain QP first, then the relaxed
  // QP) to 1e-9 at every step, with many relaxed steps. (Table 1's eight quadcopters,
  // decentralized, used to jam so before issue 13; the safety cells keep every pair D + margin
  // apart now, and those cells are no longer empty.)
  ControllerSettings s;
  s.apply_formulation_defaults(Formulation::kRobust);
  s.architecture = Architecture::kDistributed;
  s.collision.constraints = ConstraintMode::kHard;
  s.connectivity.constraints = ConstraintMode::kNone;
  s.velocity_min = Eigen::Vector3d::Constant(-3.0);
  s.velocity_max = Eigen::Vector3d::Constant(3.0);
  testing::Scenario fast;
  fast.settings = s;
  const double kPi = 3.141592653589793;
  for (int i = 0; i < 12; ++i) {
    const double a = kPi / 6 * i;
    fast.starts.emplace_back(1.0 + 2.0 * std::cos(a), 1.0 + 2.0 * std::sin(a), 1.0);
  }
  for (int i = 0; i < 12; ++i) fast.goals.push_back(fast.starts[(i + 6) % 12]);
  fast.noise = 0.01;
  fast.seed = 3;
  fast.steps = 120;
  struct None : QpSink {
    void on_qp(const QpView&) override {}
  } none;
  // The same QPs: every controller of the fast loop is shadowed by a plain one stepped on the
  // very same input (the closed loops themselves, run apart, agree to 1e-10 except in a chaotic
  // stretch of the jam, where rounding-level differences double at every step for seven steps
  // to 2e-9 before the jam dissolves and they shrink again).
  testing::Loop loop(fast);
  ControllerSettings plain_settings = s;
  plain_settings.fast_path = false;
  std::vector<Controller> plain;
  for (int i = 0; i < 12; ++i) plain.emplace_back(plain_settings, loop.controller(i).formation());
  double worst = 0.0;
  int relaxed_fast = 0, relaxed_plain = 0, status_differs = 0;
  loop.observer = [&](int i, const StepInput& in, const StepOutput& o) {
    const StepOutput& p = plain[i].step(in);
    relaxed_fast += o.status == StepStatus::kRelaxed;
    relaxed_plain += p.status == StepStatus::kRelaxed;
    status_differs += o.status != p.status;
    for (size_t k = 0; k < o.plan.size(); ++k)
      worst = std::max(worst, (o.plan[k] - p.plan[k]).norm() / (1.0 + p.plan[k].norm()));
  };
  testing::Outcome out;
  for (int k = 0; k < fast.steps; ++k) loop.step(k, out);
  std::printf("relaxed steps: fast %d, plain %d, statuses differ %d; worst plan difference %.2e (relative)\n", relaxed_fast,
              relaxed_plain, status_differs, worst);
  EXPECT_LT(worst, 1e-9);
  EXPECT_EQ(status_differs, 0);
  EXPECT_GT(relaxed_fast, 50) << "the run must exercise relaxed steps in the jam (seed 3)";
  (void)none;
}

TEST(Controller, FastPathEqualsThePlainPathOnTheRelaxedBenchmarkSteps) {
  // The recorded benchmark workload (fmpc bench step): in the paper formulation many steps are
  // relaxed (Eq. 25 and Eq. 29 rows conflict: 18 of 120 at Hp 15, most at Hp 25). The same inputs go through a
  // fast-path controller (infeasibility certificate, one relaxed QP with every slack, our factor
  // handed to the solver, warm start from remembered active sets checked as a whole, relaxed QP
  // first after a relaxed step with the exact-penalty and Farkas shortcuts; at Hp = 25 no row is
  // infeasible alone, so the shortcuts decide) and a plain one (every row, plain QP first,
  // Cholesky by the solver, cold): same plan, same status at every step.
  for (auto form : {Formulation::kPaper, Formulation::kRobust}) {
    for (int hp : {5, 15, 25}) {
      const workload::Workload w = workload::record(workload::benchmark_settings(form, hp), 120);
      ControllerSettings plain_settings = w.settings;
      plain_settings.fast_path = false;
      Controller fast(w.settings, w.formation), plain(plain_settings, w.formation);
      int relaxed = 0, solver_steps = 0;
      double worst = 0.0;
      for (size_t step = 0; step < w.steps.size(); ++step) {
        const StepInput in = w.input(step);
        const StepOutput& a = fast.step(in);
        const StepOutput& b = plain.step(in);
        ASSERT_EQ(a.status, b.status) << to_string(form) << " Hp " << hp << " t " << in.time;
        for (int k = 0; k < w.settings.control_horizon; ++k)
          worst = std::max(worst, (a.plan[k] - b.plan[k]).norm() / (1.0 + b.plan[k].norm()));
        relaxed += a.status == StepStatus::kRelaxed;
        solver_steps += a.iterations > 0;
      }
      // 1e-9 relative to the input's size (issue 4), the same bound for every case. The paper
      // formulation at Hp 25 is the tight one: every step a relaxed QP with ~35 of 38 variables
      // fixed by active constraints, among them Eq. 25/29 rows whose gradients nearly vanish;
      // two exact paths there measured 0.9e-9 to 1.3e-9 m/s apart on inputs of 3-5 m/s (the
      // plain path's solver at tolerance 1e-11 moved nothing): that is those QPs' conditioning.
      EXPECT_LT(worst, 1e-9) << to_string(form) << " Hp " << hp;
      std::printf("%s Hp %d: %d relaxed, %d solver steps of %zu, largest relative plan difference %.3g\n", to_string(form), hp, relaxed, solver_steps, w.steps.size(), worst);
      if (form == Formulation::kPaper && hp >= 15) {
        EXPECT_GT(relaxed, hp == 15 ? 10 : 50) << "the run must exercise relaxed steps";
      }
      EXPECT_GT(solver_steps + relaxed, 3) << "the run must exercise the solver";
    }
  }
}

TEST(Controller, SoftTermsAreTheSameWithOrWithoutHardRows) {
  // The Hessian and gradient of the QP do not depend on whether hard rows exist: the paper
  // formulation's averaged soft terms (accumulated over pairs, added at once) must be the same
  // with constraints soft and both, for collision and connectivity. Compared with the literal
  // per-pair terms::add_averaged_soft on the dumped QP of a single step.
  for (ConstraintMode hard_too : {ConstraintMode::kSoft, ConstraintMode::kBoth}) {
    ControllerSettings s;
    s.apply_formulation_defaults(Formulation::kPaper);
    s.collision.constraints = hard_too;
    s.connectivity.constraints = hard_too;
    s.connectivity.max_distance = 1.5;
    s.deadlock.enabled = false;
    FormationData f;
    f.id = 0;
    f.neighbours.push_back({1, Eigen::Vector3d(1, 0, 0)});
    f.neighbours.push_back({2, Eigen::Vector3d(0, 1, 0)});
    Controller c(s, f);
    Capture cap;
    c.set_qp_sink(&cap);
    std::vector<AgentMessage> msgs(2);
    msgs[0].id = 1;
    msgs[0].position = Eigen::Vector3d(0.7, 0.1, 1.0);  // inside D + soft range: collision term on
    msgs[1].id = 2;
    msgs[1].position = Eigen::Vector3d(-0.2, 1.3, 1.2);  // near E: connectivity term on
    std::vector<Obstacle> obs{Obstacle::cylinder(Eigen::Vector2d(0.3, -0.6), 0.1)};
    StepInput in;
    in.position = Eigen::Vector3d(0, 0, 1);
    in.messages = msgs;
    in.obstacles = obs;
    c.step(in);
    ASSERT_GE(cap.count, 1);
    // Literal: H and f without soft terms from a controller with both off, then each pair added.
    ControllerSettings none = s;
    none.collision.constraints = ConstraintMode::kNone;
    none.connectivity.constraints = ConstraintMode::kNone;
    Controller c0(none, f);
    Capture cap0;
    c0.set_qp_sink(&cap0);
    c0.step(in);
    Eigen::MatrixXd H = cap0.H;
    Eigen::VectorXd fv = cap0.f, grad(H.rows());
    const terms::Horizon h(s.prediction_horizon, s.control_horizon, s.period);
    const Eigen::Vector3d xy(1, 1, 0), full(1, 1, 1);
    const double D = s.collision.safety_distance, E = s.connectivity.max_distance;
    const double eps = std::min(0.1 * D, 0.5 * s.collision.soft_range);
    const double eps_con = std::min(0.1 * D, 0.5 * s.connectivity.soft_range);
    Eigen::Matrix3Xd e0(3, s.prediction_horizon);
    for (const auto& m : msgs) {  // Eq. 13 with no plan yet: the neighbour is static
      for (int t = 0; t < s.prediction_horizon; ++t) e0.col(t) = xy.cwiseProduct(in.position - m.position);
      terms::add_averaged_soft(h, terms::Limit::kCollision, e0, xy, D, s.collision.gain, s.collision.soft_range, eps, H, fv, grad);
    }
    const Eigen::Vector3d c0pt = nearest_point(obs[0], in.position, true);
    for (int t = 0; t < s.prediction_horizon; ++t) e0.col(t) = xy.cwiseProduct(in.position - c0pt);
    terms::add_averaged_soft(h, terms::Limit::kCollision, e0, xy, D, s.collision.gain, s.collision.soft_range, eps, H, fv, grad);
    for (const auto& m : msgs) {
      for (int t = 0; t < s.prediction_horizon; ++t) e0.col(t) = in.position - m.position;
      terms::add_averaged_soft(h, terms::Limit::kConnectivity, e0, full, E, s.connectivity.gain, s.connectivity.soft_range, eps_con, H, fv, grad);
    }
    const int n = static_cast<int>(H.rows());
    EXPECT_LT((cap.H.topLeftCorner(n, n) - H).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + H.cwiseAbs().maxCoeff()))
        << to_string(hard_too);
    EXPECT_LT((cap.f.head(n) - fv).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + fv.cwiseAbs().maxCoeff())) << to_string(hard_too);
    EXPECT_GT((H - cap0.H).norm(), 1e-3) << "the soft terms must be active here";
  }
}

TEST(Controller, TheWorkspaceHoldsAtEveryPredictedStepOfTheBenchmarkWorkload) {
  // The workspace rows are never relaxed: from inside the box every predicted position of every
  // step, relaxed ones included, lies in the box (the relaxed QP used to trade the box for
  // Eq. 25/29 slacks, and the paper formulation's closed loop flew 50 m out of it). The recorded
  // quadcopter stays inside, and so do the others (their noisy positions within 5 sigma).
  for (auto form : {Formulation::kPaper, Formulation::kRobust}) {
    for (int hp : {5, 15, 25}) {
      const workload::Workload w = workload::record(workload::benchmark_settings(form, hp));
      const Eigen::Vector3d lo = w.settings.workspace.min, hi = w.settings.workspace.max;
      Controller c(w.settings, w.formation);
      int relaxed = 0;
      double worst = 0.0, worst_other = 0.0;
      auto outside = [&](const Eigen::Vector3d& p) { return std::max((lo - p).maxCoeff(), (p - hi).maxCoeff()); };
      for (size_t k = 0; k < w.steps.size(); ++k) {
        const StepInput in = w.input(k);
        worst = std::max(worst, outside(in.position));
        for (const auto& m : in.messages) worst_other = std::max(worst_other, outside(m.position));
        const StepOutput& out = c.step(in);
        relaxed += out.status == StepStatus::kRelaxed;
        for (const auto& p : out.predicted) worst = std::max(worst, outside(p));
      }
      std::printf("%s Hp %d: %d relaxed; largest excursion %.3g m (own, predicted), %.3g m (others)\n",
                  to_string(form), hp, relaxed, worst, worst_other);
      EXPECT_LT(worst, 1e-7) << to_string(form) << " Hp " << hp;
      EXPECT_LT(worst_other, 0.05) << to_string(form) << " Hp " << hp;
      if (form == Formulation::kPaper && hp == 25) {
        EXPECT_GT(relaxed, 100) << "relaxed steps must be covered";
      }
    }
  }
}

// One quadcopter, only the workspace box [-0.5, 2.5]^2 x [0, 3] and the velocity bounds.
ControllerSettings box_only_settings(Formulation form) {
  ControllerSettings s;
  s.apply_formulation_defaults(form);
  s.collision.constraints = ConstraintMode::kNone;
  s.connectivity.constraints = ConstraintMode::kNone;
  s.deadlock.enabled = false;
  s.reference = ReferenceKind::kPredefined;
  s.workspace.enabled = true;
  s.workspace.min = Eigen::Vector3d(-0.5, -0.5, 0.0);
  s.workspace.max = Eigen::Vector3d(2.5, 2.5, 3.0);
  return s;
}

// A predefined reference beyond the box's x = 2.5 face: the quadcopter is pressed on it.
FormationData reference_beyond_the_face() {
  FormationData f;
  f.id = 0;
  f.predefined_reference.assign(100, Eigen::Vector3d(5.0, 1.0, 1.0));
  return f;
}

TEST(Controller, OutsideTheWorkspaceItFliesBackAtFullSpeed) {
  // Starting 0.61 m beyond the box's x = 2.5 face with a reference further out: the widened rows
  // (x(k+t+1) <= max(2.5, x0 + T (t+1) vmin) here) leave exactly one feasible x-motion, back at
  // vmin = -3 m/s until inside; the QP is feasible (status optimal, not relaxed) and once inside
  // the quadcopter stays inside, pressed on the face.
  for (auto form : {Formulation::kPaper, Formulation::kRobust}) {
    ControllerSettings s = box_only_settings(form);
    for (bool fast : {true, false}) {
      s.fast_path = fast;
      Controller c(s, reference_beyond_the_face());
      StepInput in;
      in.position = Eigen::Vector3d(3.11, 1.0, 1.0);
      for (int k = 0; k < 20; ++k) {
        in.time = k * s.period;
        const double x0 = in.position.x();
        const StepOutput& out = c.step(in);
        ASSERT_EQ(out.status, StepStatus::kOptimal) << to_string(form) << " k " << k;
        if (x0 > 2.5 + 0.3) {
          // vmin, up to the rows' margin kReachMargin = 1e-6 m spread over one period.
          EXPECT_NEAR(out.command.x(), s.velocity_min.x(), 1e-6 / s.period + 1e-9) << to_string(form) << " k " << k;
        }
        for (int t = 0; t < s.prediction_horizon; ++t)
          EXPECT_LE(out.predicted[t].x(), std::max(2.5, x0 + s.period * (t + 1) * s.velocity_min.x()) + 2e-6)
              << to_string(form) << " k " << k << " t " << t;
        in.position += s.period * out.command;
        if (k >= 2) {
          EXPECT_LE(in.position.x(), 2.5 + 1e-9) << to_string(form) << " k " << k;
        }
      }
      EXPECT_NEAR(in.position.x(), 2.5, 1e-6) << "pressed on the face (the reference is outside)";
    }
  }
}

TEST(Controller, FarOutsideTheWorkspaceALongHeldTailStaysFeasible) {
  // Farther out than the free inputs can cover ((Hu - 1) T |vmin| = 2.7 m at Hu 10) with Hp 25:
  // full speed back through the held tail would cross the whole box and leave it on the other
  // side, so rows widened by the full-speed reach alone are infeasible (every step a fallback,
  // the quadcopter stuck outside). The rows widened around a sequence that ends on the face stay
  // feasible: every step optimal, back at vmin, inside once the distance is covered, then inside.
  for (auto form : {Formulation::kPaper, Formulation::kRobust}) {
    for (double out_by : {3.5, 5.0}) {
      ControllerSettings s = box_only_settings(form);
      s.prediction_horizon = 25;
      s.control_horizon = 10;
      for (bool fast : {true, false}) {
        s.fast_path = fast;
        Controller c(s, reference_beyond_the_face());
        StepInput in;
        in.position = Eigen::Vector3d(2.5 + out_by, 1.0, 1.0);
        const int back = static_cast<int>(std::ceil(out_by / (s.period * -s.velocity_min.x()) - 1e-9));
        for (int k = 0; k < back + 10; ++k) {
          in.time = k * s.period;
          const StepOutput& out = c.step(in);
          ASSERT_EQ(out.status, StepStatus::kOptimal) << to_string(form) << " " << out_by << " m out, k " << k;
          in.position += s.period * out.command;
          if (k + 1 >= back) {
            EXPECT_LE(in.position.x(), 2.5 + 1e-6) << to_string(form) << " " << out_by << " m out, k " << k;
          }
          EXPECT_GE(in.position.x(), 2.5 - 1e-6) << "the reference is outside: pressed on the face, never through it";
        }
      }
    }
  }
}

TEST(Validation, BadSettingsNameTheFieldAndValue) {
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
  expect_bad([](ControllerSettings& s) { s.control_horizon = 16; }, "controller.control_horizon: 16");
  expect_bad([](ControllerSettings& s) { s.first_penalized_step = 0; }, "controller.first_penalized_step: 0");
  expect_bad([](ControllerSettings& s) { s.first_penalized_step = 16; }, "controller.first_penalized_step: 16");
  expect_bad([](ControllerSettings& s) { s.period = 0.0; }, "controller.dt: 0");
  expect_bad([](ControllerSettings& s) { s.period = -0.1; }, "controller.dt: -0.1");
  expect_bad([](ControllerSettings& s) { s.collision.safety_distance = 0.0; }, "controller.collision.safety_distance: 0");
  expect_bad([](ControllerSettings& s) { s.connectivity.max_distance = 0.4; }, "controller.connectivity.max_distance: 0.4");
  expect_bad([](ControllerSettings& s) { s.control_weight = -1; }, "controller.control_weight: -1");
  expect_bad([](ControllerSettings& s) { s.consensus_weight.min = s.consensus_weight.max = -2; }, "controller.consensus_weight");
  expect_bad([](ControllerSettings& s) { s.collision.gain = -1; }, "controller.collision.gain: -1");
  expect_bad([](ControllerSettings& s) { s.connectivity.gain = -1; }, "controller.connectivity.gain: -1");
  expect_bad([](ControllerSettings& s) { s.velocity_min.x() = 3.0; }, "controller.velocity_limit: 3");
  expect_bad([](ControllerSettings& s) { s.velocity_min.y() = 4.0; }, "controller.velocity_limit: 4");
  expect_bad([](ControllerSettings& s) { s.velocity_max.z() = NAN; }, "controller.velocity_limit: nan");
  expect_bad([](ControllerSettings& s) { s.period = INFINITY; }, "controller.dt: inf");
  expect_bad([](ControllerSettings& s) { s.collision.margin = NAN; }, "controller.collision.margin: nan");
  expect_bad([](ControllerSettings& s) { s.prediction_horizon = 51; }, "controller.prediction_horizon: 51");
  expect_bad([](ControllerSettings& s) { s.collision.soft_range = 0.0; }, "controller.collision.soft_range: 0");
  expect_bad([](ControllerSettings& s) {
    s.workspace.enabled = true;
    s.workspace.min.x() = 2000;
  }, "controller.workspace.min: 2000");
}

TEST(Validation, BadFormationDataNameTheFieldAndValue) {
  ControllerSettings s;
  auto expect_bad = [&](FormationData f, const std::string& field) {
    try {
      Controller c(s, f);
      ADD_FAILURE() << "accepted bad " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  FormationData f;
  f.id = -3;
  expect_bad(f, "formation.id: -3");
  f.id = 1;
  f.displacement.x() = NAN;
  expect_bad(f, "formation.displacement");
  f.displacement.setZero();
  f.neighbours = {{1, Eigen::Vector3d::Zero()}};
  expect_bad(f, "formation.neighbours[0].id: 1");
  f.neighbours = {{2, Eigen::Vector3d::Zero()}, {2, Eigen::Vector3d::Zero()}};
  expect_bad(f, "formation.neighbours[1].id: 2");
  f.neighbours = {{2, Eigen::Vector3d(INFINITY, 0, 0)}};
  expect_bad(f, "formation.neighbours[0].displacement");
  f.neighbours.clear();
  s.reference = ReferenceKind::kPredefined;
  expect_bad(f, "formation.predefined_reference");
}

}  // namespace
}  // namespace fmpc
