#include <fmpc/sim/experiment.hpp>
#include <fmpc/sim/simulator.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <sstream>
#include <thread>

namespace fmpc::sim {

RunResult run_one(const Scenario& scenario, bool keep_solve_times) {
  SimulatorOptions opt;
  Simulator sim(scenario, opt);
  const Trajectory& t = sim.run();
  const Summary s = summarize(scenario, t);
  RunResult r;
  r.success = s.success;
  r.converged = s.converged_step.has_value();
  r.collisions = s.collisions;
  r.min_agent_distance = s.min_agent_distance.value_or(0.0);
  r.min_obstacle_clearance = s.min_obstacle_clearance;
  r.command_roughness = s.command_roughness;
  r.final_formation_error = s.final_formation_error;
  r.final_time = s.final_time;
  r.path_length = s.path_length;
  if (keep_solve_times)
    for (size_t k = 0; k < t.status.size(); ++k)
      if (t.status[k] != AgentStatus::kUncontrolled) r.solve_us.push_back(t.solve_us[k]);
  return r;
}

std::vector<RunResult> run_many(int count, const std::function<Scenario(int)>& make, int threads, bool keep_solve_times,
                                const std::function<void(int, int)>& progress) {
  std::vector<RunResult> out(static_cast<size_t>(count));
  std::atomic<int> next{0}, done{0};
  std::mutex mu;
  std::exception_ptr error;
  auto work = [&] {
    for (;;) {
      const int i = next.fetch_add(1);
      if (i >= count) return;
      try {
        out[static_cast<size_t>(i)] = run_one(make(i), keep_solve_times);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
        next.store(count);
        return;
      }
      const int d = done.fetch_add(1) + 1;
      if (progress) {
        std::lock_guard<std::mutex> lock(mu);
        progress(d, count);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < std::max(1, threads); ++w) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  return out;
}

std::optional<double> paper_table1(int agents, Architecture a, ConstraintMode c) {
  // Table 1 of the paper [%]: rows 2, 3, 4 quadcopters; columns distributed hard, soft, both,
  // decentralized hard, soft, both.
  static const double table[3][6] = {{100, 0, 100, 100, 0.6, 100}, {90.6, 71.4, 100, 0, 100, 100}, {25.6, 12.9, 99.2, 0, 99.8, 100}};
  if (agents < 2 || agents > 4) return std::nullopt;
  int col = c == ConstraintMode::kHard ? 0 : c == ConstraintMode::kSoft ? 1 : c == ConstraintMode::kBoth ? 2 : -1;
  if (col < 0) return std::nullopt;
  if (a == Architecture::kDecentralized) col += 3;
  return table[agents - 2][col];
}

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

double quantile(std::vector<float>& v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t rank = static_cast<size_t>(std::ceil(p * static_cast<double>(v.size())));
  return v[std::clamp<size_t>(rank, 1, v.size()) - 1];
}

std::string num(double v, const char* f = "%.4g") {
  if (std::isnan(v)) return "";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

Scenario base(const ExperimentOptions& o, const std::string& file) {
  Scenario s = load_scenario(o.scenarios + "/" + file);
  s.success.stop_when_settled = true;  // docs/simulation.md: stop once converged and settled
  return s;
}

void write_csv(const ExperimentOptions& o, const std::string& name, const std::string& text) {
  std::filesystem::create_directories(o.out);
  write_file_atomic(o.out + "/" + name, text);
}

struct Cell {
  Formulation formulation;
  int agents;
  Architecture architecture;
  ConstraintMode constraints;
};

}  // namespace

std::string experiment_table1(const ExperimentOptions& o) {
  const int runs = o.runs > 0 ? o.runs : 1000;
  const std::vector<int> agent_counts = o.agents.empty() ? std::vector<int>{2, 3, 4, 6, 8} : o.agents;
  std::vector<Formulation> forms;
  for (const auto& f : o.formulations.empty() ? std::vector<std::string>{"paper", "robust"} : o.formulations)
    forms.push_back(f == "paper" ? Formulation::kPaper : Formulation::kRobust);
  std::vector<Cell> cells;
  std::vector<Scenario> bases;
  for (Formulation f : forms)
    for (int n : agent_counts) {
      for (Architecture a : {Architecture::kDistributed, Architecture::kDecentralized})
        for (ConstraintMode c : {ConstraintMode::kHard, ConstraintMode::kSoft, ConstraintMode::kBoth}) cells.push_back({f, n, a, c});
    }
  for (int n : agent_counts) bases.push_back(base(o, "table1_" + std::to_string(n) + ".yaml"));
  auto base_of = [&](int n) -> const Scenario& {
    return bases[static_cast<size_t>(std::find(agent_counts.begin(), agent_counts.end(), n) - agent_counts.begin())];
  };
  const int total = static_cast<int>(cells.size()) * runs;
  const auto results = run_many(
      total,
      [&](int k) {
        const Cell& c = cells[static_cast<size_t>(k / runs)];
        Scenario s = base_of(c.agents);
        s.controller.apply_formulation_defaults(c.formulation);
        s.controller.architecture = c.architecture;
        s.controller.collision.constraints = c.constraints;
        s.seed = static_cast<std::uint64_t>(k % runs) + 1;  // runs differ by noise only
        return s;
      },
      o.threads, false, o.progress);

  std::ostringstream csv;
  csv << "formulation,agents,architecture,constraints,runs,successes,success_rate,paper_success_rate,"
         "collision_free_rate,converged_rate,median_min_distance,median_roughness,median_time,median_final_error\n";
  std::vector<double> rate(cells.size());
  for (size_t ci = 0; ci < cells.size(); ++ci) {
    const Cell& c = cells[ci];
    int ok = 0, free = 0, conv = 0;
    std::vector<double> mind, rough, time, ferr;
    for (int r = 0; r < runs; ++r) {
      const RunResult& x = results[ci * static_cast<size_t>(runs) + static_cast<size_t>(r)];
      ok += x.success;
      free += x.collisions == 0;
      conv += x.converged;
      mind.push_back(x.min_agent_distance);
      rough.push_back(x.command_roughness);
      time.push_back(x.final_time);
      ferr.push_back(x.final_formation_error);
    }
    rate[ci] = 100.0 * ok / runs;
    const auto paper = paper_table1(c.agents, c.architecture, c.constraints);
    csv << to_string(c.formulation) << ',' << c.agents << ',' << to_string(c.architecture) << ',' << to_string(c.constraints)
        << ',' << runs << ',' << ok << ',' << num(rate[ci], "%.1f") << ',' << (paper ? num(*paper, "%.1f") : "") << ','
        << num(100.0 * free / runs, "%.1f") << ',' << num(100.0 * conv / runs, "%.1f") << ',' << num(median(mind), "%.4f")
        << ',' << num(median(rough), "%.4f") << ',' << num(median(time), "%.2f") << ',' << num(median(ferr), "%.4f") << '\n';
  }
  write_csv(o, "table1.csv", csv.str());

  std::ostringstream t;
  t << "Table 1: success rate [%], ours (paper's), " << runs << " runs per cell (paper: 1000)\n";
  t << "formulation agents |  distributed: hard        soft        both       | decentralized: hard     soft        both\n";
  for (size_t ci = 0; ci < cells.size(); ci += 6) {
    char head[64];
    std::snprintf(head, sizeof head, "%-11s %6d |", to_string(cells[ci].formulation), cells[ci].agents);
    t << head;
    for (size_t k = 0; k < 6; ++k) {
      const Cell& c = cells[ci + k];
      const auto paper = paper_table1(c.agents, c.architecture, c.constraints);
      char cell[64];
      std::snprintf(cell, sizeof cell, " %5.1f (%5s)", rate[ci + k], paper ? num(*paper, "%.1f").c_str() : "-");
      t << cell;
      if (k == 2) t << " |";
    }
    t << '\n';
  }
  return t.str();
}

std::string experiment_horizon(const ExperimentOptions& o) {
  const int runs = o.runs > 0 ? o.runs : 100;
  const Scenario b = base(o, "gazebo_column.yaml");
  const std::vector<int> hps = {5, 15, 25};
  const char* paper[] = {"jittering", "100/100 successes", "35/100 successes"};
  const auto results = run_many(
      static_cast<int>(hps.size()) * runs,
      [&](int k) {
        Scenario s = b;
        s.controller.prediction_horizon = hps[static_cast<size_t>(k / runs)];
        s.controller.control_horizon = std::min(10, s.controller.prediction_horizon);
        s.controller.first_penalized_step = std::min(s.controller.first_penalized_step, s.controller.prediction_horizon);
        s.seed = static_cast<std::uint64_t>(k % runs) + 1;
        return s;
      },
      o.threads, true, o.progress);
  std::ostringstream csv, t;
  csv << "prediction_horizon,control_horizon,runs,successes,success_rate,solve_us_median,solve_us_p99,median_roughness,"
         "median_min_distance,median_min_obstacle_clearance,median_time,paper\n";
  t << "Prediction horizon on " << b.name << " (" << runs << " runs each; paper: 100)\n";
  t << "  Hp  Hu  successes  solve median / p99 [us]  roughness [m/s]  min distance [m]  time [s]   paper\n";
  for (size_t h = 0; h < hps.size(); ++h) {
    int ok = 0;
    std::vector<float> times;
    std::vector<double> rough, mind, mino, time;
    for (int r = 0; r < runs; ++r) {
      const RunResult& x = results[h * static_cast<size_t>(runs) + static_cast<size_t>(r)];
      ok += x.success;
      times.insert(times.end(), x.solve_us.begin(), x.solve_us.end());
      rough.push_back(x.command_roughness);
      mind.push_back(x.min_agent_distance);
      mino.push_back(x.min_obstacle_clearance.value_or(std::nan("")));
      time.push_back(x.final_time);
    }
    const double med = quantile(times, 0.5), p99 = quantile(times, 0.99);
    const int hu = std::min(10, hps[h]);
    csv << hps[h] << ',' << hu << ',' << runs << ',' << ok << ',' << num(100.0 * ok / runs, "%.1f") << ',' << num(med, "%.2f")
        << ',' << num(p99, "%.2f") << ',' << num(median(rough), "%.4f") << ',' << num(median(mind), "%.4f") << ','
        << num(median(mino), "%.4f") << ',' << num(median(time), "%.2f") << ',' << paper[h] << '\n';
    char line[256];
    std::snprintf(line, sizeof line, "  %2d  %2d  %4d/%-4d  %9.1f / %-9.1f      %8.4f         %8.3f       %7.1f   %s\n", hps[h], hu,
                  ok, runs, med, p99, median(rough), median(mind), median(time), paper[h]);
    t << line;
  }
  write_csv(o, "horizon.csv", csv.str());
  return t.str();
}

std::string experiment_reference(const ExperimentOptions& o) {
  const int runs = o.runs > 0 ? o.runs : 100;
  struct Case {
    std::string file;
    ReferenceKind reference;
  };
  const std::vector<Case> cases = {{"reference_fig6.yaml", ReferenceKind::kDynamic},
                                   {"reference_fig6.yaml", ReferenceKind::kPredefined},
                                   {"reference_obstacle.yaml", ReferenceKind::kDynamic},
                                   {"reference_obstacle.yaml", ReferenceKind::kPredefined}};
  std::vector<Scenario> bases;
  for (const auto& c : cases) bases.push_back(base(o, c.file));
  const auto results = run_many(
      static_cast<int>(cases.size()) * runs,
      [&](int k) {
        const size_t c = static_cast<size_t>(k / runs);
        Scenario s = bases[c];
        s.controller.reference = cases[c].reference;
        s.seed = static_cast<std::uint64_t>(k % runs) + 1;
        return s;
      },
      o.threads, false, o.progress);
  std::ostringstream csv, t;
  csv << "scenario,reference,runs,successes,success_rate,median_min_distance,mean_total_path_length,mean_path_length_per_agent,"
         "median_time\n";
  t << "Reference trajectory, dynamic (Eq. 11) vs predefined (Eq. 33), decentralized, " << runs << " runs each\n";
  t << "  scenario                  reference   successes  total path [m]  per quadcopter [m]\n";
  for (size_t c = 0; c < cases.size(); ++c) {
    int ok = 0;
    const size_t n = bases[c].agents.size();
    std::vector<double> per(n, 0.0), mind, time;
    double total = 0;
    for (int r = 0; r < runs; ++r) {
      const RunResult& x = results[c * static_cast<size_t>(runs) + static_cast<size_t>(r)];
      ok += x.success;
      for (size_t i = 0; i < n; ++i) {
        per[i] += x.path_length[i] / runs;
        total += x.path_length[i] / runs;
      }
      mind.push_back(x.min_agent_distance);
      time.push_back(x.final_time);
    }
    std::string per_s, per_t;
    for (size_t i = 0; i < n; ++i) {
      if (i) {
        per_s += ';';
        per_t += ' ';
      }
      per_s += num(per[i], "%.3f");
      per_t += num(per[i], "%.2f");
    }
    csv << std::filesystem::path(cases[c].file).stem().string() << ',' << to_string(cases[c].reference) << ',' << runs << ','
        << ok << ',' << num(100.0 * ok / runs, "%.1f") << ',' << num(median(mind), "%.4f") << ',' << num(total, "%.3f") << ','
        << per_s << ',' << num(median(time), "%.2f") << '\n';
    char line[256];
    std::snprintf(line, sizeof line, "  %-24s  %-10s  %4d/%-4d  %10.2f      %s\n",
                  std::filesystem::path(cases[c].file).stem().string().c_str(), to_string(cases[c].reference), ok, runs, total,
                  per_t.c_str());
    t << line;
  }
  t << "  paper (Fig. 6): predefined gives straight, shorter paths; dynamic longer, curvy ones; with an obstacle on a\n"
       "  predefined target the formation cannot be reached, the dynamic reference adapts.\n";
  write_csv(o, "reference.csv", csv.str());
  return t.str();
}

}  // namespace fmpc::sim
