// fmpc agent | world | launch | bench dds: the DDS deployment (net/, docs/dds.md).
#include "args.hpp"
#include "commands.hpp"

#include <cstdio>

#if defined(FMPC_NET_RUNTIME)
#include <fmpc/net/mission_command.hpp>
#include <fmpc/net/runtime.hpp>
#include <fmpc/net/security.hpp>
#include <fmpc/net/stats.hpp>
#include <fmpc/sim/metrics.hpp>
#include <fmpc/sim/mission.hpp>
#include <fmpc/sim/scenario.hpp>

#include <nlohmann/json.hpp>

#include <signal.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <memory>
#include <fstream>
#include <numbers>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace fmpc::app {

namespace {

const std::set<std::string> kRuntimeOptions = {
    "--mode", "--domain", "--partition", "--dds-config", "--speed", "--duration", "--drop", "--delay",
    "--stale-after", "--lost-after", "--lost-inflation", "--cmd-timeout", "--step-timeout", "--start-timeout",
    "--neighbour-positions", "--lease", "--seed", "--secure", "--envelope-margin", "--quarantine",
    "--interface", "--peers"};

std::set<std::string> with(std::set<std::string> s, std::initializer_list<std::string> more) {
  s.insert(more);
  return s;
}

//! The DDS options every DDS command shares (--domain, --partition, --dds-config, --lease,
//! --interface, --peers, --secure), over the environment's.
net::DdsOptions dds_options(const ArgParser& p) {
  net::DdsOptions d;
  d.domain = static_cast<int>(p.integer("--domain", 0));
  d.partition = p.value("--partition").value_or("");
  d.config = p.value("--dds-config").value_or("");
  d = net::with_environment(d);
  d.lease_duration = p.number("--lease", d.lease_duration);
  d.interface = p.value("--interface").value_or(d.interface);
  if (const auto peers = p.value("--peers")) {
    std::string item;
    for (char c : *peers + ",") {
      if (c != ',') {
        item += c;
      } else if (!item.empty()) {
        d.peers.push_back(item);
        item.clear();
      }
    }
  }
  d.keystore = p.value("--secure").value_or("");
  if (p.value("--secure") && d.keystore.empty()) throw std::invalid_argument("--secure: needs a keystore directory");
  return d;
}

net::RuntimeOptions runtime_options(const ArgParser& p) {
  net::RuntimeOptions o;
  if (const auto m = p.value("--mode")) o.mode = net::parse_mode(*m);
  o.dds = dds_options(p);
  o.envelope_margin = p.number("--envelope-margin", o.envelope_margin);
  o.quarantine = p.number("--quarantine", o.quarantine);
  o.speed = p.number("--speed", o.speed);
  o.duration = p.number("--duration", -1.0);
  o.drop = p.number("--drop", 0.0);
  o.delay = p.number("--delay", 0.0) * 1e-3;
  o.stale_after = p.number("--stale-after", o.stale_after);
  o.lost_after = p.number("--lost-after", o.lost_after);
  o.lost_inflation = p.number("--lost-inflation", o.lost_inflation);
  o.cmd_timeout = p.number("--cmd-timeout", o.cmd_timeout);
  o.step_timeout = p.number("--step-timeout", o.step_timeout);
  o.start_timeout = p.number("--start-timeout", o.start_timeout);
  o.neighbour_positions = p.value("--neighbour-positions").value_or(o.neighbour_positions);
  const long seed = p.integer("--seed", 0);
  if (seed < 0) throw std::invalid_argument("--seed: " + std::to_string(seed) + " must be >= 0");
  o.seed = static_cast<std::uint64_t>(seed);
  o.validate();
  return o;
}

const std::string& scenario_path(const ArgParser& p, const char* command) {
  if (p.positionals().size() != 1)
    throw std::invalid_argument(std::string("usage: fmpc ") + command + " SCENARIO [options] (see docs/dds.md)");
  return p.positionals()[0];
}

}  // namespace

