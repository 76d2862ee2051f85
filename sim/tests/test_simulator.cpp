// Simulator: Eq. 6, the two-phase message semantics seen from the controllers' inputs, noise
// statistics, uncontrolled anchors, determinism (seeds, threads, spatial index) and, against the
// real controller, end-to-end runs of the shipped scenarios checked from their CSV.
#include <fmpc/sim/metrics.hpp>
#include <fmpc/sim/simulator.hpp>
#include <fmpc/sim/swarm.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

namespace fmpc::sim {
namespace {

std::string scenario_file(const std::string& name) { return std::string(FMPC_SOURCE_DIR) + "/scenarios/" + name; }

Scenario square(int n_side = 2, double spacing = 2.0) {
  Scenario s;
  s.source = "square";
  s.dt = 0.1;
  s.controller.period = 0.1;
  s.duration = 2.0;
  for (int i = 0; i < n_side; ++i)
    for (int j = 0; j < n_side; ++j)
      s.agents.push_back({Eigen::Vector3d(i * spacing, j * spacing, 1.0),
                          Eigen::Vector3d((n_side - 1 - i) * spacing, (n_side - 1 - j) * spacing, 0.0), true});
  s.adjacency = complete_graph(s.size());
  s.controller.max_neighbours = std::max(16, s.size());
  s.controller.max_sensed = s.controller.max_neighbours;
  s.controller.connectivity.constraints = ConstraintMode::kNone;
  return s;
}

//! Whether the controller on this build is the real MPC (the stub reports no solve time).
bool real_controller() {
  Scenario s = square();
  Simulator sim(s);
  sim.compute();
  return sim.solve_us()[0] > 0.0f;
}

TEST(KinematicPlant, IsEquation6) {
  KinematicPlant p;
  const std::vector<Eigen::Vector3d> x0 = {{1, 2, 3}, {-1, 0, 0.5}};
  p.reset(x0);
  const std::vector<Eigen::Vector3d> u = {{0.5, -1, 0}, {3, 0, -0.25}};
  p.advance(u, 0.1);
  p.advance(u, 0.1);
  for (int i = 0; i < 2; ++i) EXPECT_TRUE(p.positions()[i].isApprox(x0[i] + 0.2 * u[i])) << i;
}

// Every input of step k carries x_j(k) stamped t_k and the plan j computed at k-1, stamped t_{k-1}.
TEST(Simulator, TwoPhaseMessages) {
  Scenario s = square();
  s.agents[3].controlled = false;  // the anchor still broadcasts
  struct Seen {
    StepInput in;
    std::vector<AgentMessage> messages;
    std::vector<SensedAgent> sensed;
  };
  std::map<std::pair<int, int>, Seen> seen;  // (step, agent)
  int k_now = 0;
  SimulatorOptions opt;
  opt.observer = [&](int i, const StepInput& in) {
    seen[{k_now, i}] = {in, {in.messages.begin(), in.messages.end()}, {in.sensed.begin(), in.sensed.end()}};
  };
  Simulator sim(s, opt);
  std::vector<std::vector<Eigen::Vector3d>> x, u;
  std::vector<std::vector<std::array<Eigen::Vector3d, kMaxHorizon>>> plans;
  for (k_now = 0; k_now < 4; ++k_now) {
    x.emplace_back(sim.positions().begin(), sim.positions().end());
    sim.compute();
    u.emplace_back(sim.commands().begin(), sim.commands().end());
    sim.advance();
  }
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < 3; ++i) {
      const Seen& v = seen.at({k, i});
      EXPECT_DOUBLE_EQ(v.in.time, 0.1 * k);
      EXPECT_EQ(v.in.position, x[k][i]);
      ASSERT_EQ(v.messages.size(), 3u);
      for (const auto& m : v.messages) {
        EXPECT_NE(m.id, i);
        EXPECT_DOUBLE_EQ(m.stamp, 0.1 * k);
        EXPECT_EQ(m.position, x[k][m.id]) << "no noise: the true x_j(k), before anyone moved";
        if (m.id == 3) {  // uncontrolled: a zero plan from the start
          EXPECT_EQ(m.plan_length, s.controller.control_horizon);
          EXPECT_EQ(m.plan[0], Eigen::Vector3d::Zero());
        } else if (k == 0) {
          EXPECT_EQ(m.plan_length, 0);
        } else {
          EXPECT_DOUBLE_EQ(m.plan_stamp, 0.1 * (k - 1));
          EXPECT_EQ(m.plan_length, s.controller.control_horizon);
          EXPECT_EQ(m.plan[0], u[k - 1][m.id]) << "plan[0] is the command j applied at k-1";
        }
      }
      // Sensing: the three others (infinite radius), nearest first.
      ASSERT_EQ(v.sensed.size(), 3u);
      for (size_t a = 1; a < v.sensed.size(); ++a)
        EXPECT_LE((v.sensed[a - 1].position - x[k][i]).head<2>().norm(), (v.sensed[a].position - x[k][i]).head<2>().norm());
    }
  // The anchor holds its position exactly.
  for (int k = 0; k < 4; ++k) EXPECT_EQ(x[k][3], s.agents[3].position);
  EXPECT_EQ(sim.statuses()[3], AgentStatus::kUncontrolled);
  EXPECT_EQ(sim.commands()[3], Eigen::Vector3d::Zero());
  EXPECT_EQ(seen.count({0, 3}), 0u) << "an uncontrolled quadcopter runs no controller";
}

TEST(Simulator, DecentralizedSharesNoPlan) {
  Scenario s = square();
  s.controller.architecture = Architecture::kDecentralized;
  int with_plan = 0;
  SimulatorOptions opt;
  opt.observer = [&](int, const StepInput& in) {
    for (const auto& m : in.messages) with_plan += m.plan_length != 0;
  };
  Simulator sim(s, opt);
  for (int k = 0; k < 3; ++k) sim.step();
  EXPECT_EQ(with_plan, 0);
}

TEST(Simulator, SecondPassSeesThisStepsPlans) {
  Scenario s = square();
  s.second_pass = true;
  std::vector<double> plan_stamps;
  int k_now = 0;
  SimulatorOptions opt;
  opt.observer = [&](int i, const StepInput& in) {
    if (i == 0 && k_now == 2) plan_stamps.push_back(in.messages[0].plan_stamp);
  };
  Simulator sim(s, opt);
  for (k_now = 0; k_now < 3; ++k_now) sim.step();
  ASSERT_EQ(plan_stamps.size(), 2u);  // two passes at step 2
  EXPECT_DOUBLE_EQ(plan_stamps[0], 0.1);
  EXPECT_DOUBLE_EQ(plan_stamps[1], 0.2);
}

// Noise on communicated positions: zero mean, the configured deviation, independent per receiver,
// and the same draw for a sender in the messages and in sensing. Quadcopters 2 and 3 hover
// (uncontrolled), so the truth of what 0 and 1 receive from them is known.
TEST(Simulator, NoiseStatistics) {
  Scenario s = square();
  s.noise.position_stddev = 0.05;
  s.duration = 1000 * s.dt;
  s.agents[2].controlled = s.agents[3].controlled = false;
  std::vector<double> err;
  int mismatched = 0, equal_across_receivers = 0, compared = 0;
  Eigen::Vector3d seen_by_0 = Eigen::Vector3d::Zero();
  SimulatorOptions opt;
  opt.record = false;
  opt.observer = [&](int i, const StepInput& in) {
    for (const auto& m : in.messages) {
      for (const auto& sa : in.sensed)
        if (sa.id == m.id && sa.position != m.position) ++mismatched;
      if (m.id < 2) continue;
      const Eigen::Vector3d e = m.position - s.agents[m.id].position;
      for (int a = 0; a < 3; ++a) err.push_back(e[a]);
      if (m.id == 2 && i == 0) seen_by_0 = m.position;
      if (m.id == 2 && i == 1) {
        ++compared;
        equal_across_receivers += m.position == seen_by_0;
      }
    }
  };
  Simulator sim(s, opt);
  sim.run();
  ASSERT_EQ(err.size(), 1001u * 2 * 2 * 3);
  double mean = 0, var = 0;
  for (double e : err) mean += e;
  mean /= static_cast<double>(err.size());
  for (double e : err) var += (e - mean) * (e - mean);
  const double sd = std::sqrt(var / static_cast<double>(err.size() - 1));
  const double se = 0.05 / std::sqrt(static_cast<double>(err.size()));
  EXPECT_NEAR(mean, 0.0, 4 * se);
  EXPECT_NEAR(sd, 0.05, 4 * 0.05 / std::sqrt(2.0 * static_cast<double>(err.size())));
  EXPECT_EQ(mismatched, 0);
  EXPECT_EQ(compared, 1001);
  EXPECT_EQ(equal_across_receivers, 0);
}

TEST(Simulator, DeterministicPerSeedAndIndependentOfThreads) {
  Scenario s = square(3, 1.5);
  s.noise.position_stddev = 0.02;
  s.duration = 3.0;
  auto run = [](const Scenario& sc, int threads) {
    SimulatorOptions o;
    o.threads = threads;
    Simulator sim(sc, o);
    return sim.run().position;
  };
  const auto a = run(s, 1);
  EXPECT_EQ(run(s, 1), a);
  EXPECT_EQ(run(s, 2), a);
  s.seed = 2;
  const auto b = run(s, 1);
  if (real_controller()) {
    EXPECT_NE(b, a) << "another seed, other noise, other paths";
  }
}

TEST(Simulator, GridQueriesMatchBruteForce) {
  Scenario s = square(7, 1.0);  // 49 quadcopters: the grid is used
  s.controller.collision.sensing_radius = 1.6;
  s.noise.position_stddev = 0.01;
  s.duration = 0.5;
  std::vector<std::vector<int>> ids[2];
  for (int brute = 0; brute < 2; ++brute) {
    SimulatorOptions o;
    o.brute_force = brute;
    o.observer = [&](int, const StepInput& in) {
      std::vector<int> v;
      for (const auto& a : in.sensed) v.push_back(a.id);
      ids[brute].push_back(v);
    };
    Simulator sim(s, o);
    sim.run();
  }
  EXPECT_EQ(ids[0], ids[1]);
  // A corner quadcopter of the 1 m lattice senses 3 others within 1.6 m, an inner one 8.
  EXPECT_EQ(ids[0][0].size(), 3u);
  EXPECT_EQ(ids[0][8].size(), 8u);
}

TEST(Simulator, StopsOnceSettled) {
  Scenario s = square();
  for (auto& a : s.agents) a.displacement = a.position;  // already in formation
  s.duration = 10.0;
  s.success.stop_when_settled = true;
  s.success.settle_steps = 5;
  Simulator sim(s);
  const Trajectory& t = sim.run();
  if (!real_controller()) GTEST_SKIP() << "needs the real controller";
  EXPECT_TRUE(t.stopped_early);
  EXPECT_EQ(t.records(), 5);
}

// ---- end to end, from the CSV ------------------------------------------------------------

struct Row {
  int step, agent;
  Eigen::Vector3d x, u;
  std::string status;
};

std::vector<Row> read_csv(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line, "step,t,agent,x,y,z,ux,uy,uz,status,solve_us");
  std::vector<Row> rows;
  while (std::getline(f, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream in(line);
    Row r;
    double t, us;
    in >> r.step >> t >> r.agent >> r.x.x() >> r.x.y() >> r.x.z() >> r.u.x() >> r.u.y() >> r.u.z() >> r.status >> us;
    rows.push_back(r);
  }
  return rows;
}

struct Check {
  bool success;
  double min_agent, min_obstacle, max_edge, final_error;
  double max_speed;
};

//! Recomputes the outcome from the CSV rows, independently of metrics.cpp.
Check check_from_csv(const Scenario& s, const std::vector<Row>& rows) {
  const int n = s.size();
  Check c{false, 1e9, 1e9, 0, 0, 0};
  std::map<int, std::vector<Eigen::Vector3d>> by_step;
  for (const auto& r : rows) {
    by_step[r.step].resize(n);
    by_step[r.step][r.agent] = r.x;
    c.max_speed = std::max(c.max_speed, r.u.cwiseAbs().maxCoeff());
  }
  for (const auto& [k, x] : by_step) {
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        if (i == j) continue;
        const double dxy = (x[i] - x[j]).head<2>().norm();
        c.min_agent = std::min(c.min_agent, s.planar() ? dxy : (x[i] - x[j]).norm());
        if (s.adjacency(i, j)) c.max_edge = std::max(c.max_edge, (x[i] - x[j]).norm());
      }
    for (int i = 0; i < n; ++i)
      for (const auto& o : s.obstacles) c.min_obstacle = std::min(c.min_obstacle, clearance(o, x[i], s.planar()));
  }
  const auto& last = by_step.rbegin()->second;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      c.final_error = std::max(c.final_error, ((last[i] - s.agents[i].displacement) - (last[j] - s.agents[j].displacement)).norm());
  const double D = s.controller.collision.safety_distance;
  c.success = c.final_error <= s.success.formation_tolerance && c.min_agent >= D && c.min_obstacle >= D &&
              (s.controller.connectivity.constraints == ConstraintMode::kNone || c.max_edge <= s.controller.connectivity.max_distance);
  return c;
}

