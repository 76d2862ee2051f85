// Multi-process tests of `fmpc launch` on loopback: the world and one agent process per
// quadcopter. Each run gets its own DDS domain and partition, a hard timeout (the launch process
// leads its own process group; the group is SIGKILLed if the run overstays or the test fails,
// and every child also dies with its parent through PR_SET_PDEATHSIG). No sleeps: the waits are
// on process exit (pidfd) and on DDS conditions.
//
// Oracles: lockstep positions against the in-process Simulator (to 1e-9); collisions, clearances
// and the formation error recomputed here from the full-precision positions; message counts
// against the exact numbers of malformed messages injected.
#include "test_support.hpp"

#include <fmpc/net/convert.hpp>
#include <fmpc/net/dds.hpp>
#include <fmpc/net/mission_command.hpp>
#include <fmpc/net/process.hpp>
#include <fmpc/net/security.hpp>
#include <fmpc/net/topics.hpp>
#include <fmpc/sim/metrics.hpp>
#include <fmpc/sim/paths.hpp>
#include <fmpc/sim/scenario.hpp>
#include <fmpc/sim/simulator.hpp>

#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/syscall.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace fmpc::net {
namespace {

namespace fs = std::filesystem;

struct LaunchRun {
  int exit_code = -1;
  std::string dir;
  nlohmann::json summary, messages;
  // positions[step][agent]
  std::vector<std::vector<Eigen::Vector3d>> x;
};

nlohmann::json read_json(const std::string& path) {
  std::ifstream f(path);
  if (!f) return nullptr;
  return nlohmann::json::parse(f, nullptr, false);
}

std::vector<std::vector<Eigen::Vector3d>> read_positions(const std::string& path, int n) {
  std::vector<std::vector<Eigen::Vector3d>> x;
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);  // header
  while (std::getline(f, line)) {
    int step = 0, agent = 0;
    double a = 0, b = 0, c = 0;
    if (std::sscanf(line.c_str(), "%d,%d,%lf,%lf,%lf", &step, &agent, &a, &b, &c) != 5) continue;
    if (static_cast<int>(x.size()) <= step) x.resize(step + 1, std::vector<Eigen::Vector3d>(n, Eigen::Vector3d::Constant(NAN)));
    x[step][agent] = {a, b, c};
  }
  return x;
}

//! A started `fmpc launch`; the destructor kills its whole process group if it is still running.
class Launch {
 public:
  //! partition: false runs in the default partition (isolated by its domain alone), as a user's does.
  Launch(const std::string& name, const sim::Scenario& sc, const std::vector<std::string>& extra, bool partition = true)
      : options_(test::unique_options(name)) {
    if (!partition) options_.partition.clear();
    dir_ = (fs::temp_directory_path() / ("fmpc-launch-" + name + "-" + std::to_string(getpid()))).string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    scenario_ = dir_ + "/input.yaml";
    std::ofstream(scenario_) << sim::write_scenario(sc);
    std::vector<std::string> argv = {FMPC_EXECUTABLE, "launch", scenario_, "--out", dir_ + "/out",
                                     "--domain", std::to_string(options_.domain), "--timeout", "100"};
    if (!options_.partition.empty()) argv.insert(argv.end(), {"--partition", options_.partition});
    argv.insert(argv.end(), extra.begin(), extra.end());
    std::printf("%s: domain %d partition %s\n", name.c_str(), options_.domain, options_.partition.c_str());
    process_ = ChildProcess::spawn(argv, /*new_group=*/true, dir_ + "/launch.log", dir_ + "/launch.log");
    n_ = sc.size();
  }
  ~Launch() { process_.stop(2.0); }  // SIGTERM, then SIGKILL to the group: no orphans

  const DdsOptions& dds() const { return options_; }
  ChildProcess& process() { return process_; }

  //! Waits for the launch to finish (at most timeout_s) and reads its outputs; the exit code must
  //! be `expected_exit` (0: the run succeeded; 1: it failed, the reasons in messages.json).
  static constexpr int kAnyExit = -100;  //!< finish(): any exit code will do
  LaunchRun finish(double timeout_s, int expected_exit = 0) {
    LaunchRun r;
    r.dir = dir_ + "/out";
    if (!process_.wait(timeout_s)) {
      ADD_FAILURE() << "fmpc launch did not finish within " << timeout_s << " s; log " << dir_ << "/launch.log";
      process_.stop(2.0);
      return r;
    }
    r.exit_code = process_.exit_code();
    r.summary = read_json(r.dir + "/summary.json");
    r.messages = read_json(r.dir + "/messages.json");
    r.x = read_positions(r.dir + "/positions_exact.csv", n_);
    if (expected_exit != kAnyExit && r.exit_code != expected_exit) {
      std::ifstream f(dir_ + "/launch.log");
      std::stringstream s;
      s << f.rdbuf();
      ADD_FAILURE() << "fmpc launch exited with " << r.exit_code << " (expected " << expected_exit << "):\n" << s.str();
    }
    return r;
  }

 private:
  DdsOptions options_;
  std::string dir_, scenario_;
  ChildProcess process_;
  int n_ = 0;
};

//! [m] how far a realtime run may stray from the path the simulator flies (measured 0.2-0.8 m on
//! gazebo_column on a quiet machine, up to 2.4 m under a load average of 15, the realtime start
//! and timing differing; the unprotected forged pose of issue 17 took a quadcopter 34 m away).
constexpr double kRealtimePathTolerance = 5.0;

//! The pid of the child of `parent` whose command line has `role` as its first argument (the
//! launcher's "world" or "agent"), or -1.
pid_t child_running(pid_t parent, const std::string& role) {
  std::ifstream f("/proc/" + std::to_string(parent) + "/task/" + std::to_string(parent) + "/children");
  for (pid_t c; f >> c;) {
    std::ifstream cmd("/proc/" + std::to_string(c) + "/cmdline");
    std::string exe, first;
    std::getline(cmd, exe, '\0');
    std::getline(cmd, first, '\0');
    if (first == role) return c;
  }
  return -1;
}

//! The launch's exact positions equal the in-process Simulator's step for step, to 1e-9 m (one
//! failure names the first step and agent that differ); returns the largest difference.
double expect_equal_to_simulator(const LaunchRun& r, const sim::Trajectory& t, int n) {
  if (static_cast<int>(r.x.size()) != t.records()) {
    ADD_FAILURE() << "launch recorded " << r.x.size() << " steps, the simulator " << t.records();
    return std::numeric_limits<double>::infinity();
  }
  double worst = 0.0;
  for (int k = 0; k < t.records(); ++k)
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d& got = r.x[static_cast<size_t>(k)][static_cast<size_t>(i)];
      // maxCoeff() may skip a NaN (Eigen's default NaN handling): finiteness is checked apart.
      const double d = got.allFinite() ? (got - t.x(k, i)).cwiseAbs().maxCoeff() : std::numeric_limits<double>::quiet_NaN();
      if (!(d <= 1e-9)) {
        ADD_FAILURE() << "step " << k << " agent " << i << ": " << d << " m from the simulator";
        return d;
      }
      worst = std::max(worst, d);
    }
  return worst;
}

