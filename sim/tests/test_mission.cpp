// Missions (issue 14): the bottleneck assignment against brute force, the leader's path against
// its closed form, the scenario keys and their errors, a mission that changes nothing, the drift
// of the formation's reference point with and without a leader, steady tracking of a moving
// leader, and the shipped mission scenarios: safe at every step in both architectures, each
// event reached within the time docs/simulation.md states.
#include <fmpc/sim/metrics.hpp>
#include <fmpc/sim/mission.hpp>
#include <fmpc/sim/scenario.hpp>
#include <fmpc/sim/scenario_keys.hpp>
#include <fmpc/sim/simulator.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>
#include <string>
#include <vector>

namespace fmpc::sim {
namespace {

std::string scenario_file(const std::string& name) { return std::string(FMPC_SOURCE_DIR) + "/scenarios/" + name; }

// ---- the bottleneck assignment -----------------------------------------------------------------

struct Score {
  double bottleneck = 0.0, total = 0.0;
};
Score score(const std::vector<double>& c, int n, const std::vector<int>& slot) {
  Score s;
  for (int i = 0; i < n; ++i) {
    s.bottleneck = std::max(s.bottleneck, c[static_cast<size_t>(i) * n + slot[i]]);
    s.total += c[static_cast<size_t>(i) * n + slot[i]];
  }
  return s;
}

// Oracle: every permutation of up to 7 slots; the least (bottleneck, total) pair, compared to the
// micrometre the algorithm rounds to. Costs are drawn from few values (ties) or continuous.
TEST(BottleneckAssignment, EqualsBruteForceOnEveryPermutation) {
  const unsigned seed = 14;
  std::printf("seed %u\n", seed);
  std::mt19937 rng(seed);
  for (int trial = 0; trial < 400; ++trial) {
    const int n = 1 + trial % 7;
    const bool ties = trial % 2 == 0;
    std::vector<double> c(static_cast<size_t>(n) * n);
    std::uniform_real_distribution<double> u(0.0, 5.0);
    std::uniform_int_distribution<int> few(0, 3);
    for (double& v : c) v = ties ? 0.5 * few(rng) : u(rng);
    const std::vector<int> got = bottleneck_assignment(c, n);
    std::vector<int> seen(got);
    std::sort(seen.begin(), seen.end());
    for (int i = 0; i < n; ++i) ASSERT_EQ(seen[i], i) << "not a permutation, trial " << trial;
    std::vector<int> p(n);
    std::iota(p.begin(), p.end(), 0);
    Score best{1e300, 1e300};
    do {
      const Score s = score(c, n, p);
      if (s.bottleneck < best.bottleneck - 1e-7 || (std::abs(s.bottleneck - best.bottleneck) <= 1e-7 && s.total < best.total)) best = s;
    } while (std::next_permutation(p.begin(), p.end()));
    const Score s = score(c, n, got);
    EXPECT_NEAR(s.bottleneck, best.bottleneck, 1e-6) << "trial " << trial << " n " << n;
    EXPECT_NEAR(s.total, best.total, n * 1e-6) << "trial " << trial << " n " << n;
  }
}

// The bottleneck first, then the total: one long move beats several medium ones only when it is
// shorter than each of them (a case where least-total alone would choose differently).
TEST(BottleneckAssignment, MinimisesTheLargestBeforeTheTotal) {
  // Quadcopter 0 to slot 0 costs 3, to slot 1 costs 2.1; quadcopter 1 to slot 0 costs 0, to slot 1 costs 2.
  const std::vector<double> c = {3.0, 2.1, 0.0, 2.0};
  // least total: {0->0, 1->1} = 5 with bottleneck 3; bottleneck: {0->1, 1->0} = 2.1.
  EXPECT_EQ(bottleneck_assignment(c, 2), (std::vector<int>{1, 0}));
  EXPECT_THROW(bottleneck_assignment(std::vector<double>{1.0, NAN, 0.0, 1.0}, 2), std::invalid_argument);
  EXPECT_THROW(bottleneck_assignment(std::vector<double>{1.0, 2.0}, 2), std::invalid_argument);
}

// ---- the mission as it unfolds -------------------------------------------------------------------

const char* kBase = R"(name: mission
seed: 3
dt: 0.1
duration: 5
agents:
  - {position: [0, 0, 1], displacement: [0, 0, 0]}
  - {position: [2, 0, 1], displacement: [1, 0, 0]}
  - {position: [0, 2, 1], displacement: [0, 1, 0]}
graph: complete
controller:
  collision: {safety_distance: 0.5}
  connectivity: {max_distance: 3.0}
)";

Scenario parse(const std::string& mission) { return parse_scenario(std::string(kBase) + mission, "m.yaml"); }

std::string error_of(const std::string& mission) {
  try {
    parse(mission);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_MISSION_ERROR(text, expected)                                           \
  do {                                                                                 \
    const std::string msg_ = error_of(text);                                           \
    EXPECT_NE(msg_.find(expected), std::string::npos) << "message: '" << msg_ << "'"; \
    EXPECT_EQ(msg_.rfind("m.yaml: ", 0), 0u) << "message: '" << msg_ << "'";          \
  } while (0)

// The leader along waypoints at its speed: L(t) is the point at arc length speed (t - at) on the
// polyline from where it was at `at`, held at the end.
TEST(Mission, TheLeaderFliesItsPathAtItsSpeedAndHoldsTheEnd) {
  const Scenario s = parse(R"(mission:
  leader: {position: [0, 0, 1], speed: 0.5}
  events:
    - {at: 1, waypoints: [[2, 0, 1], [2, 1, 1]]}
    - {at: 10, goal: [0, 0, 1]}
)");
  EXPECT_EQ(s.mission.leader.position, Eigen::Vector3d(0, 0, 1));
  Mission m(s);
  m.advance(0.0);
  EXPECT_EQ(m.leader(0.0), Eigen::Vector3d(0, 0, 1));
  EXPECT_TRUE(m.arrived(0.0));
  m.advance(1.0);
  EXPECT_EQ(m.path_event(), 0);
  EXPECT_TRUE(m.leader(3.0).isApprox(Eigen::Vector3d(1, 0, 1)));      // 1 m in 2 s
  EXPECT_TRUE(m.leader(5.5).isApprox(Eigen::Vector3d(2, 0.25, 1)));   // 2.25 m: round the corner
  EXPECT_TRUE(m.leader(9.0).isApprox(Eigen::Vector3d(2, 1, 1)));      // 3 m of path: at the end
  EXPECT_FALSE(m.arrived(6.9));
  EXPECT_TRUE(m.arrived(7.0));
  EXPECT_NEAR(m.segment_time(5.5), 0.5, 1e-12);  // half a second past the corner
  std::vector<Eigen::Vector3d> preview(3);
  m.preview(2.0, 0.1, preview);
  EXPECT_TRUE(preview[2].isApprox(Eigen::Vector3d(0.6, 0, 1)));
  m.advance(10.0);  // from where it holds, straight to the goal
  EXPECT_TRUE(m.leader(12.0).isApprox(Eigen::Vector3d(2, 1, 1) + (Eigen::Vector3d(0, 0, 1) - Eigen::Vector3d(2, 1, 1)).normalized()));
  // The whole path in advance (Eq. 33 extended) equals the mission flown step by step.
  const std::vector<Eigen::Vector3d> track = Mission(s).leader_track(150, 0.1);
  Mission step(s);
  for (int k = 0; k <= 150; ++k) {
    step.advance(k * 0.1);
    EXPECT_TRUE(track[k].isApprox(step.leader(k * 0.1), 1e-12)) << k;
  }
}

// keep: each slot keeps its quadcopter; optimal: the bottleneck assignment in the formation's frame
// (each quadcopter's travel relative to the reference point: |new d_s - d_i|).
TEST(Mission, FormationChangesKeepOrReassignSlots) {
  const Scenario s = parse(R"(mission:
  events:
    - {at: 1, formation: [[0, 1, 0], [0, 0, 0], [1, 0, 0]]}
    - {at: 2, formation: [[1, 0, 0], [0, 1, 0], [0, 0, 0]], assign: optimal}
)");
  Mission m(s);
  EXPECT_FALSE(m.has_leader());
  EXPECT_FALSE(m.advance(0.5));
  EXPECT_TRUE(m.advance(1.0));
  EXPECT_EQ(m.slots()[0], 0);
  EXPECT_EQ(m.displacements()[0], Eigen::Vector3d(0, 1, 0));  // keep: quadcopter 0 takes slot 0's new place
  EXPECT_TRUE(m.advance(2.0));
  // Now at d = (0,1,0), (0,0,0), (1,0,0): the new slots hold exactly those places, so no one moves.
  EXPECT_EQ(m.displacements()[0], Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(m.displacements()[1], Eigen::Vector3d(0, 0, 0));
  EXPECT_EQ(m.displacements()[2], Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(m.slots()[0], 1);
  EXPECT_EQ(m.formation_event(), 1);
}

TEST(MissionKeys, ErrorsNameFileKeyAndProblem) {
  EXPECT_MISSION_ERROR("mission:\n  events:\n    - {at: 2, formation: [[0,0,0],[1,0,0],[0,1,0]]}\n    - {at: 1, formation: [[0,0,0],[1,0,0],[0,1,0]]}\n",
                       "mission.events[1].at: 1 is before mission.events[0].at (2): events must be in increasing time");
  EXPECT_MISSION_ERROR("mission:\n  events:\n    - {at: 1, formation: [[0,0,0],[1,0,0]]}\n",
                       "mission.events[0].formation: has 2 displacements but there are 3 quadcopters");
  EXPECT_MISSION_ERROR("mission:\n  events:\n    - {at: 1, formation: [[0,0,0],[1,0,0],[0.2,0.1,5]]}\n",
                       "mission.events[0].formation[2]: is 0.2236 m from formation[0], closer than controller.collision.safety_distance (0.5) in the x-y plane");
  EXPECT_MISSION_ERROR("mission:\n  leader: {informed: [0, 7]}\n", "mission.leader.informed[1]: 7 must be in [0, 2]");
  EXPECT_MISSION_ERROR("mission:\n  leader: {informed: [1, 1]}\n", "mission.leader.informed[1]: quadcopter 1 is listed twice");
  EXPECT_MISSION_ERROR("mission:\n  leader: {speed: .nan}\n", "mission.leader.speed");
  EXPECT_MISSION_ERROR("mission:\n  leader: {speed: 0}\n", "mission.leader.speed: 0 must be greater than 0");
  EXPECT_MISSION_ERROR("mission:\n  events:\n    - {at: 1, goal: [1, .nan, 1]}\n", "mission.events[0].goal");
  EXPECT_MISSION_ERROR("mission:\n  events:\n    - {at: 1, goal: [1, 1, 1]}\n",
                       "mission.events[0].goal: moves the leader, and there is none: give mission.leader");
  EXPECT_MISSION_ERROR("mission:\n  leader: {}\n  events:\n    - {at: 1, goal: [1, 1, 1], waypoints: [[1, 1, 1]]}\n",
                       "mission.events[0]: give exactly one of goal, waypoints or formation (got 2)");
  EXPECT_MISSION_ERROR("mission:\n  leader: {}\n  events:\n    - {at: 1, goal: [1, 1, 1], assign: optimal}\n",
                       "mission.events[0].assign: belongs to a formation event");
  EXPECT_MISSION_ERROR("mission:\n  leader: {}\n  events:\n    - {at: -1, goal: [1, 1, 1]}\n", "mission.events[0].at: -1 must not be negative");
  EXPECT_MISSION_ERROR("mission:\n  leader: {speeed: 1}\n", "unknown key 'speeed' (did you mean 'speed'?)");
  // A quadcopter that hears neither the leader nor anyone who does.
  Scenario s = parse("mission:\n  leader: {informed: [0]}\n");
  s.adjacency = Eigen::MatrixXi::Zero(3, 3);
  s.adjacency(1, 0) = 1;  // 1 hears 0, 0 hears 2, 2 hears nobody: 2 never hears of the leader
  s.adjacency(0, 2) = 1;
  try {
    validate_scenario(s);
    ADD_FAILURE() << "accepted";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("mission.leader.informed: quadcopters [2] hear neither the leader nor"), std::string::npos)
        << e.what();
  }
}

TEST(MissionKeys, WrittenAndReadBackAndAbsentWithoutAMission) {
  const Scenario a = parse(R"(mission:
  leader: {speed: 0.25, informed: [0, 2], gain: 2}
  events:
    - {at: 0, goal: [1, 1, 1]}
    - {at: 5, waypoints: [[2, 2, 1], [3, 2, 1]]}
    - {at: 9, formation: [[0, 0, 0], [0, 1, 0], [1, 0, 0]], assign: optimal}
)");
  const std::string y = write_scenario(a);
  const Scenario b = parse_scenario(y, "written.yaml");
  EXPECT_EQ(write_scenario(b), y);
  ASSERT_TRUE(b.mission.enabled && b.mission.has_leader);
  EXPECT_EQ(b.mission.leader.position, default_leader_position(a));  // the default, written explicitly
  EXPECT_EQ(b.mission.leader.informed, (std::vector<int>{0, 2}));
  ASSERT_EQ(b.mission.events.size(), 3u);
  EXPECT_EQ(b.mission.events[1].points.size(), 2u);
  EXPECT_EQ(b.mission.events[2].assign, MissionEvent::Assign::kOptimal);
  // No mission: nothing of it in the file (every existing scenario.yaml unchanged).
  EXPECT_EQ(write_scenario(parse("")).find("\nmission:"), std::string::npos);
}

// ---- flying missions -------------------------------------------------------------------------------

//! Eight quadcopters on a 2 x 4 grid, in formation from the start.
Scenario eight_in_formation(double noise, double duration) {
  std::string yaml = "name: hold\nseed: 5\ndt: 0.1\nduration: " + std::to_string(duration) + "\nagents:\n";
  for (int i = 0; i < 8; ++i) {
    const double x = 1.2 * (i % 4) - 1.8, y = 1.2 * (i / 4) - 0.6;
    yaml += "  - {position: [" + std::to_string(x) + ", " + std::to_string(y) + ", 1], displacement: [" + std::to_string(x) +
            ", " + std::to_string(y) + ", 0]}\n";
  }
  yaml += "graph: complete\ncontroller:\n  connectivity: {constraints: none}\nnoise: {position_stddev: " + std::to_string(noise) + "}\n";
  return parse_scenario(yaml, "hold.yaml");
}

//! RMS and largest distance [m] of the mean of x_i - d_i from `target` over a run.
std::pair<double, double> reference_point_error(const Scenario& s, const Trajectory& tr, const Eigen::Vector3d& target) {
  double sum = 0.0, worst = 0.0;
  for (int r = 0; r < tr.records(); ++r) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int i = 0; i < s.size(); ++i) mean += tr.x(r, i) - s.agents[i].displacement;
    const double e = (mean / s.size() - target).norm();
    sum += e * e;
    worst = std::max(worst, e);
  }
  return {std::sqrt(sum / tr.records()), worst};
}

// Issue 14's drift figure: eight quadcopters holding their formation for 60 s with 0.01 m noise.
// Without a leader the consensus point random-walks; with one (every quadcopter informed) the
// formation's reference point stays on it: RMS <= 0.05 m.
TEST(MissionFlight, ALeaderStopsTheCentroidDrift) {
  Scenario free = eight_in_formation(0.01, 60.0);
  const Eigen::Vector3d start = default_leader_position(free);
  Simulator a(free);
  const auto [free_rms, free_max] = reference_point_error(free, a.run(), start);
  Scenario led = free;
  led.mission.enabled = led.mission.has_leader = true;
  led.mission.leader.position = start;
  Simulator b(led);
  const auto [led_rms, led_max] = reference_point_error(led, b.run(), start);
  std::printf("reference point over 60 s, noise 0.01 m, 8 quadcopters: without a leader RMS %.4f m (max %.4f m), "
              "with one RMS %.4f m (max %.4f m)\n", free_rms, free_max, led_rms, led_max);
  EXPECT_LE(led_rms, 0.05);
  EXPECT_LT(led_rms, free_rms);
}

// A mission that changes nothing (`mission: {}`; a leader informing nobody) flies exactly the run
// without one: the same positions, bit for bit.
TEST(MissionFlight, AMissionThatChangesNothingFliesExactlyTheSameRun) {
  Scenario plain = eight_in_formation(0.01, 3.0);
  plain.agents[0].position.x() += 0.3;  // something to do
  Scenario empty = plain;
  empty.mission.enabled = true;
  Simulator a(plain), b(empty);
  const Trajectory& ta = a.run();
  const Trajectory& tb = b.run();
  ASSERT_EQ(ta.position.size(), tb.position.size());
  for (size_t q = 0; q < ta.position.size(); ++q) ASSERT_EQ(ta.position[q], tb.position[q]) << q;
  EXPECT_EQ(tb.mission.records(), tb.records());
}

//! A run of a shipped scenario, optionally in the other architecture.
struct Flown {
  Scenario scenario;
  Summary summary;
};
Flown fly(const std::string& file, Architecture architecture) {
  Flown f{load_scenario(scenario_file(file)), {}};
  f.scenario.controller.architecture = architecture;
  Simulator sim(f.scenario);
  f.summary = summarize(f.scenario, sim.run());
  return f;
}

//! [s] by when each event of a shipped mission scenario must be reached, counted from its `at`
//! (goals and waypoints: from the leader's arrival): docs/simulation.md, "Missions".
struct Bound {
  const char* file;
  double within;
};

// The shipped mission scenarios: no collision, no link beyond E at any step, in both
// architectures, and every event reached within the time the docs state.
TEST(MissionFlight, ShippedMissionsAreSafeAndReachEveryEventInTime) {
  const Bound bounds[] = {{"mission_square.yaml", 6.0}, {"mission_reshape.yaml", 10.0}, {"bebop_mission.yaml", 10.0}};
  for (const Bound& b : bounds)
    for (const Architecture arch : {Architecture::kDistributed, Architecture::kDecentralized}) {
      const Flown f = fly(b.file, arch);
      const Summary& s = f.summary;
      ASSERT_TRUE(s.mission.has_value()) << b.file;
      std::printf("%s (%s): min distance %.3f m, longest link %.3f m, collisions %d, violations %d, steady tracking "
                  "RMS %.4f max %.4f m\n", b.file, to_string(arch), s.min_agent_distance.value_or(-1), s.max_edge_distance.value_or(-1),
                  s.collisions, s.connectivity_violations, s.mission->steady_tracking.rms, s.mission->steady_tracking.max);
      EXPECT_EQ(s.collisions, 0) << b.file << " " << to_string(arch);
      EXPECT_EQ(s.connectivity_violations, 0) << b.file << " " << to_string(arch);
      Mission m(f.scenario);
      for (const auto& e : s.mission->events) {
        // The time the event is due: its `at`, or for the leader's path its arrival at the end.
        double due = e.at;
        const MissionEvent& ev = f.scenario.mission.events[e.index];
        if (ev.kind != MissionEvent::Kind::kFormation) {
          m.advance(ev.at);
          double t = ev.at;
          while (!m.arrived(t)) t += f.scenario.dt;
          due = t;
        }
        std::printf("  event %d %s at %.1f s: due %.1f, reached %s s, min distance %.3f m, longest link %.3f m\n", e.index,
                    e.kind.c_str(), e.at, due, e.reached_at ? std::to_string(*e.reached_at).c_str() : "never",
                    e.min_agent_distance.value_or(-1), e.max_edge_distance.value_or(-1));
        ASSERT_TRUE(e.reached_at.has_value()) << b.file << " " << to_string(arch) << " event " << e.index;
        EXPECT_LE(*e.reached_at - due, b.within) << b.file << " " << to_string(arch) << " event " << e.index;
      }
    }
}

// The square mission with the predefined reference (Eq. 33 extended, the leader's velocity fed
// forward) tracks as the dynamic one does; with only quadcopter 0 informed the others follow
// through the graph: safe, and the path's end is reached, behind the leader while it moves
// (not bounded: what docs/simulation.md reports).
TEST(MissionFlight, PredefinedReferenceTracksAndUninformedQuadcoptersFollowThroughTheGraph) {
  Scenario pre = load_scenario(scenario_file("mission_square.yaml"));
  pre.controller.reference = ReferenceKind::kPredefined;
  Scenario one = load_scenario(scenario_file("mission_square.yaml"));
  one.mission.leader.informed_all = false;
  one.mission.leader.informed = {0};
  for (Scenario* s : {&pre, &one}) {
    validate_scenario(*s);
    Simulator sim(*s);
    const Summary sum = summarize(*s, sim.run());
    ASSERT_TRUE(sum.mission.has_value());
    const auto& e = sum.mission->events.at(0);
    std::printf("%s: steady tracking RMS %.4f m, max %.4f m; reached %.1f s; min distance %.3f m, longest link %.3f m\n",
                s == &pre ? "predefined reference" : "only quadcopter 0 informed", sum.mission->steady_tracking.rms,
                sum.mission->steady_tracking.max, e.reached_at.value_or(-1), sum.min_agent_distance.value_or(-1),
                sum.max_edge_distance.value_or(-1));
    EXPECT_EQ(sum.collisions, 0);
    EXPECT_EQ(sum.connectivity_violations, 0);
    ASSERT_TRUE(e.reached_at.has_value());
    EXPECT_LE(*e.reached_at, 34.0 + (s == &pre ? 6.0 : 10.0));
    if (s == &pre) {
      EXPECT_LE(sum.mission->steady_tracking.rms, 0.05);
    }
  }
}

}  // namespace
}  // namespace fmpc::sim
