// Issue 13: the in-process network (message loss and delay, `network:` in a scenario), the
// continuous-time safety check of a trajectory, and the antipodal swap scenarios.
#include <fmpc/sim/metrics.hpp>
#include <fmpc/sim/safety_check.hpp>
#include <fmpc/sim/simulator.hpp>
#include <fmpc/sim/swap.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <random>

namespace fmpc::sim {
namespace {

//! Six quadcopters on a circle swapping (a small make_swap), noise-free unless asked.
Scenario small_swap(double drop, double delay, double noise = 0.0) {
  SwapSpec sp;
  sp.agents = 6;
  sp.noise = noise;
  sp.drop = drop;
  sp.delay = delay;
  sp.seed = 3;
  Scenario s = make_swap(sp);
  s.duration = 3.0;
  s.success.stop_when_settled = false;
  return s;
}

//! Every controller input of a run, by (step, agent).
struct Inputs {
  std::mutex mu;
  std::map<std::pair<int, int>, std::vector<AgentMessage>> messages;
  std::map<std::pair<int, int>, std::vector<SensedAgent>> sensed;
  std::map<int, std::vector<Eigen::Vector3d>> positions;  // x(k) by step
};

void record_run(const Scenario& s, Inputs& in) {
  SimulatorOptions opt;
  opt.observer = [&](int agent, const StepInput& input) {
    std::lock_guard<std::mutex> lock(in.mu);
    const int k = static_cast<int>(std::lround(input.time / s.dt));
    in.messages[{k, agent}].assign(input.messages.begin(), input.messages.end());
    in.sensed[{k, agent}].assign(input.sensed.begin(), input.sensed.end());
  };
  Simulator observed(s, opt);
  while (!observed.finished()) {
    in.positions[observed.step_index()].assign(observed.positions().begin(), observed.positions().end());
    observed.step();
  }
}

TEST(Network, DelayDeliversWhatWasSentWholePeriodsEarlierAndSensingStaysCurrent) {
  // 0.15 s at dt 0.1 is rounded up to 2 periods.
  const Scenario s = small_swap(0.0, 0.15);
  EXPECT_EQ(s.network.delay_steps(s.dt), 2);
  EXPECT_EQ((NetworkSettings{0.0, 0.2, 1}.delay_steps(0.1)), 2);  // a multiple stays itself
  Inputs in;
  record_run(s, in);
  int checked = 0;
  for (const auto& [key, msgs] : in.messages) {
    const auto [k, i] = key;
    if (k < 2) {
      EXPECT_TRUE(msgs.empty()) << "step " << k << ": nothing has arrived yet";
      continue;
    }
    ASSERT_EQ(msgs.size(), 5u) << "step " << k;
    for (const AgentMessage& m : msgs) {
      EXPECT_NEAR(m.stamp, (k - 2) * s.dt, 1e-12);
      EXPECT_NEAR((m.position - in.positions[k - 2][m.id]).norm(), 0.0, 1e-12) << "the position sent at k - 2";
      if (k - 2 > 0) {
        EXPECT_NEAR(m.plan_stamp, (k - 3) * s.dt, 1e-12) << "the plan published at k - 2 was computed at k - 3";
        EXPECT_EQ(m.plan_length, s.controller.control_horizon);
      }
      ++checked;
    }
    for (const SensedAgent& a : in.sensed[key])
      EXPECT_NEAR((a.position - in.positions[k][a.id]).norm(), 0.0, 1e-12) << "sensing is not delayed";
  }
  EXPECT_GT(checked, 100);
}

TEST(Network, LossIsIndependentPerReceiverSenderAndStepAtTheGivenRate) {
  const double p = 0.3;
  Scenario s = small_swap(p, 0.0);
  s.duration = 20.0;
  Inputs in;
  record_run(s, in);
  // A message of step k arrived iff the newest one held from that sender is stamped t_k.
  long sent = 0, arrived = 0;
  std::map<std::pair<int, int>, long> per_link;
  for (const auto& [key, msgs] : in.messages) {
    const auto [k, i] = key;
    for (int j = 0; j < s.size(); ++j) {
      if (j == i) continue;
      ++sent;
      for (const AgentMessage& m : msgs)
        if (m.id == j && std::abs(m.stamp - k * s.dt) < 1e-9) {
          ++arrived;
          ++per_link[{i, j}];
        }
    }
  }
  const double rate = 1.0 - static_cast<double>(arrived) / static_cast<double>(sent);
  const double sigma = std::sqrt(p * (1 - p) / static_cast<double>(sent));
  std::printf("%ld messages, lost %.4f (expected %.2f, sigma %.4f)\n", sent, rate, p, sigma);
  EXPECT_NEAR(rate, p, 5 * sigma);
  // Independent per receiver: the two directions of a link do not lose the same messages.
  int differ = 0;
  for (const auto& [key, msgs] : in.messages) {
    const auto [k, i] = key;
    for (const AgentMessage& m : msgs) {
      const int j = m.id;
      const auto back = in.messages.find({k, j});
      if (back == in.messages.end()) continue;
      bool other_way = false;
      for (const AgentMessage& b : back->second) other_way |= b.id == i && std::abs(b.stamp - k * s.dt) < 1e-9;
      differ += (std::abs(m.stamp - k * s.dt) < 1e-9) != other_way;
    }
  }
  EXPECT_GT(differ, 50);
}

TEST(Network, RunsDoNotDependOnThreadsAndTheLossPatternOnTheNetworkSeed) {
  const Scenario s = small_swap(0.4, 0.1, 0.01);
  auto run = [](const Scenario& sc, int threads) {
    SimulatorOptions o;
    o.threads = threads;
    Simulator sim(sc, o);
    return sim.run().position;
  };
  const auto one = run(s, 1), two = run(s, 2);
  ASSERT_EQ(one.size(), two.size());
  for (size_t r = 0; r < one.size(); ++r) ASSERT_EQ(one[r], two[r]) << r;
  Scenario other = s;
  other.network.seed = 4;
  EXPECT_NE(run(other, 1), one);
}

TEST(Network, ScenarioKeysAreCheckedAndWritten) {
  const std::string base = "dt: 0.1\nduration: 1\nagents:\n  - {position: [0, 0, 1], displacement: [0, 0, 0]}\n"
                           "  - {position: [2, 0, 1], displacement: [1, 0, 0]}\ngraph: complete\n";
  const Scenario s = parse_scenario(base + "network: {drop: 0.25, delay: 0.3, seed: 9}\n", "net.yaml");
  EXPECT_EQ(s.network.drop, 0.25);
  EXPECT_EQ(s.network.delay, 0.3);
  EXPECT_EQ(s.network.seed, 9u);
  const Scenario back = parse_scenario(write_scenario(s), "back.yaml");
  EXPECT_EQ(back.network.drop, 0.25);
  EXPECT_EQ(back.network.delay, 0.3);
  EXPECT_EQ(back.network.seed, 9u);
  auto error = [&](const std::string& extra) {
    try {
      parse_scenario(base + extra, "net.yaml");
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(error("network: {drop: 1.0}\n").find("net.yaml: network.drop: 1 must be in [0, 1)"), std::string::npos)
      << error("network: {drop: 1.0}\n");
  EXPECT_NE(error("network: {delay: -1}\n").find("net.yaml: network.delay"), std::string::npos);
  EXPECT_NE(error("network: {dorp: 0.1}\n").find("unknown key 'dorp'"), std::string::npos);
  EXPECT_NE(error("network: {drop: 0.1}\ncontroller: {second_pass: true}\n").find("second_pass"), std::string::npos);
}

TEST(SafetyCheck, SegmentMinimumIsTheClosedFormOfDenseSampling) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3d a0(u(rng), u(rng), u(rng)), a1(u(rng), u(rng), u(rng));
    double sampled = 1e9;
    for (int p = 0; p <= 20000; ++p) sampled = std::min(sampled, (a0 + p / 20000.0 * (a1 - a0)).norm());
    const double exact = segment_min_distance(a0, a1);
    EXPECT_LE(exact, sampled + 1e-12);
    EXPECT_GE(exact, sampled - 4.0 * 4.0 / 20000.0) << trial;  // within the sampling step's reach
  }
  EXPECT_DOUBLE_EQ(segment_min_distance({-1, 0.5, 0}, {1, 0.5, 0}), 0.5);  // passes at 0.5 mid-period
}

TEST(SafetyCheck, ContinuousMinimumEqualsBruteForceOverEveryPairAndFindsCrossings) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 6.0), v(-0.3, 0.3);
  for (int trial = 0; trial < 20; ++trial) {
    Trajectory tr;
    const int n = 25, records = 30;
    tr.reserve(n, records);
    std::vector<Eigen::Vector3d> x(n);
    for (auto& p : x) p = Eigen::Vector3d(u(rng), u(rng), u(rng));
    for (int r = 0; r < records; ++r) {
      tr.step.push_back(r);
      tr.time.push_back(0.1 * r);
      for (int i = 0; i < n; ++i) {
        tr.position.push_back(x[i]);
        tr.command.push_back(Eigen::Vector3d::Zero());
        tr.status.push_back(AgentStatus::kOptimal);
        tr.solve_us.push_back(0.0f);
        x[i] += Eigen::Vector3d(v(rng), v(rng), v(rng));
      }
    }
    for (bool planar : {true, false}) {
      const Eigen::Vector3d m = planar ? Eigen::Vector3d(1, 1, 0) : Eigen::Vector3d::Ones();
      double brute = 1e9;
      int below = 0;
      for (int r = 0; r + 1 < records; ++r) {
        bool any = false;
        for (int i = 0; i < n; ++i)
          for (int j = i + 1; j < n; ++j) {
            const double d = segment_min_distance(m.cwiseProduct(tr.x(r, i) - tr.x(r, j)), m.cwiseProduct(tr.x(r + 1, i) - tr.x(r + 1, j)));
            brute = std::min(brute, d);
            any |= d < 0.5;
          }
        below += any;
      }
      const ContinuousSafety c = continuous_safety(tr, planar, 0.5);
      ASSERT_TRUE(c.min_distance.has_value());
      EXPECT_DOUBLE_EQ(*c.min_distance, brute) << trial;
      EXPECT_EQ(c.unsafe_periods, below) << trial;
    }
  }
}