//! The run failed (exit 1) and messages.json names `reason` among its problems, and nothing else.
void expect_failed_for(const LaunchRun& r, const std::string& reason) {
  ASSERT_TRUE(r.messages.is_object());
  EXPECT_FALSE(r.messages["success"].get<bool>());
  ASSERT_EQ(r.messages["problems"].size(), 1u) << r.messages["problems"].dump();
  EXPECT_NE(r.messages["problems"][0].get<std::string>().find(reason), std::string::npos) << r.messages["problems"].dump();
}

//! Smallest distance between two quadcopters over the run, among `who` (all if empty).
double min_pair_distance(const LaunchRun& r, const sim::Scenario& sc, const std::vector<int>& who = {}) {
  std::vector<int> ids = who;
  if (ids.empty())
    for (int i = 0; i < sc.size(); ++i) ids.push_back(i);
  double m = std::numeric_limits<double>::infinity();
  for (const auto& step : r.x)
    for (size_t a = 0; a < ids.size(); ++a)
      for (size_t b = a + 1; b < ids.size(); ++b) m = std::min(m, plane_distance(step[ids[a]], step[ids[b]], sc.planar()));
  return m;
}

double min_obstacle_clearance(const LaunchRun& r, const sim::Scenario& sc) {
  double m = std::numeric_limits<double>::infinity();
  for (const auto& step : r.x)
    for (const auto& x : step)
      for (const auto& o : sc.obstacles) m = std::min(m, clearance(o, x, sc.planar()));
  return m;
}

double final_formation_error(const LaunchRun& r, const sim::Scenario& sc) {
  return sim::formation_error(r.x.back(), sc.agents);
}

//! The four-quadcopter column scenario (Sec. 4.2) when the controller flies it safely in the
//! simulator with noise off; otherwise (a controller still in progress) four quadcopters widening
//! a square, which even a consensus law flies safely. Either way `duration` seconds at most,
//! stopping once settled.
sim::Scenario test_scenario(double duration, bool* column = nullptr) {
  sim::Scenario sc = sim::load_scenario(sim::source_path("scenarios/gazebo_column.yaml"));
  sc.noise.position_stddev = 0.0;
  sc.duration = duration;
  sc.success.stop_when_settled = true;
  {
    sim::Simulator s(sc);
    const auto summary = sim::summarize(sc, s.run());
    if (summary.success) {
      if (column) *column = true;
      std::printf("scenario: gazebo_column (the simulator flies it safely in %d steps)\n", summary.steps);
      return sc;
    }
  }
  if (column) *column = false;
  std::printf("scenario: widening square (the simulator does not fly gazebo_column safely yet)\n");
  sc.name = "widening square";
  sc.obstacles.clear();
  const double s0 = 1.0, s1 = 2.0;
  const std::vector<Eigen::Vector2d> corners = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
  for (int i = 0; i < 4; ++i) {
    sc.agents[i].position = {s0 * corners[i].x(), s0 * corners[i].y(), 1.0};
    sc.agents[i].displacement = {s1 * corners[i].x(), s1 * corners[i].y(), 0.0};
  }
  sc.controller.connectivity.max_distance = 6.0;
  sc.controller.collision.sensing_radius = 7.0;
  sim::validate_scenario(sc);
  return sc;
}

TEST(Launch, LockstepWithoutNoiseEqualsTheSimulatorStepForStep) {
  sim::Scenario sc = sim::load_scenario(sim::source_path("scenarios/gazebo_column.yaml"));
  sc.noise.position_stddev = 0.0;
  sc.duration = 4.0;  // 41 steps
  Launch l("lockstep", sc, {"--mode", "lockstep"});
  const LaunchRun r = l.finish(90);  // the column's formation is reached within the 4 s: exit 0
  EXPECT_TRUE(r.messages["success"].get<bool>());
  sim::Simulator s(sc);
  const sim::Trajectory& t = s.run();
  const double worst = expect_equal_to_simulator(r, t, sc.size());
  std::printf("largest position difference to the simulator: %.3g m\n", worst);
  EXPECT_EQ(r.messages["totals"]["dropped_invalid"], 0);
}

TEST(Launch, HoveringAnchorSharesItsZeroPlanFromTheFirstStepAsInProcess) {
  // Sec. 4.3.2's three Bebops, quadcopter 2 the uncontrolled anchor. In-process, the anchor's
  // message carries a zero plan from step 0 on; a controlled neighbour's carries none at step 0
  // (it has not planned yet). Oracle: the Simulator's observer sees, per (receiver, neighbour),
  // how many steps a message had no plan; each agent process reports the same count, and the
  // positions are equal step for step.
  sim::Scenario sc = sim::load_scenario(sim::source_path("scenarios/bebop_column.yaml"));
  sc.noise.position_stddev = 0.0;
  sc.duration = 2.0;  // 21 steps
  ASSERT_FALSE(sc.agents[2].controlled);
  std::map<std::pair<int, int>, int> planless;  // (receiver, sender) -> steps without a plan
  sim::SimulatorOptions so;
  so.threads = 1;
  so.observer = [&](int i, const StepInput& in) {
    for (const auto& m : in.messages) planless[{i, m.id}] += m.plan_length == 0 ? 1 : 0;
  };
  sim::Simulator s(sc, so);
  const sim::Trajectory& t = s.run();
  EXPECT_EQ((planless[{0, 2}]), 0) << "in-process the anchor always shares a (zero) plan";
  EXPECT_EQ((planless[{0, 1}]), 1) << "in-process a controlled neighbour has no plan at step 0 only";
  Launch l("anchor", sc, {"--mode", "lockstep"});
  const LaunchRun r = l.finish(90, 1);  // 2 s: the formation not reached, a failed run (exit 1)
  expect_failed_for(r, "formation not reached");
  ASSERT_TRUE(r.messages.is_object());
  int checked = 0;
  for (const auto& a : r.messages["agents"])
    for (const auto& nb : a["neighbours"]) {
      const int i = a["agent"].get<int>(), j = nb["id"].get<int>();
      EXPECT_EQ(nb["planless_steps"].get<int>(), (planless[{i, j}])) << "agent " << i << " neighbour " << j;
      ++checked;
    }
  EXPECT_EQ(checked, 4);  // 0 <- {1, 2}, 1 <- {0, 2}
  expect_equal_to_simulator(r, t, sc.size());
}