int cmd_agent(const Args& args) {
  const ArgParser p(args, with(kRuntimeOptions, {"--id", "--stats"}), {"--joining"});
  const auto sc = sim::load_scenario(scenario_path(p, "agent"));
  if (!p.value("--id")) throw std::invalid_argument("--id I is required");
  net::RuntimeOptions o = runtime_options(p);
  o.stats = p.value("--stats").value_or("");
  o.joining = p.flag("--joining");
  return net::run_agent(sc, static_cast<int>(p.integer("--id", -1)), o);
}

int cmd_world(const Args& args) {
  const ArgParser p(args, with(kRuntimeOptions, {"--out"}), {});
  const auto sc = sim::load_scenario(scenario_path(p, "world"));
  net::RuntimeOptions o = runtime_options(p);
  o.out = p.value("--out").value_or("out/world");
  return net::run_world(sc, o);
}

namespace {

net::KillSpec parse_kill(const std::string& s) {
  const auto at = s.find('@');
  try {
    if (at == std::string::npos) throw std::invalid_argument("");
    size_t used = 0;
    net::KillSpec k;
    k.agent = std::stoi(s.substr(0, at), &used);
    if (used != at) throw std::invalid_argument("");
    const std::string t = s.substr(at + 1);
    k.time = std::stod(t, &used);
    if (used != t.size() || !(k.time >= 0) || !std::isfinite(k.time)) throw std::invalid_argument("");
    return k;
  } catch (const std::exception&) {
    throw std::invalid_argument("--kill: '" + s + "' must be AGENT@TIME, for example 2@5.5");
  }
}

void print_launch_summary(const std::string& out) {
  std::ifstream sf(out + "/summary.json"), mf(out + "/messages.json");
  if (!sf || !mf) return;
  const auto s = nlohmann::json::parse(sf, nullptr, false);
  const auto m = nlohmann::json::parse(mf, nullptr, false);
  if (s.is_discarded() || m.is_discarded()) return;
  const auto& t = m["totals"];
  std::printf("launch: %s, %d steps, success %s, final formation error %.4f m, collisions %d\n",
              m["mode"].get<std::string>().c_str(), s.value("steps", 0), s.value("success", false) ? "yes" : "no",
              s.value("final_formation_error", 0.0), s.value("collisions", 0));
  std::printf("messages: sent %lld, received %lld, accepted %lld, invalid %lld, stale %lld, dropped (injected) %lld, "
              "latency p50 %.0f us p99 %.0f us, missed deadlines %lld\n",
              t["sent"].get<long long>(), t["received"].get<long long>(), t["accepted"].get<long long>(),
              t["dropped_invalid"].get<long long>(), t["stale"].get<long long>(), t["dropped_injected"].get<long long>(),
              t["latency_us"]["p50"].get<double>(), t["latency_us"]["p99"].get<double>(),
              t["missed_deadlines"].get<long long>());
  if (m["world"].is_object() && m["mode"] == "realtime")
    std::printf("vehicles: %lld vehicle-ticks without the answer to the previous pose (flown on the plan), %lld hovering\n",
                m["world"].value("unanswered_vehicle_ticks", 0LL), m["world"].value("held_vehicle_steps", 0LL));
  std::printf("outputs in %s (trajectory.csv, summary.json, messages.json, logs/)\n", out.c_str());
}

}  // namespace

int cmd_launch(const Args& args) {
  const ArgParser p(args, with(kRuntimeOptions, {"--out", "--kill", "--restart-after", "--timeout"}), {});
  net::LaunchOptions lo;
  lo.scenario_path = scenario_path(p, "launch");
  const auto sc = sim::load_scenario(lo.scenario_path);
  lo.runtime = runtime_options(p);
  lo.out = p.value("--out").value_or("out/launch");
  for (const auto& k : p.values("--kill")) lo.kills.push_back(parse_kill(k));
  lo.restart_after = p.number("--restart-after", -1.0);
  if (p.value("--restart-after") && !(lo.restart_after >= 0))
    throw std::invalid_argument("--restart-after: must be >= 0");
  lo.timeout = p.number("--timeout", lo.timeout);
  const int rc = net::run_launch(sc, lo);
  print_launch_summary(lo.out);
  return rc;
}

