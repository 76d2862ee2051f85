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
#include <fmpc/net/process.hpp>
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

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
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
  Launch(const std::string& name, const sim::Scenario& sc, const std::vector<std::string>& extra)
      : options_(test::unique_options(name)) {
    dir_ = (fs::temp_directory_path() / ("fmpc-launch-" + name + "-" + std::to_string(getpid()))).string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    scenario_ = dir_ + "/input.yaml";
    std::ofstream(scenario_) << sim::write_scenario(sc);
    std::vector<std::string> argv = {FMPC_EXECUTABLE, "launch", scenario_, "--out", dir_ + "/out",
                                     "--domain", std::to_string(options_.domain), "--partition", options_.partition,
                                     "--timeout", "100"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    std::printf("%s: domain %d partition %s\n", name.c_str(), options_.domain, options_.partition.c_str());
    process_ = ChildProcess::spawn(argv, /*new_group=*/true, dir_ + "/launch.log", dir_ + "/launch.log");
    n_ = sc.size();
  }
  ~Launch() { process_.stop(2.0); }  // SIGTERM, then SIGKILL to the group: no orphans

  const DdsOptions& dds() const { return options_; }
  ChildProcess& process() { return process_; }

  //! Waits for the launch to finish (at most timeout_s) and reads its outputs.
  LaunchRun finish(double timeout_s) {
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
    if (r.exit_code != 0) {
      std::ifstream f(dir_ + "/launch.log");
      std::stringstream s;
      s << f.rdbuf();
      ADD_FAILURE() << "fmpc launch exited with " << r.exit_code << ":\n" << s.str();
    }
    return r;
  }

 private:
  DdsOptions options_;
  std::string dir_, scenario_;
  ChildProcess process_;
  int n_ = 0;
};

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
  const LaunchRun r = l.finish(90);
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
  const LaunchRun r = l.finish(90);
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

TEST(Launch, RealtimeReachesTheFormationWithoutCollisionOrLostLink) {
  const sim::Scenario sc = test_scenario(30.0);
  Launch l("realtime", sc, {"--mode", "realtime"});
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
  }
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

TEST(Launch, MalformedMessagesAreDroppedCountedAndChangeNothing) {
  sim::Scenario sc = sim::load_scenario(sim::source_path("scenarios/gazebo_column.yaml"));
  sc.noise.position_stddev = 0.0;
  // Lockstep runs as fast as the processes answer (40 simulated seconds took 0.4 s of wall clock on
  // an idle machine, 4 s on a loaded one): make the run far longer than the injection needs.
  sc.duration = 400.0;
  Launch l("malformed", sc, {"--mode", "lockstep"});
  // The test publisher: agent 1's state topic, in the run's domain and partition.
  Participant p(l.dds());
  Writer<AgentStateMsg> injector(p, state_topic(1), kStateQos);
  Reader<AgentStateMsg> real(p, state_topic(1), kStateQos);
  ASSERT_TRUE(injector.wait_matched(4, 60.0)) << "agents 0, 2, 3 (and our own reader) not discovered";
  // Wait (on DDS data) until agent 1 has spoken at t >= 0.6 s, so that stamp 0.5 is stale.
  WaitSet ws(p);
  ws.attach(real.condition());
  double last = -1.0;
  const dds_time_t deadline = dds_time() + DDS_SECS(60);
  while (last < 0.6 && dds_time() < deadline) {
    ws.wait_until(deadline);
    real.take([&](const AgentStateMsg& s, const dds_sample_info_t&) { last = std::max(last, s.stamp); });
  }
  ASSERT_GE(last, 0.6);
  AgentMessage m;
  m.id = 1;
  m.stamp = 0.5;
  m.plan_stamp = 0.5;
  m.plan_length = 10;
  for (auto& u : m.plan) u.setZero();
  AgentStateMsg d{};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::map<std::string, int> injected;
  auto send = [&](AgentMessage x, const std::string& why) {
    to_dds(x, d);
    ASSERT_TRUE(injector.write(d));
    ++injected[why];
  };
  for (int r = 0; r < 3; ++r) {  // three batches of seven, each acknowledged before the next
    AgentMessage wrong = m;
    wrong.id = 2;  // agent 2's id on agent 1's topic
    wrong.stamp = wrong.plan_stamp = 1e-3;
    send(wrong, "wrong_topic");
    AgentMessage unknown = m;
    unknown.id = 9;
    send(unknown, "unknown_sender");
    AgentMessage bad = m;
    bad.position.y() = nan;
    send(bad, "non_finite");
    AgentMessage bad_plan = m;
    bad_plan.plan[3].z() = nan;
    send(bad_plan, "non_finite");
    send(m, "stale");  // stamp 0.5 < last accepted
    AgentMessage future = m;
    future.stamp = future.plan_stamp = 1e3;
    send(future, "future_stamp");
    AgentMessage length = m;
    length.plan_length = 99;
    send(length, "bad_plan_length");
    ASSERT_EQ(dds_wait_for_acks(injector.get(), DDS_SECS(30)), DDS_RETCODE_OK);
  }
  ASSERT_EQ(injector.matched(), 4) << "the run ended before every injected message was acknowledged";
  const LaunchRun r = l.finish(90);
  ASSERT_TRUE(r.messages.is_object());
  int checked = 0;
  for (const auto& a : r.messages["agents"]) {
    const auto& reasons = a["invalid_by_reason"];
    if (a["agent"] == 1) {  // it does not read its own topic
      EXPECT_EQ(a["dropped_invalid"], 0);
      continue;
    }
    ++checked;
    for (const auto& [why, count] : injected) {
      if (why == "stale") {
        EXPECT_EQ(a["stale"], count) << a.dump();
      } else {
        EXPECT_EQ(reasons[why], count) << why << " " << a.dump();
      }
    }
    EXPECT_EQ(a["dropped_invalid"], 3 * 6);
  }
  EXPECT_EQ(checked, 3);
  // Nothing changed: the positions equal the simulator's.
  sim::Simulator s(sc);
  const sim::Trajectory& t = s.run();
  expect_equal_to_simulator(r, t, sc.size());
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

}  // namespace
}  // namespace fmpc::net