TEST(Launch, RigidBodyWorldInLockstepEqualsTheSimulatorStepForStep) {
  // `fmpc world` flying MuJoCo rigid bodies (issue 5's plant, dynamics: {model: mujoco}): the
  // Gazebo column at 5 m/s, noise off, until settled. Both sides are deterministic (the same
  // plant code, single-threaded physics, the same commands), so the positions must equal the
  // in-process Simulator's (what `fmpc run` flies) step for step; and the run itself must be
  // sane: formation reached, no pair closer than D, the column's clearance kept.
  sim::Scenario sc = sim::load_scenario(sim::source_path("scenarios/gazebo_column_mujoco.yaml"));
  ASSERT_EQ(sc.dynamics.model, "mujoco");
  sc.noise.position_stddev = 0.0;
  sc.duration = 12.0;
  sc.success.stop_when_settled = true;
  Launch l("mujoco", sc, {"--mode", "lockstep"});
  const LaunchRun r = l.finish(90);
  sim::Simulator s(sc);
  const sim::Trajectory& t = s.run();
  const double worst = expect_equal_to_simulator(r, t, sc.size());
  std::printf("rigid bodies: %d steps, largest position difference to the simulator %.3g m\n", t.records(), worst);
  const double D = sc.controller.collision.safety_distance;
  EXPECT_GE(min_pair_distance(r, sc), D);
  EXPECT_GE(min_obstacle_clearance(r, sc), D);
  EXPECT_LE(final_formation_error(r, sc), sc.success.formation_tolerance);
  EXPECT_LT(t.records(), sc.steps() + 1) << "expected to settle before the end";
  // The rigid-body plant's own record: one row per quadcopter per step.
  std::ifstream v(r.dir + "/vehicles.csv");
  int lines = 0;
  for (std::string line; std::getline(v, line);) ++lines;
  EXPECT_EQ(lines, 1 + t.records() * sc.size());
}

// Realtime, with the first attack: one pose on agent 1's topic stamped 1000 s ahead (it
// used to move agent 1's clock, so that it flew 34 m away). Every agent rejects it (its clock
// disagrees with the agent's, which no message can move) and ignores its writer.
TEST(Launch, RealtimeReachesTheFormationWithoutCollisionOrLostLinkDespiteAForgedFuturePose) {
  const sim::Scenario sc = test_scenario(30.0);
  Launch l("realtime", sc, {"--mode", "realtime"});
  {
    Participant p(l.dds());
    Reader<PoseMsg> pose(p, pose_topic(1), kPoseReaderQos);
    Writer<PoseMsg> forged(p, pose_topic(1), TopicQos{true, 4, true});  // both samples kept
    ASSERT_TRUE(forged.wait_matched(5, 60.0)) << "the agents (and our reader) not discovered";
    WaitSet ws(p);
    ws.attach(pose.condition());
    PoseMsg last{};
    const dds_time_t deadline = dds_time() + DDS_SECS(60);
    while (last.stamp < 1.0 && dds_time() < deadline) {  // the run is under way (every agent's clock runs)
      ws.wait_until(deadline);
      pose.take([&](const PoseMsg& q, const dds_sample_info_t&) { last = q; });
    }
    ASSERT_GE(last.stamp, 1.0);
    PoseMsg f = last;
    f.step = 10000;
    f.stamp = 1000.0;
    ASSERT_TRUE(forged.write(f) && forged.write(f));
    ASSERT_EQ(dds_wait_for_acks(forged.get(), DDS_SECS(30)), DDS_RETCODE_OK);
  }
  const LaunchRun r = l.finish(90);
  ASSERT_FALSE(r.x.empty());
  const double D = sc.controller.collision.safety_distance;
  EXPECT_GE(min_pair_distance(r, sc), D);
  if (!sc.obstacles.empty()) {
    EXPECT_GE(min_obstacle_clearance(r, sc), D);
  }
  EXPECT_LE(final_formation_error(r, sc), sc.success.formation_tolerance);
  for (const auto& a : r.messages["agents"]) {
    EXPECT_TRUE(a["lost_links"].empty()) << a.dump();
    EXPECT_EQ(a["dropped_invalid"], 0);
    EXPECT_EQ(a["poses"]["invalid_by_reason"]["stamp_window"], 1) << a.dump();
    EXPECT_EQ(a["poses"]["invalid_by_reason"]["quarantined"], 1) << a.dump();
    EXPECT_EQ(a["poses"]["dropped_invalid"], 2) << a.dump();
  }
  // Within its normal path: every position near the path the simulator flies (the polyline of
  // its positions; realtime starts later and differs in timing, not in where it goes).
  sim::Simulator sim(sc);
  const sim::Trajectory& t = sim.run();
  double worst = 0.0;
  for (int i = 0; i < sc.size(); ++i)
    for (const auto& step : r.x) {
      double nearest = std::numeric_limits<double>::infinity();
      for (int k = 0; k + 1 < t.records(); ++k) {
        const Eigen::Vector3d a = t.x(k, i), b = t.x(k + 1, i);
        const double len2 = (b - a).squaredNorm();
        const double u = len2 > 0 ? std::clamp((step[i] - a).dot(b - a) / len2, 0.0, 1.0) : 0.0;
        nearest = std::min(nearest, (step[i] - (a + u * (b - a))).norm());
      }
      worst = std::max(worst, nearest);
    }
  std::printf("realtime: largest distance to the simulator's path %.3f m\n", worst);
  EXPECT_LE(worst, kRealtimePathTolerance);
  std::printf("realtime: %zu steps, missed deadlines %lld, latency p50 %.0f us p99 %.0f us\n", r.x.size(),
              r.messages["totals"]["missed_deadlines"].get<long long>(),
              r.messages["totals"]["latency_us"]["p50"].get<double>(), r.messages["totals"]["latency_us"]["p99"].get<double>());
}

TEST(Launch, TwentyPercentLossAndHundredMillisecondDelayStillSafeAndConverged) {
  const sim::Scenario sc = test_scenario(40.0);
  Launch l("lossy", sc, {"--mode", "realtime", "--drop", "0.2", "--delay", "100"});
  const LaunchRun r = l.finish(100);
  ASSERT_FALSE(r.x.empty());
  const double D = sc.controller.collision.safety_distance;
  EXPECT_GE(min_pair_distance(r, sc), D);
  if (!sc.obstacles.empty()) {
    EXPECT_GE(min_obstacle_clearance(r, sc), D);
  }
  EXPECT_LE(final_formation_error(r, sc), sc.success.formation_tolerance);
  // The injected loss happened, at about the rate asked for.
  const auto& t = r.messages["totals"];
  const double accepted = t["accepted"].get<double>();
  const double dropped = t["dropped_injected"].get<double>();
  ASSERT_GT(accepted, 100);
  EXPECT_NEAR(dropped / accepted, 0.2, 0.06);
}

