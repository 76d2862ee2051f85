// fmpc run / validate / plot / experiment / bench swarm: the simulator's subcommands (sim/).
#include "args.hpp"
#include "progress.hpp"
#include "commands.hpp"

#include <fmpc/sim/experiment.hpp>
#include <fmpc/sim/metrics.hpp>
#include <fmpc/sim/paths.hpp>
#include <fmpc/sim/predicted.hpp>
#include <fmpc/sim/qp_dump.hpp>
#include <fmpc/sim/render.hpp>
#include <fmpc/sim/scenario.hpp>
#include <fmpc/sim/scenario_keys.hpp>
#include <fmpc/sim/simulator.hpp>
#include <fmpc/sim/swarm.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <sstream>
#include <thread>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>

namespace fmpc::app {

namespace {

std::string stem(const std::string& path) { return std::filesystem::path(path).stem().string(); }

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string opt_m(const std::optional<double>& v) { return v ? fmt("%.3f m", *v) : std::string("-"); }

void print_summary(const sim::Scenario& sc, const sim::Summary& s, const std::string& out) {
  const auto& c = sc.controller;
  std::printf("scenario   %s (%s), seed %llu\n", sc.name.c_str(), sc.source.c_str(), static_cast<unsigned long long>(sc.seed));
  std::printf("setup      %d quadcopters, %s / %s, Hp %d Hu %d, collision %s, connectivity %s\n", sc.size(),
              to_string(c.formulation), to_string(c.architecture), c.prediction_horizon, c.control_horizon,
              to_string(c.collision.constraints), to_string(c.connectivity.constraints));
  std::printf("result     %s", s.success ? "SUCCESS" : "FAILURE");
  if (s.converged_step)
    std::printf(", converged at step %d (%.1f s)", *s.converged_step, *s.converged_step * sc.dt);
  else
    std::printf(", formation not reached");
  std::printf(", final formation error %.4f m (tolerance %.3g)\n", s.final_formation_error, sc.success.formation_tolerance);
  std::printf("distances  min agent %s (D %.3g), min obstacle %s, max edge %s (E %.3g)\n", opt_m(s.min_agent_distance).c_str(),
              c.collision.safety_distance, opt_m(s.min_obstacle_clearance).c_str(), opt_m(s.max_edge_distance).c_str(),
              c.connectivity.max_distance);
  std::printf("violations collisions %d quadcopter-steps, connectivity %d edge-steps\n", s.collisions, s.connectivity_violations);
  std::printf("solver     median %.1f us, p99 %.1f us, max %.1f us;", s.solve_us.median, s.solve_us.p99, s.solve_us.max);
  for (const auto& [k, v] : s.statuses) std::printf(" %s %d", k.c_str(), v);
  std::printf("\nsteps      %d recorded, %.2f s simulated%s\n", s.steps, s.final_time, s.stopped_early ? " (stopped once settled)" : "");
  if (!out.empty()) std::printf("output     %s/{trajectory.csv,summary.json,scenario.yaml}\n", out.c_str());
}

//! Runs /usr/bin/python3 scripts/plot.py DIR; returns its exit status.
int run_plot_script(const std::string& dir) {
  const std::string script = sim::source_path("scripts/plot.py");
  if (!std::filesystem::exists(script))
    throw std::runtime_error("plot script not found at " + script + " (set FMPC_SOURCE_DIR to the source tree)");
  std::fflush(stdout);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    execl("/usr/bin/python3", "python3", script.c_str(), dir.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) throw std::runtime_error("waitpid failed");
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
}

std::string one_positional(const ArgParser& p, const char* what) {
  if (p.positionals().size() != 1) throw std::invalid_argument(std::string("expected exactly one ") + what);
  return p.positionals()[0];
}

}  // namespace

int cmd_run(const Args& args) {
  const ArgParser p(args, {"--out", "--seed", "--threads", "--log-every", "--dump-qp"}, {"--plot", "--render", "--view"});
  const std::string file = one_positional(p, "SCENARIO file");
  std::vector<std::string> warnings;
  sim::Scenario sc = sim::load_scenario(file, &warnings);  // throws ScenarioError (exit 2) before anything is written
  if (p.value("--seed")) {
    const long seed = p.integer("--seed", 1);
    if (seed < 0) throw std::invalid_argument("option --seed: must not be negative");
    sc.seed = static_cast<std::uint64_t>(seed);  // any seed >= 0 is valid: sc stays checked
  }
  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  sim::SimulatorOptions opt;
  opt.check_scenario = false;  // load_scenario has checked every value once
  opt.threads = static_cast<int>(p.integer("--threads", 1));
  opt.record_every = static_cast<int>(p.integer("--log-every", 1));
  if (opt.threads < 1 || opt.threads > 256) throw std::invalid_argument("option --threads: must be in [1, 256]");
  if (opt.record_every < 1) throw std::invalid_argument("option --log-every: must be at least 1");
  const std::string out = p.value("--out").value_or("out/" + stem(file));
  std::unique_ptr<sim::QpDump> dump;  // created only once the input is known valid
  if (const auto f = p.value("--dump-qp")) {
    dump = std::make_unique<sim::QpDump>(*f);
    opt.qp_sink = dump.get();
  }
  // The controllers' predicted positions, streamed to predicted.f32 as the run goes (fmpc view).
  sim::PredictedWriter plans(out + "/predicted.f32", sc.size(), sc.controller.prediction_horizon, sc.dt);
  opt.plan_sink = &plans;
  sim::Simulator simulator(sc, opt);
  while (simulator.step()) plans.record(simulator.trajectory());
  plans.record(simulator.trajectory());
  const sim::Trajectory& tr = simulator.trajectory();
  if (dump) dump->flush();
  const sim::Summary s = sim::summarize(sc, tr);
  sim::write_run(out, sc, tr, s);
  plans.finish();
  simulator.plant().write_outputs(out);  // rigid bodies: vehicles.csv (attitude, rotor thrusts)
  print_summary(sc, s, out);
  if (p.flag("--view")) write_view(out, out + "/replay.html", "auto");
  if (dump) std::printf("qps        %ld written to %s\n", dump->count(), p.value("--dump-qp")->c_str());
  if (p.flag("--render")) {  // headless MuJoCo pictures: snapshots.png, video.mp4 (sim/src/render.cpp)
    for (const auto& f : sim::render_run(out, sc, tr, simulator.plant())) std::printf("render     %s\n", f.c_str());
  }
  if (p.flag("--plot")) {
    const int rc = run_plot_script(out);
    if (rc != 0) {
      std::fprintf(stderr, "fmpc run: plot script failed (exit %d)\n", rc);
      return 1;
    }
  }
  return 0;
}

int cmd_schema(const Args& args) {
  const ArgParser p(args, {"--update"}, {});
  if (const auto file = p.value("--update")) {  // docs/scenario.md: its generated tables from the key list
    std::ifstream in(*file, std::ios::binary);
    if (!in) throw std::invalid_argument("--update: " + *file + " cannot be opened");
    std::ostringstream text;
    text << in.rdbuf();
    const std::string updated = sim::with_key_tables(text.str());
    if (updated != text.str()) sim::write_file_atomic(*file, updated);
    std::printf("%s: key tables %s\n", file->c_str(), updated != text.str() ? "updated" : "already up to date");
    return 0;
  }
  if (p.positionals().size() > 1) throw std::invalid_argument("expected at most one section");
  if (!p.positionals().empty()) {
    std::printf("%s", sim::key_table(p.positionals()[0]).c_str());  // an unknown section: invalid_argument
    return 0;
  }
  for (const auto& section : sim::key_table_sections()) std::printf("%s\n", sim::key_table(section).c_str());
  return 0;
}

int cmd_validate(const Args& args) {
  const ArgParser p(args, {}, {});
  const std::string file = one_positional(p, "SCENARIO file");
  std::vector<std::string> warnings;
  const sim::Scenario sc = sim::load_scenario(file, &warnings);
  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  int edges = static_cast<int>(sc.adjacency.count());
  std::printf("%s: valid: '%s', %d quadcopters, %d directed links, %zu obstacles, %d steps of %.3g s, %s / %s\n",
              file.c_str(), sc.name.c_str(), sc.size(), edges, sc.obstacles.size(), sc.steps(), sc.dt,
              to_string(sc.controller.formulation), to_string(sc.controller.architecture));
  return 0;
}

int cmd_plot(const Args& args) {
  const ArgParser p(args, {}, {});
  const std::string dir = one_positional(p, "run folder");
  if (!std::filesystem::exists(dir + "/trajectory.csv") || !std::filesystem::exists(dir + "/scenario.yaml"))
    throw std::invalid_argument(dir + ": not a run folder (needs trajectory.csv and scenario.yaml from fmpc run)");
  const int rc = run_plot_script(dir);
  return rc == 0 ? 0 : 1;
}

int cmd_experiment(const Args& args) {
  if (!args.empty() && args[0] == "swap") return cmd_experiment_swap(Args(args.begin() + 1, args.end()));
  const ArgParser p(args, {"--runs", "--jobs", "--out", "--formulation", "--agents"}, {});
  const std::string name = one_positional(p, "experiment name (table1, horizon, reference, swap)");
  if (name != "table1" && name != "horizon" && name != "reference")
    throw std::invalid_argument("unknown experiment '" + name + "' (table1, horizon, reference, swap)");
  sim::ExperimentOptions o;
  o.runs = static_cast<int>(p.integer("--runs", 0));
  if (p.value("--runs") && o.runs < 1) throw std::invalid_argument("option --runs: must be at least 1");
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  o.threads = static_cast<int>(p.integer("--jobs", static_cast<long>(cores)));
  if (o.threads < 1 || o.threads > 1024) throw std::invalid_argument("option --jobs: must be in [1, 1024]");
  o.out = p.value("--out").value_or("out/experiment_" + name);
  o.scenarios = sim::source_path("scenarios");
  if (const auto f = p.value("--formulation")) {
    if (*f == "both") {
    } else if (*f == "paper" || *f == "robust") {
      o.formulations = {*f};
    } else {
      throw std::invalid_argument("option --formulation: '" + *f + "' is not one of paper | robust | both");
    }
  }
  if (const auto a = p.value("--agents")) {
    std::stringstream ss(*a);
    std::string item;
    while (std::getline(ss, item, ',')) {
      if (item != "2" && item != "3" && item != "4" && item != "6" && item != "8")
        throw std::invalid_argument("option --agents: '" + item + "' is not one of 2, 3, 4, 6, 8");
      o.agents.push_back(std::stoi(item));
    }
  }
  ProgressBar bar;
  o.progress = [&](int done, int total) { bar.show(done, total); };
  const std::string table = name == "table1"    ? sim::experiment_table1(o)
                            : name == "horizon" ? sim::experiment_horizon(o)
                                                : sim::experiment_reference(o);
  const double wall = bar.elapsed();
  std::fputs(table.c_str(), stdout);
  std::printf("wall time %.1f s on %d threads; results in %s/%s.csv\n", wall, o.threads, o.out.c_str(), name.c_str());
  return 0;
}

int cmd_bench_swarm(const Args& args) {
  const ArgParser p(args, {"--agents", "--steps", "--warmup", "--threads", "--seed", "--json", "--workload"}, {});
  const std::string workload = p.value("--workload").value_or("local");
  if (workload != "local" && workload != "swap")
    throw std::invalid_argument("option --workload: '" + workload + "' is not local or swap");
  const bool swap = workload == "swap";
  if (!p.positionals().empty()) throw std::invalid_argument("unexpected argument '" + p.positionals()[0] + "'");
  const std::vector<int> sizes = swarm_sizes("--agents", p.value("--agents").value_or("10,100,1000"), 100000);
  const int steps = static_cast<int>(p.integer("--steps", swap ? 0 : 100));
  const int warmup = static_cast<int>(p.integer("--warmup", 10));
  const int threads = static_cast<int>(p.integer("--threads", static_cast<long>(std::max(1u, std::thread::hardware_concurrency()))));
  if (steps < (swap ? 0 : 1) || warmup < 0 || threads < 1)
    throw std::invalid_argument(swap ? "--steps >= 0 (0: the whole swap), --warmup >= 0, --threads >= 1" : "--steps >= 1, --warmup >= 0, --threads >= 1");
  std::vector<sim::SwarmBenchResult> results;
  if (swap)
    std::printf("swarm bench: antipodal circle swaps (complete graph, D 0.5 m, 2 m/s, noise 0.01 m, radius as fmpc experiment swap),\n"
                "%s after %d warm-up steps, %d threads, T = 0.1 s\n", steps ? (std::to_string(steps) + " steps").c_str() : "the whole swap",
                warmup, threads);
  else
    std::printf("swarm bench: generated swarms (2 m spacing, 4-nearest graph, 0.1 columns per quadcopter, sensing 3 m),\n"
                "%d steps after %d warm-up steps, %d threads, T = 0.1 s\n", steps, warmup, threads);
  std::printf("  agents  step median [ms]  p99 [ms]  real-time x  per agent [us]  CPU per agent [us]  solve median [us]  RSS [MiB]  per agent [KiB]  relaxed  fallback\n");
  for (int n : sizes) {
    sim::SwarmSpec spec;
    spec.workload = swap ? sim::SwarmWorkload::kSwap : sim::SwarmWorkload::kLocal;
    spec.agents = n;
    spec.seed = static_cast<std::uint64_t>(p.integer("--seed", 1));
    const auto r = sim::bench_swarm(spec, steps, warmup, threads);
    std::printf("  %6d  %16.3f  %8.3f  %11.1f  %14.2f  %18.2f  %17.2f  %9.1f  %15.1f  %7d  %8d\n", r.agents, r.step_ms_median,
                r.step_ms_p99, r.realtime_factor, r.agent_us, r.cpu_us_per_agent, r.solve_us_median, r.rss_mb,
                r.rss_kb_per_agent, r.relaxed, r.fallback);
    std::fflush(stdout);
    results.push_back(r);
  }
  if (const auto file = p.value("--json")) sim::write_file_atomic(*file, sim::swarm_bench_json(results));
  return 0;
}

}  // namespace fmpc::app