namespace {

//! The scheduler's own share of the wake-up lateness, measured beside the DDS run: `n` plain
//! processes that only clock_nanosleep(TIMER_ABSTIME) on an absolute schedule of period T
//! (phases spread over the period) and record how late they wake. Forked before any thread exists;
//! they die with this process (PR_SET_PDEATHSIG) and are reaped by stop().
class SleepBaseline {
 public:
  SleepBaseline(int n, double period_s) : n_(n) {
    void* mem = mmap(nullptr, sizeof(Shared) * static_cast<size_t>(n), PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (mem == MAP_FAILED) throw std::runtime_error("bench dds: mmap failed");
    shared_ = static_cast<Shared*>(mem);
    for (int i = 0; i < n; ++i) new (&shared_[i]) Shared();
    timespec base{};
    clock_gettime(CLOCK_MONOTONIC, &base);
    const auto period_ns = static_cast<long long>(period_s * 1e9);
    const long long start = static_cast<long long>(base.tv_sec) * 1000000000LL + base.tv_nsec + 200000000LL;
    const pid_t parent = getpid();
    for (int i = 0; i < n; ++i) {
      const pid_t pid = fork();
      if (pid < 0) throw std::runtime_error("bench dds: fork failed");
      if (pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (getppid() != parent) _exit(0);
        Shared& me = shared_[i];
        long long next = start + period_ns * i / n;
        while (!me.stop.load(std::memory_order_relaxed)) {
          const bool measuring = me.measuring.load(std::memory_order_relaxed);
          const timespec at{static_cast<time_t>(next / 1000000000LL), static_cast<long>(next % 1000000000LL)};
          clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr);
          timespec now{};
          clock_gettime(CLOCK_MONOTONIC, &now);
          const double late_us = static_cast<double>(static_cast<long long>(now.tv_sec) * 1000000000LL + now.tv_nsec - next) * 1e-3;
          if (measuring) me.late.record(late_us);
          next += period_ns;
        }
        _exit(0);
      }
      pids_.push_back(pid);
    }
  }
  ~SleepBaseline() {
    stop();
    munmap(shared_, sizeof(Shared) * static_cast<size_t>(n_));
  }
  SleepBaseline(const SleepBaseline&) = delete;
  SleepBaseline& operator=(const SleepBaseline&) = delete;

  //! Records wake-ups only while on (the DDS run's realtime window).
  void measure(bool on) {
    for (int i = 0; i < n_; ++i) shared_[i].measuring = on;
  }
  //! Stops and reaps the sleepers; returns their wake-up lateness [us], all merged.
  net::LatencyHistogram stop() {
    for (int i = 0; i < n_; ++i) shared_[i].stop = true;
    for (pid_t p : pids_) waitpid(p, nullptr, 0);  // each wakes within one period
    pids_.clear();
    net::LatencyHistogram all;
    for (int i = 0; i < n_; ++i) all.merge(shared_[i].late);
    return all;
  }

 private:
  struct Shared {
    std::atomic<bool> stop{false};
    std::atomic<bool> measuring{false};
    net::LatencyHistogram late;
  };
  int n_;
  Shared* shared_ = nullptr;
  std::vector<pid_t> pids_;
};

std::string load_average() {
  std::ifstream f("/proc/loadavg");
  double a = 0, b = 0, c = 0;
  f >> a >> b >> c;
  char s[64];
  std::snprintf(s, sizeof s, "%.2f %.2f %.2f", a, b, c);
  return s;
}

}  // namespace