TEST(Launch, KilledAgentIsAvoidedAtItsLastPositionAndRejoinsWhenRestarted) {
  sim::Scenario sc = test_scenario(30.0);
  sc.success.stop_when_settled = false;  // the run must outlast the restart
  sc.duration = 12.0;
  // Agent 1 dies at t = 1 s; 3 s later it is started again and the formation completes.
  Launch l("kill", sc, {"--mode", "realtime", "--speed", "2", "--kill", "1@1", "--restart-after", "3"});
  const LaunchRun r = l.finish(90);
  ASSERT_FALSE(r.x.empty());
  const double D = sc.controller.collision.safety_distance;
  EXPECT_GE(min_pair_distance(r, sc, {0, 2, 3}), D) << "collision among the survivors";
  EXPECT_GE(min_pair_distance(r, sc), D) << "collision with the killed quadcopter";
  if (!sc.obstacles.empty()) {
    EXPECT_GE(min_obstacle_clearance(r, sc), D);
  }
  const auto& kills = r.messages["kills"];
  ASSERT_EQ(kills.size(), 1u);
  EXPECT_TRUE(kills[0]["killed"].get<bool>());
  EXPECT_TRUE(kills[0]["restarted"].get<bool>());
  // While dead, its vehicle hovered (once its last command timed out, 0.5 s by default): the
  // position did not change until the restart.
  const double cmd_timeout = 0.5;
  const int k0 = static_cast<int>(std::ceil((kills[0]["killed_at"].get<double>() + cmd_timeout) / sc.dt)) + 2;
  const int k1 = static_cast<int>(std::floor(kills[0]["restarted_at"].get<double>() / sc.dt)) - 1;
  ASSERT_LT(k1, static_cast<int>(r.x.size()));
  EXPECT_LE((r.x[k1][1] - r.x[k0][1]).norm(), 1e-12) << "a dead agent's vehicle must hold";
  // Its neighbours reported the lost link, and it came back.
  std::set<int> reported;
  for (const auto& a : r.messages["agents"])
    for (const auto& e : a["lost_links"])
      if (e["neighbour"] == 1) {
        reported.insert(a["agent"].get<int>());
        EXPECT_FALSE(e["back_at"].is_null()) << a.dump();
      }
  EXPECT_EQ(reported, (std::set<int>{0, 2, 3}));
  EXPECT_LE(final_formation_error(r, sc), sc.success.formation_tolerance) << "formation not completed after the restart";
}