class ShippedScenario : public ::testing::TestWithParam<std::pair<const char*, bool>> {};

TEST_P(ShippedScenario, OutcomeFromCsv) {
  const auto [name, expect_success] = GetParam();
  const Scenario s = load_scenario(scenario_file(name));
  Simulator sim(s);
  const Trajectory& t = sim.run();
  const Summary m = summarize(s, t);
  const std::string dir = (std::filesystem::temp_directory_path() / ("fmpc_e2e_" + std::string(name))).string();
  write_run(dir, s, t, m);
  const Check c = check_from_csv(s, read_csv(dir + "/trajectory.csv"));
  std::filesystem::remove_all(dir);
  // The CSV and the summary agree whatever the controller.
  EXPECT_EQ(c.success, m.success);
  if (m.min_agent_distance) {
    EXPECT_NEAR(c.min_agent, *m.min_agent_distance, 2e-6);
  }
  if (m.min_obstacle_clearance) {
    EXPECT_NEAR(c.min_obstacle, *m.min_obstacle_clearance, 2e-6);
  }
  EXPECT_LE(c.max_speed, s.controller.velocity_max.maxCoeff() + 1e-6);
  if (!real_controller()) GTEST_SKIP() << "outcome expectations need the real controller (mpc/ is the stub)";
  EXPECT_EQ(c.success, expect_success) << name << ": min agent distance " << c.min_agent << ", min obstacle "
                                       << c.min_obstacle << ", max edge " << c.max_edge << ", final error " << c.final_error;
  if (expect_success) {
    EXPECT_GE(c.min_agent, s.controller.collision.safety_distance);
    EXPECT_GE(c.min_obstacle, s.controller.collision.safety_distance);
  }
}