int cmd_keys(const Args& args) {
  if (args.empty() || (args[0] != "init" && args[0] != "add"))
    throw std::invalid_argument("usage: fmpc keys init DIR | fmpc keys add DIR (--agents N | --scenario FILE) [--days D]");
  const Args rest(args.begin() + 1, args.end());
  const ArgParser p(rest, {"--agents", "--scenario", "--days"}, {});
  if (p.positionals().size() != 1) throw std::invalid_argument("keys " + args[0] + ": needs exactly one keystore directory");
  const std::string dir = p.positionals()[0];
  const int days = static_cast<int>(p.integer("--days", 3650));
  if (args[0] == "init") {
    if (p.value("--agents") || p.value("--scenario")) throw std::invalid_argument("keys init: --agents and --scenario belong to keys add");
    net::keys_init(dir, days);
    std::printf("keys: swarm CA and signed governance in %s (public/, private/, enclaves/governance.p7s)\n", dir.c_str());
    return 0;
  }
  int n = 0;
  std::vector<int> uncontrolled;
  if (p.value("--scenario")) {
    if (p.value("--agents")) throw std::invalid_argument("keys add: give --agents or --scenario, not both");
    const auto sc = sim::load_scenario(*p.value("--scenario"));
    n = sc.size();
    for (int i = 0; i < n; ++i)
      if (!sc.agents[i].controlled) uncontrolled.push_back(i);
  } else {
    if (!p.value("--agents")) throw std::invalid_argument("keys add: --agents N or --scenario FILE is required");
    n = static_cast<int>(p.integer("--agents", 0));
  }
  const auto grants = net::swarm_grants(n, uncontrolled);
  net::keys_add(dir, grants, days);
  std::printf("keys: %zu enclaves in %s/enclaves:", grants.size(), dir.c_str());
  for (const auto& g : grants) std::printf(" %s", g.enclave.c_str());
  std::printf("\n");
  return 0;
}

namespace {

//! "x,y,z" as a point (--goal).
Eigen::Vector3d parse_point(const std::string& option, const std::string& text) {
  Eigen::Vector3d p;
  std::string item;
  int a = 0;
  for (char c : text + ",") {
    if (c != ',') {
      item += c;
      continue;
    }
    size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (a >= 3 || used == 0 || used != item.size() || !std::isfinite(v))
      throw std::invalid_argument(option + ": '" + text + "' must be three finite numbers x,y,z");
    p[a++] = v;
    item.clear();
  }
  if (a != 3) throw std::invalid_argument(option + ": '" + text + "' must be three finite numbers x,y,z");
  return p;
}

}  // namespace