// A hostile neighbour in plain mode (no DDS Security): malformed and physically impossible
// states, poses and commands on agent 1's topics, each case from a writer of its own, each sent
// twice. Oracles: every receiver counts each case's first sample by its reason and the second as
// `quarantined` (its writer is ignored for --quarantine, 2 s), a stale one twice as stale; and
// nothing changed: the positions equal the in-process simulator's step for step.
TEST(Launch, HostileMessagesAreRejectedCountedByReasonAndChangeNothing) {
  sim::Scenario sc = sim::load_scenario(sim::source_path("scenarios/gazebo_column.yaml"));
  sc.noise.position_stddev = 0.0;
  // Lockstep runs as fast as the processes answer (40 simulated seconds took 0.4 s of wall clock on
  // an idle machine, 4 s on a loaded one): make the run far longer than the injection needs.
  sc.duration = 400.0;
  // A lease far longer than the pause below (the world is stopped while the samples go in).
  Launch l("hostile", sc, {"--mode", "lockstep", "--lease", "30"});
  Participant p(l.dds());
  Reader<AgentStateMsg> real(p, state_topic(1), kStateQos);
  Reader<PoseMsg> real_pose(p, pose_topic(1), kPoseReaderQos);
  ASSERT_TRUE(real.wait_matched(1, 60.0)) << "agent 1 not discovered";
  // The command writers are matched by the world before it is paused.
  Writer<VelocityCommandMsg> cmd_fast(p, cmd_topic(1), kCmdQos), cmd_future(p, cmd_topic(1), kCmdQos);
  ASSERT_TRUE(cmd_fast.wait_matched(1, 60.0) && cmd_future.wait_matched(1, 60.0)) << "the world not discovered";
  // Wait (on DDS data) until agent 1 has spoken at t >= 0.6 s, so that stamp 0.5 is stale; then
  // pause the world (SIGSTOP): the run holds at its last pose, and "the current stamp" and "where
  // agent 1 is" stay what this test reads (to within the step the pause may have caught in flight).
  WaitSet ws(p);
  ws.attach(real.condition());
  ws.attach(real_pose.condition());
  AgentMessage last;
  last.stamp = -1.0;
  PoseMsg pose{};
  pose.stamp = -1.0;
  auto take = [&] {
    real.take([&](const AgentStateMsg& d, const dds_sample_info_t&) {
      if (d.stamp > last.stamp) from_dds(d, last);
    });
    real_pose.take([&](const PoseMsg& q, const dds_sample_info_t&) {
      if (q.stamp > pose.stamp) pose = q;
    });
  };
  dds_time_t deadline = dds_time() + DDS_SECS(60);
  while (last.stamp < 0.6 && dds_time() < deadline) {
    ws.wait_until(deadline);
    take();
  }
  ASSERT_GE(last.stamp, 0.6);
  const pid_t world_pid = child_running(l.process().pid(), "world");
  ASSERT_GT(world_pid, 0) << "the world process not found";
  ASSERT_EQ(::kill(world_pid, SIGSTOP), 0);
  struct Resume {  // the world goes on whatever happens below
    pid_t pid;
    ~Resume() { ::kill(pid, SIGCONT); }
  } resume{world_pid};
  take();
  deadline = dds_time() + DDS_SECS(30);
  while (last.stamp < pose.stamp - 1e-9 && dds_time() < deadline) {  // agent 1 answers the last pose
    ws.wait_until(deadline);
    take();
  }
  ASSERT_GE(last.stamp, pose.stamp - 1e-9);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double T = sc.dt;
  AgentMessage m;  // plausible apart from what each case changes: agent 1 at its last stamp + T
  m.id = 1;
  m.stamp = m.plan_stamp = last.stamp + T;
  m.position = last.position;
  m.plan_length = 10;
  for (auto& u : m.plan) u.setZero();
  struct Case {
    std::string reason;
    AgentMessage msg;
  };
  std::vector<Case> cases;
  auto add = [&](const std::string& reason, auto&& edit) {
    AgentMessage x = m;
    edit(x);
    cases.push_back({reason, x});
  };
  add("wrong_topic", [](AgentMessage& x) { x.id = 2; });  // agent 2's id on agent 1's topic
  add("unknown_sender", [](AgentMessage& x) { x.id = 9; });
  add("non_finite", [&](AgentMessage& x) { x.position.y() = nan; });
  add("non_finite", [&](AgentMessage& x) { x.plan[3].z() = nan; });
  add("future_stamp", [](AgentMessage& x) { x.stamp = x.plan_stamp = 1e3; });
  add("bad_plan_length", [](AgentMessage& x) { x.plan_length = 99; });
  // The "finite but absurd" cases at a current stamp: position, then a plan entry 1e300.
  add("out_of_bounds", [](AgentMessage& x) { x.position.x() = 1e300; });
  add("too_fast", [](AgentMessage& x) { x.plan[2].x() = 1e300; });
  // At agent 1's last stamp, 2 m from where it was: farther than flyable in no time.
  add("jump", [&](AgentMessage& x) {
    x.stamp = x.plan_stamp = last.stamp;
    x.position = last.position + Eigen::Vector3d(2.0, 0.0, 0.0);
  });
  add("stale", [](AgentMessage& x) { x.stamp = x.plan_stamp = 0.5; });
  std::map<std::string, int> expected;
  int quarantining = 0;
  std::vector<std::unique_ptr<Writer<AgentStateMsg>>> writers;
  AgentStateMsg d{};
  for (const auto& c : cases) {
    writers.push_back(std::make_unique<Writer<AgentStateMsg>>(p, state_topic(1), kStateQos));
    Writer<AgentStateMsg>& w = *writers.back();
    ASSERT_TRUE(w.wait_matched(4, 60.0)) << "agents 0, 2, 3 (and our own reader) not discovered";
    to_dds(c.msg, d);
    ASSERT_TRUE(w.write(d));
    ASSERT_TRUE(w.write(d));  // the same writer again: ignored (quarantined), or stale again
    ASSERT_EQ(dds_wait_for_acks(w.get(), DDS_SECS(30)), DDS_RETCODE_OK);
    if (c.reason == "stale") {
      expected["stale"] += 2;
    } else {
      expected[c.reason] += 1;
      ++quarantining;
    }
  }
  // Poses of quadcopter 1 (every agent reads them): the first case, one stamped 1000 s
  // ahead; and one at the current stamp 2 m from the measured position.
  // (A history of 4: with the world's depth 1 the second sample replaces the first in the writer.)
  const TopicQos deep{true, 4, true};
  Writer<PoseMsg> forged_future(p, pose_topic(1), deep), forged_jump(p, pose_topic(1), deep);
  ASSERT_TRUE(forged_future.wait_matched(5, 60.0) && forged_jump.wait_matched(5, 60.0)) << "agents 0-3 not discovered";
  PoseMsg fp = pose;
  fp.step = 10000;
  fp.stamp = 1000.0;
  ASSERT_TRUE(forged_future.write(fp) && forged_future.write(fp));
  PoseMsg jp = pose;
  jp.position.x += 2.0;
  ASSERT_TRUE(forged_jump.write(jp) && forged_jump.write(jp));
  ASSERT_EQ(dds_wait_for_acks(forged_future.get(), DDS_SECS(30)), DDS_RETCODE_OK);
  ASSERT_EQ(dds_wait_for_acks(forged_jump.get(), DDS_SECS(30)), DDS_RETCODE_OK);
  // Commands to vehicle 1 (the world reads them): 100 m/s now, and one for a step 1000 s ahead.
  VelocityCommandMsg c{};
  c.id = 1;
  c.step = pose.step;
  c.stamp = pose.stamp;
  c.velocity = {100.0, 0.0, 0.0};
  ASSERT_TRUE(cmd_fast.write(c) && cmd_fast.write(c));
  c.velocity = {0.5, 0.0, 0.0};
  c.step = 10000;
  c.stamp = 1000.0;
  ASSERT_TRUE(cmd_future.write(c) && cmd_future.write(c));
  ::kill(world_pid, SIGCONT);  // the world takes (and acknowledges) the commands once it runs again
  ASSERT_EQ(dds_wait_for_acks(cmd_fast.get(), DDS_SECS(30)), DDS_RETCODE_OK);
  ASSERT_EQ(dds_wait_for_acks(cmd_future.get(), DDS_SECS(30)), DDS_RETCODE_OK);
  ASSERT_EQ(writers.back()->matched(), 4) << "the run ended before every injected message was acknowledged";

  const LaunchRun r = l.finish(120);
  ASSERT_TRUE(r.messages.is_object());
  int checked = 0;
  for (const auto& a : r.messages["agents"]) {
    const auto& poses = a["poses"];
    EXPECT_EQ(poses["invalid_by_reason"]["future_stamp"], 1) << a.dump();
    EXPECT_EQ(poses["invalid_by_reason"]["jump"], 1) << a.dump();
    EXPECT_EQ(poses["invalid_by_reason"]["quarantined"], 2) << a.dump();
    EXPECT_EQ(poses["dropped_invalid"], 4) << a.dump();
    if (a["agent"] == 1) {  // it does not read its own state topic
      EXPECT_EQ(a["dropped_invalid"], 0);
      continue;
    }
    ++checked;
    const auto& reasons = a["invalid_by_reason"];
    for (const auto& [why, count] : expected) {
      if (why == "stale") {
        EXPECT_EQ(a["stale"], count) << a.dump();
      } else {
        EXPECT_EQ(reasons[why], count) << why << " " << a.dump();
      }
    }
    EXPECT_EQ(reasons["quarantined"], quarantining) << a.dump();
    EXPECT_EQ(a["dropped_invalid"], 2 * quarantining);
  }
  EXPECT_EQ(checked, 3);
  const auto& world = r.messages["world"];
  EXPECT_EQ(world["invalid_commands_by_reason"]["too_fast"], 1) << world.dump();
  EXPECT_EQ(world["invalid_commands_by_reason"]["future_stamp"], 1) << world.dump();
  EXPECT_EQ(world["invalid_commands_by_reason"]["quarantined"], 2) << world.dump();
  // Nothing changed: the positions equal the simulator's.
  sim::Simulator s(sc);
  const sim::Trajectory& t = s.run();
  expect_equal_to_simulator(r, t, sc.size());
}

//! The pose QoS with a reader history deep enough to keep a whole run's poses (an observer).
TopicQos PoseQosKeepingAll() { return {true, 1000, true}; }

//! A running net_probe (an outsider participant); stop() ends it and returns what it saw.
class Probe {
 public:
  Probe(const std::string& name, const DdsOptions& o, const std::string& keystore = "", const std::string& enclave = "")
      : out_((fs::temp_directory_path() / ("fmpc-probe-" + name + "-" + std::to_string(getpid()) + ".json")).string()) {
    fs::remove(out_);
    std::vector<std::string> argv = {FMPC_NET_PROBE, std::to_string(o.domain), o.partition, out_};
    if (!keystore.empty()) argv.insert(argv.end(), {keystore, enclave});
    process_ = ChildProcess::spawn(argv, false, out_ + ".log", out_ + ".log");
  }
  nlohmann::json stop() {
    process_.signal(SIGTERM);
    if (!process_.wait(30.0)) ADD_FAILURE() << "probe did not stop";
    std::ifstream f(out_);
    nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
    if (j.is_discarded()) {
      std::ifstream l(out_ + ".log");
      std::stringstream s;
      s << l.rdbuf();
      ADD_FAILURE() << "probe wrote nothing; its log:\n" << s.str();
    }
    return j;
  }