// The robust formulation under heavy loss and delay: a dense swap stays apart at every instant.
TEST(Network, TheRobustFormulationStaysApartUnderLossAndDelay) {
  for (Architecture a : {Architecture::kDistributed, Architecture::kDecentralized}) {
    SwapSpec sp;
    sp.agents = 24;
    sp.min_radius = 0.0;  // as dense as the starts allow
    sp.architecture = a;
    sp.drop = 0.5;
    sp.delay = 0.3;
    sp.seed = 5;
    const Scenario s = make_swap(sp);
    Simulator sim(s);
    const Trajectory& tr = sim.run();
    const ContinuousSafety c = continuous_safety(tr, s.planar(), s.controller.collision.safety_distance);
    const Summary sum = summarize(s, tr);
    std::printf("%s: closest %.4f m over every instant, converged %s\n", to_string(a), c.min_distance.value_or(-1),
                sum.converged_step ? "yes" : "no");
    EXPECT_EQ(c.unsafe_periods, 0);
    EXPECT_GE(c.min_distance.value_or(0.0), s.controller.collision.safety_distance);
  }
}

TEST(Swap, ScenariosKeepStartsTwoDApartAndTheirSlotsAreTheAntipodes) {
  for (SwapShape shape : {SwapShape::kCircle, SwapShape::kSphere})
    for (int n : {8, 64, 200}) {
      SwapSpec sp;
      sp.agents = n;
      sp.shape = shape;
      sp.min_radius = 0.0;
      const Scenario s = make_swap(sp);
      validate_scenario(s);
      double closest = 1e9;
      Eigen::Vector3d centre = Eigen::Vector3d::Zero();
      for (int i = 0; i < n; ++i) centre += s.agents[i].position / n;
      for (int i = 0; i < n; ++i)
        for (int j = i + 1; j < n; ++j) closest = std::min(closest, (s.agents[i].position - s.agents[j].position).norm());
      EXPECT_GE(closest, 2 * sp.safety_distance) << to_string(shape) << " " << n;
      // The unperturbed neighbours are 2 (D + perturbation) apart at the radius found: not more
      // than 5 % above it (the radius is the smallest one).
      EXPECT_LE(closest, 1.05 * 2 * (sp.safety_distance + sp.perturbation) + 2 * sp.perturbation) << to_string(shape) << " " << n;
      // d_i = -(p_i - c): every z_i(0) - d_i... every p_i + d_i is the shape's centre c, so the
      // formation (x_i = z + d_i at consensus z = mean(p - d) ~ c) puts i at 2c - p_i, its antipode.
      const Eigen::Vector3d c = s.agents[0].position + s.agents[0].displacement;
      EXPECT_LE((c - centre).norm(), sp.perturbation);
      for (int i = 0; i < n; ++i) EXPECT_NEAR((s.agents[i].position + s.agents[i].displacement - c).norm(), 0.0, 1e-9);
    }
}

}  // namespace
// Beyond complete_up_to the swap's consensus graph is the circulant one of jumps 2^m: symmetric,
// no self-loops, about 2 log2 N neighbours each, connected, and regular (so the consensus point
// of z = x - d is still the mean, the centre, and the formation is the same).
TEST(Swap, LargeSwapsUseAConnectedRegularGraphOfLogarithmicDegree) {
  for (int n : {257, 300, 1000, 1024}) {
    const Eigen::MatrixXi a = power_of_two_graph(n);
    ASSERT_EQ(a, a.transpose()) << n;
    EXPECT_EQ(a.diagonal().sum(), 0) << n;
    const int degree = a.row(0).sum();
    for (int i = 0; i < n; ++i) ASSERT_EQ(a.row(i).sum(), degree) << n << " row " << i;
    EXPECT_GE(degree, static_cast<int>(std::log2(n)));
    EXPECT_LE(degree, 2 * static_cast<int>(std::log2(n)) + 1);
    std::vector<int> seen(n, 0), todo = {0};
    seen[0] = 1;
    while (!todo.empty()) {
      const int i = todo.back();
      todo.pop_back();
      for (int j = 0; j < n; ++j)
        if (a(i, j) && !seen[j]) seen[j] = 1, todo.push_back(j);
    }
    EXPECT_EQ(std::count(seen.begin(), seen.end(), 1), n) << n;
  }
  SwapSpec sp;
  sp.agents = 300;
  EXPECT_STREQ(swap_graph_name(sp), "powers-of-two");
  const Scenario s = make_swap(sp);
  EXPECT_EQ(s.adjacency, power_of_two_graph(300));
  EXPECT_EQ(s.controller.max_neighbours, s.adjacency.row(0).sum());
  sp.agents = 256;
  EXPECT_STREQ(swap_graph_name(sp), "complete");
}

}  // namespace fmpc::sim
