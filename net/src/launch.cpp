// `fmpc launch`: the world and one agent process per controlled quadcopter, fault injection
// (--kill I@T, --restart-after S; --drop and --delay are passed on to the agents), and the
// outputs gathered into one folder. Every child dies with this process (PR_SET_PDEATHSIG) and is
// stopped and reaped on every exit path.
#include "runtime_common.hpp"
#include "signals.hpp"

#include <fmpc/net/dds.hpp>
#include <fmpc/net/process.hpp>
#include <fmpc/net/runtime.hpp>
#include <fmpc/net/security.hpp>
#include <fmpc/net/stats.hpp>
#include <fmpc/net/topics.hpp>
#include <fmpc/sim/metrics.hpp>

#include <nlohmann/json.hpp>

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fmpc::net {

namespace {

std::string num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

std::vector<std::string> runtime_args(const RuntimeOptions& o) {
  std::vector<std::string> a = {"--mode", to_string(o.mode), "--domain", std::to_string(o.dds.domain),
                                "--partition", o.dds.partition, "--speed", num(o.speed),
                                "--drop", num(o.drop), "--delay", num(o.delay * 1e3),
                                "--stale-after", num(o.stale_after), "--lost-after", num(o.lost_after),
                                "--lost-inflation", num(o.lost_inflation), "--cmd-timeout", num(o.cmd_timeout),
                                "--step-timeout", num(o.step_timeout), "--start-timeout", num(o.start_timeout),
                                "--neighbour-positions", o.neighbour_positions,
                                "--lease", num(o.dds.lease_duration), "--envelope-margin", num(o.envelope_margin),
                                "--quarantine", num(o.quarantine)};
  if (!o.dds.keystore.empty()) a.insert(a.end(), {"--secure", o.dds.keystore});
  if (o.dds.interface != "lo") a.insert(a.end(), {"--interface", o.dds.interface});
  if (!o.dds.peers.empty()) {
    std::string peers;
    for (const auto& q : o.dds.peers) {
      if (!peers.empty()) peers += ',';
      peers += q;
    }
    a.insert(a.end(), {"--peers", peers});
  }
  if (o.duration > 0) a.insert(a.end(), {"--duration", num(o.duration)});
  if (o.seed != 0) a.insert(a.end(), {"--seed", std::to_string(o.seed)});
  if (!o.dds.config.empty()) a.insert(a.end(), {"--dds-config", o.dds.config});
  return a;
}

//! A number for a message (4 significant digits).
std::string brief(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

//! agent<i> for the first run of agent i, agent<i>.<r> for its r-th restart.
std::string agent_tag(int i, int r) {
  std::string s = "agent";
  s += std::to_string(i);
  if (r > 0) {
    s += '.';
    s += std::to_string(r);
  }
  return s;
}

nlohmann::json read_json(const std::string& path) {
  std::ifstream f(path);
  if (!f) return nullptr;
  try {
    return nlohmann::json::parse(f);
  } catch (const std::exception&) {
    return nullptr;
  }
}

}  // namespace

int run_launch(const sim::Scenario& scenario_in, const LaunchOptions& lo_in) {
  LaunchOptions lo = lo_in;
  lo.runtime.validate();
  check_supported(scenario_in);
  const sim::Scenario sc = with_duration(scenario_in, lo.runtime);
  for (const auto& k : lo.kills)
    if (k.agent < 0 || k.agent >= sc.size() || !sc.agents[k.agent].controlled)
      throw std::invalid_argument("--kill: agent " + std::to_string(k.agent) + " is not a controlled quadcopter");
  // No partition unless asked for: a ROS 2 node on the same domain sees the run (docs/dds.md).
  const std::string exe = lo.executable.empty() ? self_executable() : lo.executable;
  const std::string logs = lo.out + "/logs";
  std::filesystem::create_directories(logs);
  for (const auto& e : std::filesystem::directory_iterator(logs)) std::filesystem::remove(e.path());
  const auto common = runtime_args(lo.runtime);

  Node node(in_enclave(lo.runtime.dds, kLauncherEnclave));  // SIGTERM / SIGINT: stop the children, then leave; poses: the simulated time
  const int watched = lo.kills.empty() ? 0 : lo.kills.front().agent;
  Reader<PoseMsg> clock(node.participant(), pose_topic(watched), kPoseQos);
  WaitSet& ws = node.waitset();
  ws.attach(clock.condition());

  std::vector<std::string> world_args = {exe, "world", lo.scenario_path, "--out", lo.out};
  world_args.insert(world_args.end(), common.begin(), common.end());
  ChildProcess world = ChildProcess::spawn(world_args, false, logs + "/world.log", logs + "/world.log");

  std::vector<ChildProcess> agents(sc.size());
  std::vector<int> runs(sc.size(), 0);
  auto start_agent = [&](int i) {
    const std::string tag = agent_tag(i, runs[i]);
    std::vector<std::string> a = {exe, "agent", lo.scenario_path, "--id", std::to_string(i), "--stats", logs + "/" + tag + ".json"};
    a.insert(a.end(), common.begin(), common.end());
    if (runs[i] > 0) a.push_back("--joining");  // a restart joins the run under way
    agents[i] = ChildProcess::spawn(a, false, logs + "/" + tag + ".log", logs + "/" + tag + ".log");
    ++runs[i];
  };
  for (int i = 0; i < sc.size(); ++i)
    if (sc.agents[i].controlled) start_agent(i);

  struct Pending {
    KillSpec kill;
    bool killed = false;
    double killed_at = 0.0;
    bool restarted = false;
    double restarted_at = 0.0;
  };
  std::vector<Pending> faults;
  for (const auto& k : lo.kills) faults.push_back({k});

  double t = -1.0;
  dds_instance_handle_t clock_writer = 0;
  bool timed_out = false, interrupted = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(lo.timeout);
  std::vector<std::string> problems;
  for (;;) {
    ws.wait(DDS_MSECS(100));
    const double t_before = t;
    // The launcher's clock follows the poses of the world it started (the first writer heard),
    // so that another writer on that topic cannot trigger the faults early.
    clock.take([&](const PoseMsg& p, const dds_sample_info_t& info) {
      if (clock_writer == 0) clock_writer = info.publication_handle;
      if (info.publication_handle == clock_writer && std::isfinite(p.stamp)) t = std::max(t, p.stamp);
    });
    if (t > t_before && lo.on_time) lo.on_time(t);
    if (world.wait(0.0)) break;
    if (detail::stop_requested()) {
      interrupted = true;
      break;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      timed_out = true;
      break;
    }
    for (auto& f : faults) {
      const int i = f.kill.agent;
      if (!f.killed && t >= f.kill.time - 1e-9) {
        agents[i].signal(SIGKILL);  // a crash: no goodbye to its peers
        agents[i].wait(-1);
        f.killed = true;
        f.killed_at = t;
      } else if (f.killed && !f.restarted && lo.restart_after >= 0 && t >= f.killed_at + lo.restart_after - 1e-9) {
        start_agent(i);
        f.restarted = true;
        f.restarted_at = t;
      }
    }
    for (int i = 0; i < sc.size(); ++i) {
      if (!agents[i].running() || agents[i].pid() <= 0) continue;
      if (agents[i].wait(0.0)) {
        bool expected = false;
        for (const auto& f : faults) expected = expected || (f.kill.agent == i && f.killed && !f.restarted);
        // The world's end of run (its poses unregistered) ends the agents too, before the world exits.
        if (agents[i].exit_code() == 0) {
          const nlohmann::json a = read_json(logs + "/" + agent_tag(i, runs[i] - 1) + ".json");
          expected = expected || (a.is_object() && a.value("exit_reason", "") == "pose_ended");
        }
        if (!expected) problems.push_back("agent " + std::to_string(i) + " exited with " + std::to_string(agents[i].exit_code()));
      }
    }
  }
  // Stop everyone that is left (agents write their statistics on SIGTERM), reap, no orphans.
  if (world.running()) world.stop(5.0);
  for (auto& a : agents)
    if (a.running()) a.stop(5.0);
  const int world_code = world.exit_code();
  if (timed_out) problems.push_back("timeout after " + num(lo.timeout) + " s");
  if (interrupted) problems.push_back("interrupted");
  if (world_code != 0) problems.push_back("world exited with " + std::to_string(world_code) + " (see " + logs + "/world.log)");

  // messages.json: every agent process's statistics, the world's, and totals.
  nlohmann::json m;
  m["mode"] = to_string(lo.runtime.mode);
  m["faults"] = {{"drop", lo.runtime.drop}, {"delay_ms", lo.runtime.delay * 1e3}};
  nlohmann::json kills = nlohmann::json::array();
  for (const auto& f : faults)
    kills.push_back({{"agent", f.kill.agent}, {"at", f.kill.time}, {"killed", f.killed}, {"killed_at", f.killed_at},
                     {"restarted", f.restarted}, {"restarted_at", f.restarted ? nlohmann::json(f.restarted_at) : nlohmann::json(nullptr)}});
  m["kills"] = kills;
  nlohmann::json list = nlohmann::json::array();
  std::int64_t sent = 0, received = 0, accepted = 0, invalid = 0, stale = 0, dropped = 0, missed = 0;
  LatencyHistogram latency;
  std::vector<double> cpu;
  for (int i = 0; i < sc.size(); ++i)
    for (int r = 0; r < runs[i]; ++r) {
      const std::string tag = agent_tag(i, r);
      nlohmann::json a = read_json(logs + "/" + tag + ".json");
      if (a.is_null()) continue;  // killed: no statistics
      a["run"] = r;
      sent += a["sent"]["state"].get<std::int64_t>();
      received += a["received"].get<std::int64_t>();
      accepted += a["accepted"].get<std::int64_t>();
      invalid += a["dropped_invalid"].get<std::int64_t>();
      stale += a["stale"].get<std::int64_t>();
      dropped += a["dropped_injected"].get<std::int64_t>();
      missed += a["missed_deadlines"].get<std::int64_t>();
      cpu.push_back(a["cpu_s"].get<double>());
      for (const auto& [b, c] : a["latency_bins"].items())
        latency.add_bin(std::stoi(b), c.get<std::int64_t>(), a["latency_us"]["max"].get<double>());
      a.erase("latency_bins");
      list.push_back(a);
    }
  m["agents"] = list;
  m["world"] = read_json(lo.out + "/world.json");
  m["totals"] = {{"sent", sent},
                 {"received", received},
                 {"accepted", accepted},
                 {"dropped_invalid", invalid},
                 {"stale", stale},
                 {"dropped_injected", dropped},
                 {"missed_deadlines", missed},
                 {"latency_us", {{"count", latency.count()}, {"p50", latency.quantile(0.5)}, {"p99", latency.quantile(0.99)}, {"max", latency.max()}}}};
  // The connectivity violations of the run (sim/metrics.cpp's count) without the edges of the
  // agents it killed: the positions from positions_exact.csv, summarized with those edges removed.
  auto violations_without_killed = [&] {
    sim::Scenario without = sc;
    for (const auto& f : faults)
      if (f.killed) {
        without.adjacency.row(f.kill.agent).setZero();
        without.adjacency.col(f.kill.agent).setZero();
      }
    sim::Trajectory tr;
    tr.agents = sc.size();
    std::ifstream in(lo.out + "/positions_exact.csv");
    std::string line;
    std::getline(in, line);  // header
    int step = 0, agent = 0;
    double x = 0, y = 0, z = 0;
    while (std::getline(in, line))
      if (std::sscanf(line.c_str(), "%d,%d,%lf,%lf,%lf", &step, &agent, &x, &y, &z) == 5) {
        if (agent == 0) {
          tr.step.push_back(step);
          tr.time.push_back(step * sc.dt);
        }
        tr.position.emplace_back(x, y, z);
        tr.command.emplace_back(Eigen::Vector3d::Zero());
        tr.status.push_back(sim::AgentStatus::kOptimal);
        tr.solve_us.push_back(0.0f);
      }
    if (tr.position.size() != static_cast<size_t>(tr.records()) * static_cast<size_t>(sc.size())) return -1;
    return sim::summarize(without, tr).connectivity_violations;
  };
  // The flight itself (docs/dds.md, "Exit codes"): a run that ended but failed is a failure too.
  const nlohmann::json summary = read_json(lo.out + "/summary.json");
  if (!summary.is_object()) {
    problems.push_back("no trajectory recorded (" + lo.out + "/summary.json missing)");
  } else {
    if (summary.value("collisions", 0) > 0)
      problems.push_back("collision: " + std::to_string(summary.value("collisions", 0)) +
                         " quadcopter-steps closer than D = " + brief(sc.controller.collision.safety_distance) + " m");
    // The links of a process the run killed are expected to stretch: counted without them.
    const int recount = faults.empty() ? -1 : violations_without_killed();
    const int stretched = recount >= 0 ? recount : summary.value("connectivity_violations", 0);
    if (stretched > 0)
      problems.push_back("connectivity: " + std::to_string(stretched) + " edge-steps farther than E = " +
                         brief(sc.controller.connectivity.max_distance) + " m" +
                         (recount >= 0 ? " (links of killed agents not counted)" : ""));
    if (!summary.contains("converged_step") || summary["converged_step"].is_null())
      problems.push_back("formation not reached: final formation error " + brief(summary.value("final_formation_error", -1.0)) +
                         " m > " + brief(sc.success.formation_tolerance) + " m at t = " + brief(summary.value("final_time", -1.0)) + " s");
  }
  auto killed = [&](int j) {
    for (const auto& f : faults)
      if (f.kill.agent == j && f.killed) return true;
    return false;
  };
  if (sc.controller.connectivity.constraints != ConstraintMode::kNone)
    for (const auto& a : list)
      for (const auto& e : a["lost_links"])
        if (!killed(e["neighbour"].get<int>()))  // a link to a process the run killed is expected to go
          problems.push_back("lost link: agent " + std::to_string(a["agent"].get<int>()) + " lost neighbour " +
                             std::to_string(e["neighbour"].get<int>()) + " at t = " + brief(e["lost_at"].get<double>()) + " s");
  for (const auto& f : faults)
    if (f.killed && !f.restarted)
      problems.push_back("agent " + std::to_string(f.kill.agent) + " killed at t = " + brief(f.killed_at) + " s and not restarted");
  m["problems"] = problems;
  m["success"] = problems.empty();
  sim::write_file_atomic(lo.out + "/messages.json", m.dump(2) + "\n");
  for (const auto& p : problems) std::fprintf(stderr, "fmpc launch: run failed: %s\n", p.c_str());
  return problems.empty() ? 0 : 1;
}

}  // namespace fmpc::net