 private:
  std::string out_;
  ChildProcess process_;
};

// DDS Security (fmpc keys, --secure): the run flies exactly as in plain mode (lockstep equals the
// simulator), in the default partition (as a ROS 2 node would see it), and participants the test
// makes itself find out who can read and write its topics, watching for the whole run:
// - the commander's enclave (permitted to read every fmpc topic): reads every agent's states
//   (the control: discovery had time to happen);
// - a plain participant (no security): never matches a reader or a writer;
// - an authenticated participant (certificate from the swarm CA) whose permissions allow only
//   other topics: its own access control refuses to create fmpc readers and writers;
// - the same identity with permissions for every fmpc topic signed by its own CA (forged
//   permissions): it creates them, but no participant of the run ever matches them.
// (Each outsider writes on agent 2's state topic and reads agent 1's state and pose topics.)
// Each outsider also wrote a forged state; none reached an agent (no invalid message counted).
TEST(Launch, SecureModeRefusesOutsidersAndFliesAsPlainMode) {
  // 1500 lockstep steps (a few seconds): the window in which the commander, authenticating while
  // the agents do, reads the run, and the outsiders try to.
  sim::Scenario sc = test_scenario(150.0);
  sc.success.stop_when_settled = false;
  const std::string ks = (fs::temp_directory_path() / ("fmpc-keys-" + std::to_string(getpid()))).string();
  const std::string rogue = ks + "-rogue";
  fs::remove_all(ks);
  fs::remove_all(rogue);
  keys_init(ks);
  keys_add(ks, swarm_grants(sc.size(), {}));
  keys_add(ks, {{"/fmpc/intruder", {"rt/other/topic"}, {"rt/other/topic"}}});
  // The forger: its identity signed by the swarm CA, its permissions CA its own.
  keys_init(rogue);
  for (const char* f : {"public/identity_ca.cert.pem", "private/identity_ca.key.pem"}) fs::remove(rogue + "/" + f);
  fs::copy_file(ks + "/public/ca.cert.pem", rogue + "/public/identity_ca.cert.pem");
  fs::copy_file(ks + "/private/ca.key.pem", rogue + "/private/identity_ca.key.pem");
  keys_add(rogue, {{"/fmpc/intruder", {"rt/fmpc/*"}, {"rt/fmpc/*"}}});

  DdsOptions o = test::unique_options("secure");
  o.partition.clear();  // the default partition: isolation by the domain alone
  Probe plain("plain", o), unpermitted("unpermitted", o, ks, "/fmpc/intruder"), forged("forged", o, rogue, "/fmpc/intruder");
  DdsOptions commander = o;
  commander.keystore = ks;
  commander.enclave = kCommanderEnclave;
  Participant p(commander);
  std::vector<std::unique_ptr<Reader<AgentStateMsg>>> states;
  std::vector<std::unique_ptr<Reader<PoseMsg>>> poses;
  WaitSet ws(p);
  for (int i = 0; i < sc.size(); ++i) {
    states.push_back(std::make_unique<Reader<AgentStateMsg>>(p, state_topic(i), kStateQos));
    poses.push_back(std::make_unique<Reader<PoseMsg>>(p, pose_topic(i), PoseQosKeepingAll()));
    ws.attach(poses.back()->condition());
  }

  // With a configuration of the user's (--dds-config: the built-in loopback one as text), so that
  // the <Security> fragment's merge with it is what is tested here (net_hosts_test covers the
  // built-in configuration with --secure).
  DdsOptions builtin = o;
  builtin.keystore.clear();
  Launch l("secure", sc, {"--mode", "lockstep", "--secure", ks, "--dds-config", cyclone_config(builtin)}, /*partition=*/false);
  ASSERT_EQ(l.dds().domain, o.domain);
  // The commander follows every pose topic to its end: each must end with the world's unregister
  // (the instance not alive: a sample without data, or the state of the last pose) after its last
  // pose, and no pose after it.
  std::vector<double> last_pose(sc.size(), -1.0), ended_after(sc.size(), -2.0);
  auto take_poses = [&] {
    for (int i = 0; i < sc.size(); ++i)
      poses[i]->take([&](const PoseMsg& q, const dds_sample_info_t& info) {
                       last_pose[i] = std::max(last_pose[i], q.stamp);
                       // The end folded into the last pose (not taken before the unregister came).
                       if (info.instance_state != DDS_IST_ALIVE && ended_after[i] < -1.5) ended_after[i] = last_pose[i];
                     },
                     [&](const dds_sample_info_t& info) {
                       if (info.instance_state != DDS_IST_ALIVE && ended_after[i] < -1.5) ended_after[i] = last_pose[i];
                     });
  };
  const dds_time_t deadline = dds_time() + DDS_SECS(120);
  auto all_ended = [&] { return std::all_of(ended_after.begin(), ended_after.end(), [](double e) { return e > -1.5; }); };
  while (!all_ended() && dds_time() < deadline) {
    ws.wait_until(deadline);
    take_poses();
  }
  const LaunchRun r = l.finish(120);
  take_poses();
  int heard = 0;
  for (auto& reader : states) heard += reader->take([](const AgentStateMsg&, const dds_sample_info_t&) {}) > 0;
  EXPECT_EQ(heard, sc.size()) << "the commander (permitted) should have read every agent's states";
  for (int i = 0; i < sc.size(); ++i) {
    EXPECT_GT(ended_after[i], 0.0) << "quadcopter " << i << "'s pose topic did not end in-band";
    EXPECT_EQ(ended_after[i], last_pose[i]) << "quadcopter " << i << ": a pose after the end";
  }

  const nlohmann::json a = plain.stop(), b = unpermitted.stop(), c = forged.stop();
  std::printf("plain: %s\nunpermitted: %s\nforged permissions: %s\n", a.dump().c_str(), b.dump().c_str(), c.dump().c_str());
  for (const auto* j : {&a, &c}) {
    ASSERT_TRUE(j->is_object());
    EXPECT_TRUE((*j)["writer_created"].get<bool>() && (*j)["reader_created"].get<bool>());
    EXPECT_EQ((*j)["writer_matched_total"], 0) << "an outsider's writer was matched";
    EXPECT_EQ((*j)["reader_matched_total"], 0) << "an outsider's reader was matched";
    EXPECT_EQ((*j)["pose_reader_matched_total"], 0);
    EXPECT_EQ((*j)["states_received"], 0);
    EXPECT_EQ((*j)["poses_received"], 0);
  }
  ASSERT_TRUE(b.is_object());
  EXPECT_FALSE(b["writer_created"].get<bool>()) << "permissions for other topics only";
  EXPECT_FALSE(b["reader_created"].get<bool>());
  EXPECT_FALSE(b["pose_reader_created"].get<bool>());
  ASSERT_TRUE(r.messages.is_object());
  EXPECT_EQ(r.messages["totals"]["dropped_invalid"], 0);
  for (const auto& agent : r.messages["agents"]) EXPECT_EQ(agent["poses"]["dropped_invalid"], 0);
  sim::Simulator s(sc);
  const sim::Trajectory& t = s.run();
  const double worst = expect_equal_to_simulator(r, t, sc.size());
  std::printf("secure: %zu steps, largest position difference to the simulator %.3g m\n", r.x.size(), worst);
  fs::remove_all(ks);
  fs::remove_all(rogue);
}

