// fmpc experiment swap: antipodal swaps of dense swarms (issue 13, sim/swap.hpp).
#include "args.hpp"
#include "commands.hpp"
#include "progress.hpp"

#include <fmpc/sim/paths.hpp>
#include <fmpc/sim/swap.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <thread>

namespace fmpc::app {

namespace {

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> items;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) items.push_back(item);
  return items;
}

}  // namespace

int cmd_experiment_swap(const Args& args) {
  const ArgParser p(args, {"--agents", "--shape", "--runs", "--architecture", "--drop", "--delay", "--out", "--jobs", "--seed"},
                    {"--no-plot"});
  if (!p.positionals().empty()) throw std::invalid_argument("unexpected argument '" + p.positionals()[0] + "'");
  sim::SwapOptions o;
  if (const auto a = p.value("--agents")) o.agents = swarm_sizes("--agents", *a, 4096);
  if (const auto sh = p.value("--shape")) {
    o.shapes.clear();
    for (const std::string& item : split(*sh)) {
      if (item == "circle") o.shapes.push_back(sim::SwapShape::kCircle);
      else if (item == "sphere") o.shapes.push_back(sim::SwapShape::kSphere);
      else throw std::invalid_argument("option --shape: '" + item + "' is not circle or sphere");
    }
  }
  if (const auto ar = p.value("--architecture")) {
    o.architectures.clear();
    for (const std::string& item : split(*ar)) {
      if (item == "distributed") o.architectures.push_back(Architecture::kDistributed);
      else if (item == "decentralized") o.architectures.push_back(Architecture::kDecentralized);
      else throw std::invalid_argument("option --architecture: '" + item + "' is not distributed or decentralized");
    }
  }
  if (o.agents.empty() || o.shapes.empty() || o.architectures.empty())
    throw std::invalid_argument("options --agents, --shape, --architecture: each needs at least one value");
  o.runs = static_cast<int>(p.integer("--runs", 10));
  if (o.runs < 1 || o.runs > 100000) throw std::invalid_argument("option --runs: must be in [1, 100000]");
  o.drop = p.number("--drop", 0.0);
  if (!(o.drop >= 0.0 && o.drop < 1.0)) throw std::invalid_argument("option --drop: must be in [0, 1)");
  o.delay = p.number("--delay", 0.0);
  if (!(o.delay >= 0.0 && o.delay <= 60.0)) throw std::invalid_argument("option --delay: must be in [0, 60] s");
  const long seed = p.integer("--seed", 1);
  if (seed < 0) throw std::invalid_argument("option --seed: must not be negative");
  o.seed = static_cast<std::uint64_t>(seed);
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  o.threads = static_cast<int>(p.integer("--jobs", static_cast<long>(cores)));
  if (o.threads < 1 || o.threads > 1024) throw std::invalid_argument("option --jobs: must be in [1, 1024]");
  o.out = p.value("--out").value_or("out/experiment_swap");
  ProgressBar bar;
  o.progress = [&](int done, int total) { bar.show(done, total); };
  const auto cells = sim::experiment_swap(o);
  std::fputs(sim::swap_table(cells).c_str(), stdout);
  std::printf("wall time %.1f s on %d threads; results in %s/swap.csv\n", bar.elapsed(), o.threads, o.out.c_str());
  if (!p.flag("--no-plot")) {
    const std::string script = sim::source_path("scripts/plot_swap.py");
    if (std::filesystem::exists(script)) {
      const std::string cmd = "/usr/bin/python3 '" + script + "' '" + o.out + "'";
      const int rc = std::system(cmd.c_str());
      if (rc != 0) std::fprintf(stderr, "fmpc experiment swap: plot script failed (exit %d)\n", rc);
    }
  }
  return 0;
}

}  // namespace fmpc::app