// fmpc command: one live mission command on rt/fmpc/mission (issue 14, docs/dds.md "Mission
// commands"), as the commander (its enclave with --secure). Waits for the readers, writes, and
// waits for every matched reader to acknowledge it before leaving.
int cmd_command(const Args& args) {
  const ArgParser p(args,
                    {"--goal", "--waypoints", "--formation", "--assign", "--at", "--scenario", "--readers", "--wait", "--domain",
                     "--partition", "--dds-config", "--secure", "--interface", "--peers", "--lease"},
                    {});
  if (!p.positionals().empty()) throw std::invalid_argument("unexpected argument '" + p.positionals()[0] + "' (options only)");
  const int kinds = static_cast<int>(p.value("--goal").has_value()) + static_cast<int>(p.value("--waypoints").has_value()) +
                    static_cast<int>(p.value("--formation").has_value());
  if (kinds != 1)
    throw std::invalid_argument("usage: fmpc command --goal x,y,z | --waypoints FILE | --formation FILE [--assign optimal] [--at T] "
                                "[--scenario FILE] [--readers N] [DDS options] (give exactly one of the three)");
  sim::MissionEvent e;
  if (const auto g = p.value("--goal")) {
    e.kind = sim::MissionEvent::Kind::kGoal;
    e.points = {parse_point("--goal", *g)};
  } else if (const auto w = p.value("--waypoints")) {
    e.kind = sim::MissionEvent::Kind::kWaypoints;
    e.points = sim::load_points(*w);
  } else {
    e.kind = sim::MissionEvent::Kind::kFormation;
    e.formation = sim::load_points(*p.value("--formation"));
  }
  if (const auto a = p.value("--assign")) {
    if (e.kind != sim::MissionEvent::Kind::kFormation) throw std::invalid_argument("--assign: belongs to --formation");
    if (*a != "optimal" && *a != "keep") throw std::invalid_argument("--assign: '" + *a + "' must be optimal or keep");
    e.assign = *a == "optimal" ? sim::MissionEvent::Assign::kOptimal : sim::MissionEvent::Assign::kKeep;
  }
  const double at = p.value("--at") ? p.number("--at", -1.0) : -1.0;  // < 0: at once
  if (p.value("--at") && !(at >= 0.0 && std::isfinite(at))) throw std::invalid_argument("--at: " + *p.value("--at") + " must be a time >= 0 [s]");
  net::MissionCommandMsg msg;
  net::to_dds(e, at, msg);
  // With the scenario: judged here as every receiver will (exit 2 with the reason), and the
  // readers to wait for are its agents and the world.
  int readers = static_cast<int>(p.integer("--readers", 1));
  net::RuntimeOptions o;
  o.dds = dds_options(p);
  if (!o.dds.keystore.empty()) o.dds.enclave = net::kCommanderEnclave;
  o.validate();
  if (const auto file = p.value("--scenario")) {
    const sim::Scenario sc = sim::load_scenario(*file);
    const sim::Mission mission(sc);
    const net::Verdict v = net::judge(msg, net::mission_limits(sc, net::bounds_of(sc, o)), mission);
    if (v != net::Verdict::kAccepted)
      throw std::invalid_argument(*file + ": the swarm would reject this command (" + std::string(net::to_string(v)) +
                                  "; docs/dds.md, \"Mission commands\")");
    if (!p.value("--readers")) {
      readers = 1;  // the world
      for (const auto& a : sc.agents) readers += a.controlled ? 1 : 0;
    }
  }
  if (readers < 1) throw std::invalid_argument("--readers: " + std::to_string(readers) + " must be at least 1");
  const double wait = p.number("--wait", 30.0);
  if (!(wait > 0.0)) throw std::invalid_argument("--wait: must be positive [s]");
  const net::Participant participant(o.dds);
  const net::Writer<net::MissionCommandMsg> writer(participant, net::mission_topic(), net::kMissionQos);
  if (!writer.wait_matched(readers, wait)) {
    std::fprintf(stderr, "fmpc command: %d of %d readers of %s found within %.0f s\n", writer.matched(), readers,
                 net::mission_topic().c_str(), wait);
    return 1;
  }
  if (!writer.write(msg)) {
    std::fprintf(stderr, "fmpc command: the write was refused\n");
    return 1;
  }
  const bool acked = dds_wait_for_acks(writer.get(), static_cast<dds_duration_t>(wait * 1e9)) == DDS_RETCODE_OK;
  std::printf("command: %s%s to %d readers, %s\n",
              e.kind == sim::MissionEvent::Kind::kGoal ? "goal" : e.kind == sim::MissionEvent::Kind::kWaypoints ? "waypoints" : "formation",
              at >= 0.0 ? (" at " + std::to_string(at) + " s").c_str() : " at once", writer.matched(),
              acked ? "acknowledged" : "not acknowledged by all");
  return acked ? 0 : 1;
}