// Exit codes: a run in which an agent died and was not restarted failed (exit 1) and says so;
// its neighbours' lost links to the dead agent are expected and not reasons of their own.
TEST(Launch, AnAgentKilledAndNotRestartedFailsTheRunWithThatReason) {
  sim::Scenario sc = sim::load_scenario(sim::source_path("scenarios/gazebo_column.yaml"));
  sc.noise.position_stddev = 0.0;
  sc.duration = 4.0;
  Launch l("killed", sc, {"--mode", "lockstep", "--kill", "1@0.5"});
  const LaunchRun r = l.finish(90, 1);
  ASSERT_TRUE(r.messages.is_object());
  EXPECT_FALSE(r.messages["success"].get<bool>());
  bool named = false;
  for (const auto& p : r.messages["problems"]) {
    const std::string why = p.get<std::string>();
    // (At the launcher's clock when it struck: at or after 0.5 s.)
    named = named || (why.rfind("agent 1 killed at t = ", 0) == 0 && why.find("and not restarted") != std::string::npos);
    EXPECT_EQ(why.find("lost link"), std::string::npos) << why;
  }
  EXPECT_TRUE(named) << r.messages["problems"].dump();
  int reported = 0;  // the lost links did happen
  for (const auto& a : r.messages["agents"]) reported += static_cast<int>(a["lost_links"].size());
  EXPECT_GT(reported, 0);
}

TEST(Launch, ChildrenDieWithTheLauncherEvenOnSigkill) {
  sim::Scenario sc = sim::load_scenario(sim::source_path("scenarios/gazebo_column.yaml"));
  sc.duration = 600.0;
  Launch l("orphans", sc, {"--mode", "lockstep"});
  // Wait (on DDS data) until every agent has published a state: all processes are up.
  Participant p(l.dds());
  std::vector<std::unique_ptr<Reader<AgentStateMsg>>> states;
  WaitSet ws(p);
  for (int i = 0; i < sc.size(); ++i) {
    states.push_back(std::make_unique<Reader<AgentStateMsg>>(p, state_topic(i), kStateQos));
    ws.attach(states.back()->condition());
  }
  std::vector<bool> heard(sc.size(), false);
  const dds_time_t deadline = dds_time() + DDS_SECS(60);
  auto all = [&] { return std::all_of(heard.begin(), heard.end(), [](bool b) { return b; }); };
  while (!all() && dds_time() < deadline) {
    ws.wait_until(deadline);
    for (int i = 0; i < sc.size(); ++i) states[i]->take([&](const AgentStateMsg&, const dds_sample_info_t&) { heard[i] = true; });
  }
  ASSERT_TRUE(all()) << "not every agent came up";
  // The launcher's children (world + 4 agents), each watched through a pidfd.
  const pid_t launcher = l.process().pid();
  std::ifstream f("/proc/" + std::to_string(launcher) + "/task/" + std::to_string(launcher) + "/children");
  std::vector<int> fds;
  for (pid_t c; f >> c;) {
    const int fd = static_cast<int>(syscall(SYS_pidfd_open, c, 0));
    if (fd >= 0) fds.push_back(fd);
  }
  ASSERT_EQ(fds.size(), 5u) << "expected the world and four agents as the launcher's children";
  ::kill(launcher, SIGKILL);  // the launcher alone, as a crash would
  ASSERT_TRUE(l.process().wait(10.0));
  // Every child must go within 10 s (PR_SET_PDEATHSIG): wait on their pidfds, no polling loop.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  size_t gone = 0;
  std::vector<pollfd> pfds;
  for (int fd : fds) pfds.push_back({fd, POLLIN, 0});
  while (gone < pfds.size() && std::chrono::steady_clock::now() < until) {
    const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now()).count());
    if (poll(pfds.data(), pfds.size(), std::max(left, 1)) <= 0) break;
    gone = 0;
    for (auto& q : pfds) {
      if (q.revents & POLLIN) q.fd = -q.fd - 1;  // done: ignore from now on
      if (q.fd < 0) ++gone;
    }
  }
  for (auto& q : pfds) close(q.fd < 0 ? -q.fd - 1 : q.fd);
  EXPECT_EQ(gone, fds.size()) << "children outlived their launcher";
}

// ---- missions (issue 14) -----------------------------------------------------------------------

//! Four quadcopters of the widening square with a leader: a goal at 0.5 s and a formation change
//! with reassignment at 1.5 s (the scenario's own events), noise off.
sim::Scenario mission_scenario(double duration) {
  sim::Scenario sc = sim::load_scenario(sim::source_path("scenarios/mission_square.yaml"));
  sc.noise.position_stddev = 0.0;
  sc.duration = duration;
  sc.mission.events.clear();
  sim::MissionEvent goal;
  goal.at = 0.5;
  goal.kind = sim::MissionEvent::Kind::kGoal;
  goal.points = {Eigen::Vector3d(1.0, 0.5, 1.0)};
  sim::MissionEvent reshape;
  reshape.at = 1.5;
  reshape.kind = sim::MissionEvent::Kind::kFormation;
  reshape.assign = sim::MissionEvent::Assign::kOptimal;
  reshape.formation = {{0.75, 0.75, 0}, {-0.75, 0.75, 0}, {-0.75, -0.75, 0}, {0.75, -0.75, 0}};  // the square turned by 90 deg
  sc.mission.events = {goal, reshape};
  sim::validate_scenario(sc);
  return sc;
}

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Oracle: the in-process Simulator. A mission with a leader, a goal and a formation change with
// `assign: optimal` flies through `fmpc launch` in lockstep exactly as `fmpc run` does: the same
// positions step for step, the same mission.csv (leader, events, slots).
TEST(LaunchMission, LockstepEqualsTheSimulatorStepForStep) {
  const sim::Scenario sc = mission_scenario(6.0);
  sim::Simulator s(sc);
  const sim::Trajectory& t = s.run();
  const sim::Summary summary = sim::summarize(sc, t);
  Launch l("mission", sc, {"--mode", "lockstep"});
  const LaunchRun r = l.finish(90, summary.success ? 0 : 1);
  const double worst = expect_equal_to_simulator(r, t, sc.size());
  std::printf("mission in lockstep: largest position difference to the simulator %.3g m\n", worst);
  EXPECT_EQ(read_text(r.dir + "/mission.csv"), sim::mission_csv(t));
  ASSERT_TRUE(r.summary.is_object());
  EXPECT_EQ(r.summary["mission"]["events"].size(), 2u);
}