INSTANTIATE_TEST_SUITE_P(Scenarios, ShippedScenario,
                         ::testing::Values(std::pair{"swap2.yaml", true}, std::pair{"swap2_decentralized.yaml", true},
                                           std::pair{"swap2_hard.yaml", true}, std::pair{"table1_2.yaml", true},
                                           std::pair{"table1_3.yaml", true}, std::pair{"table1_4.yaml", true},
                                           std::pair{"table1_6.yaml", true}, std::pair{"table1_8.yaml", true},
                                           std::pair{"gazebo_column.yaml", true}, std::pair{"bebop.yaml", true},
                                           std::pair{"bebop_column.yaml", true}, std::pair{"five_aligned.yaml", true},
                                           std::pair{"reference_fig6.yaml", true},
                                           std::pair{"reference_obstacle.yaml", false}),
                         [](const auto& param_info) {
                           std::string n = param_info.param.first;
                           n = n.substr(0, n.find('.'));
                           return n;
                         });

// Point symmetry: two quadcopters swapping through the centre without noise stay symmetric
// about it (the problem is symmetric under a half turn, and so must the solutions be).
TEST(Simulator, SwapIsPointSymmetricWithoutNoise) {
  Scenario s = load_scenario(scenario_file("swap2.yaml"));
  s.noise.position_stddev = 0.0;
  Simulator sim(s);
  const Trajectory& t = sim.run();
  double worst = 0;
  for (int r = 0; r < t.records(); ++r) worst = std::max(worst, (t.x(r, 0) + t.x(r, 1) - Eigen::Vector3d(2, 2, 2)).norm());
  EXPECT_LT(worst, 1e-6);
}

}  // namespace
}  // namespace fmpc::sim

namespace fmpc::sim {
namespace {

TEST(Swarm, GeneratedScenarioIsValid) {
  for (int n : {10, 150}) {
    SwarmSpec spec;
    spec.agents = n;
    spec.seed = 5;
    const Scenario s = make_swarm(spec);
    EXPECT_NO_THROW(validate_scenario(s));
    EXPECT_EQ(s.size(), n);
    EXPECT_GE(spanning_tree_root(s.adjacency), 0);
    EXPECT_EQ(s.adjacency, s.adjacency.transpose());
    for (int i = 0; i < n; ++i) EXPECT_GE(s.adjacency.row(i).count(), std::min(spec.k_nearest, n - 1));
    EXPECT_EQ(static_cast<int>(s.obstacles.size()), static_cast<int>(std::lround(spec.columns_per_agent * n)));
    const double side = spec.spacing * std::sqrt(static_cast<double>(n));
    for (const auto& a : s.agents) EXPECT_TRUE(a.position.x() >= 0 && a.position.x() <= side && a.position.y() >= 0 && a.position.y() <= side);
    EXPECT_EQ(write_scenario(make_swarm(spec)), write_scenario(s)) << "deterministic per seed";
  }
}

}  // namespace
}  // namespace fmpc::sim