int cmd_bench_dds(const Args& args) {
  const ArgParser p(args, {"--agents", "--seconds", "--out", "--domain", "--rate", "--baseline"}, {"--secure"});
  const int n = static_cast<int>(p.integer("--agents", 16));
  const double seconds = p.number("--seconds", 60.0);
  const double rate = p.number("--rate", 10.0);
  if (n < 2 || n > 64) throw std::invalid_argument("--agents: " + std::to_string(n) + " must be in [2, 64]");
  if (!(seconds > 0)) throw std::invalid_argument("--seconds: must be positive");
  if (!(rate > 0 && rate <= 100)) throw std::invalid_argument("--rate: must be in (0, 100] Hz");
  const int sleepers = static_cast<int>(p.integer("--baseline", n));
  if (sleepers < 0 || sleepers > 64) throw std::invalid_argument("--baseline: " + std::to_string(sleepers) + " must be in [0, 64]");
  const std::string out = p.value("--out").value_or("out/bench_dds");
  std::filesystem::create_directories(out);
  const std::string load_before = load_average();
  // n quadcopters on a 4-wide grid (1.5 m apart) going to a circle; each receives from its two
  // neighbours on either side of the ring (4 neighbours).
  sim::Scenario sc;
  sc.name = "bench dds: " + std::to_string(n) + " quadcopters, grid to circle";
  sc.dt = 1.0 / rate;
  sc.duration = seconds;
  sc.controller.period = sc.dt;
  const double radius = std::max(2.0, 0.8 * n / (2 * std::numbers::pi) * 2.0);
  for (int i = 0; i < n; ++i) {
    sim::AgentSpec a;
    a.position = {1.5 * (i % 4), 1.5 * (i / 4), 1.0};
    const double phi = 2 * std::numbers::pi * i / n;
    a.displacement = {radius * std::cos(phi), radius * std::sin(phi), 0.0};
    sc.agents.push_back(a);
  }
  std::vector<std::pair<int, int>> edges;
  for (int i = 0; i < n; ++i) {
    edges.emplace_back(i, (i + 1) % n);
    if (n > 4) edges.emplace_back(i, (i + 2) % n);
  }
  sc.adjacency = sim::undirected_graph(n, edges);
  sc.controller.connectivity.constraints = ConstraintMode::kNone;
  sc.controller.collision.sensing_radius = 5.0;
  const std::string path = out + "/scenario_bench.yaml";
  sim::write_file_atomic(path, sim::write_scenario(sc));
  net::LaunchOptions lo;
  lo.scenario_path = path;
  lo.runtime.mode = net::TimingMode::kRealtime;
  lo.runtime.dds.domain = static_cast<int>(p.integer("--domain", 0));
  lo.runtime.dds = net::with_environment(lo.runtime.dds);
  // A partition of its own: a benchmark must not share samples with another run on the domain.
  lo.runtime.dds.partition = "fmpc-bench-" + std::to_string(getpid());
  if (p.flag("--secure")) {  // a keystore of the bench's own: OUT/keys (the CA kept, the enclaves renewed)
    lo.runtime.dds.keystore = out + "/keys";
    if (!std::filesystem::exists(lo.runtime.dds.keystore + "/public/ca.cert.pem")) net::keys_init(lo.runtime.dds.keystore);
    net::keys_add(lo.runtime.dds.keystore, net::swarm_grants(n, {}));
  }
  lo.out = out;
  lo.timeout = seconds * 2 + 120;
  std::unique_ptr<SleepBaseline> baseline;
  if (sleepers > 0) {
    baseline = std::make_unique<SleepBaseline>(sleepers, sc.dt);  // before any thread
    // Measured while the world publishes poses (from the first to the last), as the agents are.
    lo.on_time = [&](double t) { baseline->measure(t < seconds - 1e-9); };
  }
  const int rc = net::run_launch(sim::load_scenario(path), lo);
  const net::LatencyHistogram slept = baseline ? baseline->stop() : net::LatencyHistogram();
  const std::string load_after = load_average();
  std::ifstream mf(out + "/messages.json");
  const auto m = nlohmann::json::parse(mf, nullptr, false);
  if (m.is_discarded()) return 1;
  double cpu_max = 0, cpu_sum = 0;
  int procs = 0;
  for (const auto& a : m["agents"]) {
    const double c = a["cpu_s"].get<double>();
    cpu_sum += c;
    cpu_max = std::max(cpu_max, c);
    ++procs;
  }
  const auto& t = m["totals"];
  std::printf("bench dds: %d agent processes, %.0f Hz realtime, %.0f s, loopback, %s; load average %s before, %s after\n", n,
              rate, seconds, p.flag("--secure") ? "DDS Security (encrypted, signed)" : "plain DDS", load_before.c_str(),
              load_after.c_str());
  std::printf("  missed deadlines   %lld (of %lld agent steps)\n", t["missed_deadlines"].get<long long>(),
              static_cast<long long>(n * std::llround(seconds * rate)));
  std::printf("  message latency    p50 %.0f us, p99 %.0f us, max %.0f us (%lld messages)\n",
              t["latency_us"]["p50"].get<double>(), t["latency_us"]["p99"].get<double>(),
              t["latency_us"]["max"].get<double>(), t["latency_us"]["count"].get<long long>());
  if (procs > 0)
    std::printf("  CPU per agent      mean %.1f %%, max %.1f %% of one core (%.2f s / %.2f s over %.0f s)\n",
                100.0 * cpu_sum / procs / seconds, 100.0 * cpu_max / seconds, cpu_sum / procs, cpu_max, seconds);
  if (m["world"].is_object()) {
    std::printf("  world process      CPU %.1f %%, late ticks %lld (woke > T/2 late)\n", 100.0 * m["world"]["cpu_s"].get<double>() / seconds,
                m["world"]["late_ticks"].get<long long>());
    std::printf("  vehicles' view     %lld vehicle-ticks without the answer to the previous pose (flown on the plan: %lld)\n",
                m["world"].value("unanswered_vehicle_ticks", -1LL), m["world"].value("plan_followed_vehicle_ticks", -1LL));
  }
  // What the misses are: which agent, when, which kind, by how much.
  const double last_pose = m["world"].is_object() ? m["world"].value("last_pose_stamp", -1.0) : -1.0;
  double wake_p99 = 0, wake_max = 0, slack_min = 1e300;
  for (const auto& a : m["agents"]) {
    if (!a.contains("wake_late_us")) continue;
    wake_p99 = std::max(wake_p99, a["wake_late_us"]["p99"].get<double>());
    wake_max = std::max(wake_max, a["wake_late_us"]["max"].get<double>());
    for (const auto& e : a["misses"])
      if (e["kind"] == "skipped")
        std::printf("  miss: agent %2d at t = %7.2f s (tick %ld), skipped     (no step: it was still late from the tick before, "
                    "woken %.1f ms late)\n",
                    a["agent"].get<int>(), e["t"].get<double>(), e["tick"].get<long>(), e["wake_late_ms"].get<double>());
      else
      std::printf("  miss: agent %2d at t = %7.2f s (tick %ld), %-11s pose stamp %7.2f, woke %6.1f ms late, "
                  "sent %6.1f ms after the deadline%s\n",
                  a["agent"].get<int>(), e["t"].get<double>(), e["tick"].get<long>(), e["kind"].get<std::string>().c_str(),
                  e["pose_stamp"].get<double>(), e["wake_late_ms"].get<double>(), e["late_ms"].get<double>(),
                  last_pose >= 0 && e["t"].get<double>() > last_pose + sc.dt ? " (after the world's last pose)" : "");
    if (a["deadline_slack_us"]["count"].get<long long>() > 0) slack_min = std::min(slack_min, a["deadline_slack_us"]["p50"].get<double>());
  }
  long long awaited = 0;
  for (const auto& a : m["agents"]) awaited += a.value("late_poses_awaited", 0LL);
  std::printf("  agent wake-up      p99 %.0f us, max %.0f us late (worst agent); tick to deadline: %.0f-%.0f ms of slack; "
              "late poses awaited %lld\n",
              wake_p99, wake_max, 1e3 * 0.4 / rate, 1e3 * 0.5 / rate, awaited);
  if (slept.count() > 0)
    std::printf("  baseline wake-up   p50 %.0f us, p99 %.0f us, p99.9 %.0f us, max %.0f us late: %d plain sleep_until loops "
                "at %.0f Hz beside the run (the scheduler's share)\n",
                slept.quantile(0.5), slept.quantile(0.99), slept.quantile(0.999), slept.max(), sleepers, rate);
  if (m["world"].is_object() && m["world"].contains("tick_late_us"))
    std::printf("  world wake-up      p50 %.0f us, p99 %.0f us, max %.0f us late\n", m["world"]["tick_late_us"]["p50"].get<double>(),
                m["world"]["tick_late_us"]["p99"].get<double>(), m["world"]["tick_late_us"]["max"].get<double>());
  std::printf("  details: %s/messages.json\n", out.c_str());
  return rc == 0 ? 0 : 1;
}

}  // namespace fmpc::app

#else  // built without FMPC_WITH_DDS

namespace fmpc::app {
static int no_dds(const char* what) {
  std::fprintf(stderr, "fmpc: '%s' needs the DDS runtime (configure with -DFMPC_WITH_DDS=ON)\n", what);
  return 1;
}
int cmd_agent(const Args&) { return no_dds("agent"); }
int cmd_world(const Args&) { return no_dds("world"); }
int cmd_launch(const Args&) { return no_dds("launch"); }
int cmd_bench_dds(const Args&) { return no_dds("bench dds"); }
int cmd_keys(const Args&) { return no_dds("keys"); }
int cmd_command(const Args&) { return no_dds("command"); }
}  // namespace fmpc::app

#endif