// A live command over rt/fmpc/mission in realtime: `fmpc command --goal` (its own process, the
// same domain and partition options as the launch) after one malformed command from a writer of
// this test's. Oracles: every agent and the world count the malformed one as dropped and the
// real one as accepted; each agent's first command computed with the goal left within two
// periods of the command's source timestamp; the leader ends at the goal (mission.csv).
TEST(LaunchMission, RealtimeCommandTakesEffectWithinTwoPeriodsAndMalformedOnesAreDropped) {
  sim::Scenario sc = mission_scenario(6.0);
  sc.mission.events.clear();  // the leader holds until told
  sc.success.stop_when_settled = false;
  Launch l("command", sc, {"--mode", "realtime"});
  const int readers = sc.size() + 1;  // the agents and the world
  {
    Participant p(l.dds());
    Writer<MissionCommandMsg> bad(p, mission_topic(), kMissionQos);
    ASSERT_TRUE(bad.wait_matched(readers, 60.0)) << "the agents and the world not discovered";
    MissionCommandMsg m{};
    m.at = -1.0;
    m.kind = 7;  // no such kind
    m.point_count = 1;
    ASSERT_TRUE(bad.write(m));
    ASSERT_EQ(dds_wait_for_acks(bad.get(), DDS_SECS(30)), DDS_RETCODE_OK);
  }
  std::vector<std::string> argv = {FMPC_EXECUTABLE, "command", "--goal", "1.5,0.5,1", "--readers", std::to_string(readers),
                                   "--domain", std::to_string(l.dds().domain), "--partition", l.dds().partition};
  ChildProcess cmd = ChildProcess::spawn(argv, /*new_group=*/false, "/dev/null", "/dev/null");
  ASSERT_TRUE(cmd.wait(60.0)) << "fmpc command did not finish";
  EXPECT_EQ(cmd.exit_code(), 0);
  const LaunchRun r = l.finish(90, Launch::kAnyExit);  // exit code: whatever the formation did in 6 s
  ASSERT_TRUE(r.messages.is_object());
  const double limit_ms = 2.0 * sc.dt * 1e3;
  int agents = 0;
  for (const auto& a : r.messages["agents"]) {
    const auto& mc = a["mission_commands"];
    EXPECT_EQ(mc["accepted"], 1) << a.dump();
    EXPECT_EQ(mc["dropped_invalid"], 1) << a.dump();
    EXPECT_EQ(mc["invalid_by_reason"]["malformed"], 1) << a.dump();
    ASSERT_FALSE(mc["effect_ms_max"].is_null()) << a.dump();
    // Two periods on the swarm's clock: at the first step after the command's source time, or the
    // one after (it arrived once that step had begun). The wall-clock delay is printed: it is
    // within two periods too on a quiet machine (105-108 ms measured), more when the agents run
    // late under load.
    std::printf("agent %d: the command took effect %.1f ms after it was sent, %d step(s) after the agreed one "
                "(two periods: %.0f ms, 1 step)\n", a["agent"].get<int>(), mc["effect_ms_max"].get<double>(),
                mc["effect_late_steps_max"].get<int>(), limit_ms);
    EXPECT_LE(mc["effect_late_steps_max"].get<int>(), 1);
    ++agents;
  }
  EXPECT_EQ(agents, sc.size());
  EXPECT_EQ(r.messages["world"]["mission_commands"]["accepted"], 1);
  EXPECT_EQ(r.messages["world"]["mission_commands"]["dropped_invalid"], 1);
  const std::string csv = read_text(r.dir + "/mission.csv");
  const size_t last = csv.rfind('\n', csv.size() - 2);
  ASSERT_NE(last, std::string::npos);
  EXPECT_NE(csv.find(",1.500000,0.500000,1.000000,0,", last), std::string::npos) << "the leader's last row: " << csv.substr(last);
}

// DDS Security: `fmpc command --secure` publishes as the commander, whose permissions grant
// rt/fmpc/mission, and every agent and the world (permitted to subscribe) obey; a participant of
// the swarm CA whose permissions lack the topic cannot even create a writer for it.
TEST(LaunchMission, SecureCommandFromTheCommanderIsObeyedAndNoOneElseMayWrite) {
  sim::Scenario sc = mission_scenario(5.0);
  sc.mission.events.clear();
  sc.success.stop_when_settled = false;
  const std::string ks = (fs::temp_directory_path() / ("fmpc-mkeys-" + std::to_string(getpid()))).string();
  fs::remove_all(ks);
  keys_init(ks);
  keys_add(ks, swarm_grants(sc.size(), {}));
  keys_add(ks, {{"/fmpc/intruder", {"rt/other/topic"}, {"rt/other/topic"}}});
  Launch l("mcsecure", sc, {"--mode", "realtime", "--secure", ks});
  {
    DdsOptions o = l.dds();
    o.keystore = ks;
    o.enclave = "/fmpc/intruder";
    Participant intruder(o);
    EXPECT_THROW(Writer<MissionCommandMsg>(intruder, mission_topic(), kMissionQos), std::exception)
        << "a participant without the permission created a mission writer";
  }
  std::vector<std::string> argv = {FMPC_EXECUTABLE, "command", "--goal", "1.5,0.5,1", "--readers", std::to_string(sc.size() + 1),
                                   "--domain", std::to_string(l.dds().domain), "--partition", l.dds().partition, "--secure", ks};
  ChildProcess cmd = ChildProcess::spawn(argv, /*new_group=*/false, "/dev/null", "/dev/null");
  ASSERT_TRUE(cmd.wait(90.0)) << "fmpc command did not finish";
  EXPECT_EQ(cmd.exit_code(), 0);
  const LaunchRun r = l.finish(90, Launch::kAnyExit);
  ASSERT_TRUE(r.messages.is_object());
  for (const auto& a : r.messages["agents"]) EXPECT_EQ(a["mission_commands"]["accepted"], 1) << a.dump();
  EXPECT_EQ(r.messages["world"]["mission_commands"]["accepted"], 1);
  fs::remove_all(ks);
}

}  // namespace
}  // namespace fmpc::net
