#include <fmpc/sim/simulator.hpp>
#include <fmpc/sim/swarm.hpp>
#include <fmpc/sim/swap.hpp>

#include <nlohmann/json.hpp>

#include <chrono>
#include <ctime>
#include <fstream>
#include <limits>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>
#include <unordered_map>

namespace fmpc::sim {

namespace {

//! Points in the plane kept at least `d` apart, with a cell map for the check (setup only).
class SpacedSet {
 public:
  explicit SpacedSet(double d) : d_(d) {}
  bool fits(const Eigen::Vector2d& p) const {
    const auto [cx, cy] = cell(p);
    for (long gx = cx - 1; gx <= cx + 1; ++gx)
      for (long gy = cy - 1; gy <= cy + 1; ++gy) {
        const auto it = cells_.find(key(gx, gy));
        if (it == cells_.end()) continue;
        for (const auto& q : it->second)
          if ((q - p).norm() < d_) return false;
      }
    return true;
  }
  void add(const Eigen::Vector2d& p) {
    const auto [cx, cy] = cell(p);
    cells_[key(cx, cy)].push_back(p);
  }

 private:
  std::pair<long, long> cell(const Eigen::Vector2d& p) const {
    return {static_cast<long>(std::floor(p.x() / d_)), static_cast<long>(std::floor(p.y() / d_))};
  }
  static long long key(long x, long y) { return static_cast<long long>(x) * 1000003LL + y; }
  double d_;
  std::unordered_map<long long, std::vector<Eigen::Vector2d>> cells_;
};

int find(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

}  // namespace

const char* to_string(SwarmWorkload w) { return w == SwarmWorkload::kLocal ? "local" : "swap"; }

Scenario make_swarm(const SwarmSpec& spec) {
  if (spec.agents < 2) throw std::invalid_argument("make_swarm: needs at least 2 quadcopters");
  if (spec.workload == SwarmWorkload::kSwap) {
    SwapSpec swap;
    swap.agents = spec.agents;
    swap.seed = spec.seed;
    return make_swap(swap);
  }
  const int n = spec.agents;
  std::mt19937_64 rng(spec.seed);
  const double side = spec.spacing * std::sqrt(static_cast<double>(n));
  std::uniform_real_distribution<double> in_box(0.0, side), offset(-spec.target_offset, spec.target_offset);

  Scenario s;
  s.name = "generated swarm of " + std::to_string(n);
  s.source = "swarm(" + std::to_string(n) + ")";
  s.seed = spec.seed;
  s.dt = 0.1;
  s.duration = 1e4;
  s.controller.period = s.dt;
  s.controller.collision.sensing_radius = spec.sensing_radius;
  s.noise.position_stddev = 0.01;

  SpacedSet starts(spec.min_start_distance), targets(spec.min_start_distance);
  std::vector<Eigen::Vector2d> x, d;
  while (static_cast<int>(x.size()) < n) {
    const Eigen::Vector2d p(in_box(rng), in_box(rng));
    if (!starts.fits(p)) continue;
    starts.add(p);
    x.push_back(p);
  }
  for (int i = 0; i < n; ++i) {
    Eigen::Vector2d t = x[i];
    for (int attempt = 0; attempt < 50; ++attempt) {
      const Eigen::Vector2d c = x[i] + Eigen::Vector2d(offset(rng), offset(rng));
      if (targets.fits(c)) {
        t = c;
        break;
      }
    }
    if (!targets.fits(t)) t = x[i];  // the start itself is spaced from every start
    targets.add(t);
    d.push_back(t);
  }
  for (int i = 0; i < n; ++i)
    s.agents.push_back({Eigen::Vector3d(x[i].x(), x[i].y(), 1.0), Eigen::Vector3d(d[i].x(), d[i].y(), 1.0), true});

  // Symmetric k-nearest graph (setup only, so all pairs are fine here).
  s.adjacency = Eigen::MatrixXi::Zero(n, n);
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) {
    std::iota(order.begin(), order.end(), 0);
    const int k = std::min(spec.k_nearest, n - 1);
    std::partial_sort(order.begin(), order.begin() + k + 1, order.end(),
                      [&](int a, int b) { return (x[a] - x[i]).squaredNorm() < (x[b] - x[i]).squaredNorm(); });
    for (int m = 1; m <= k; ++m) s.adjacency(i, order[m]) = s.adjacency(order[m], i) = 1;
  }
  // Join the components: link the closest pair between the component of 0 and the rest.
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (s.adjacency(i, j)) parent[find(parent, i)] = find(parent, j);
  for (;;) {
    const int root = find(parent, 0);
    double best = INFINITY;
    int bi = -1, bj = -1;
    for (int i = 0; i < n; ++i) {
      if (find(parent, i) != root) continue;
      for (int j = 0; j < n; ++j)
        if (find(parent, j) != root && (x[i] - x[j]).norm() < best) {
          best = (x[i] - x[j]).norm();
          bi = i;
          bj = j;
        }
    }
    if (bi < 0) break;
    s.adjacency(bi, bj) = s.adjacency(bj, bi) = 1;
    parent[find(parent, bj)] = root;
  }
  double longest = 0.0;
  int degree = 0;
  for (int i = 0; i < n; ++i) {
    degree = std::max(degree, static_cast<int>(s.adjacency.row(i).count()));
    for (int j = 0; j < n; ++j)
      if (s.adjacency(i, j)) longest = std::max(longest, (x[i] - x[j]).norm());
  }
  s.controller.connectivity.max_distance = std::max(1.5 * longest, s.controller.collision.safety_distance + 1.0);
  s.controller.max_neighbours = std::max(16, degree);
  s.controller.max_sensed = std::max(16, degree);

  // Columns away from every start and target.
  const int columns = static_cast<int>(std::lround(spec.columns_per_agent * n));
  const double radius = 0.15, keep_out = s.controller.collision.safety_distance + radius + 0.3;
  SpacedSet used(keep_out);
  for (const auto& p : x) used.add(p);
  for (const auto& p : d) used.add(p);
  for (int c = 0, attempts = 0; c < columns && attempts < 100 * columns; ++attempts) {
    const Eigen::Vector2d p(in_box(rng), in_box(rng));
    if (!used.fits(p)) continue;
    s.obstacles.push_back(Obstacle::cylinder(p, radius));
    ++c;
  }
  return s;
}

namespace {
double process_cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double load_average() {
  std::ifstream f("/proc/loadavg");
  double load = 0.0;
  f >> load;
  return load;
}

double rss_mb() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
  return 0.0;
}
}  // namespace

SwarmBenchResult bench_swarm(const SwarmSpec& spec, int steps, int warmup, int threads) {
  const Scenario s = make_swarm(spec);
  SimulatorOptions opt;
  opt.threads = threads;
  opt.record = false;
  Simulator sim(s, opt);
  SwarmBenchResult r;
  r.workload = spec.workload;
  r.agents = spec.agents;
  r.steps = steps;
  r.threads = threads;
  std::vector<double> ms, cpu;
  std::vector<float> solve;
  ms.reserve(static_cast<size_t>(steps));
  cpu.reserve(static_cast<size_t>(steps));
  solve.reserve(static_cast<size_t>(steps) * static_cast<size_t>(spec.agents));
  const int total = steps > 0 ? warmup + steps : std::numeric_limits<int>::max();
  for (int k = 0; k < total; ++k) {
    const double c0 = process_cpu_s();
    const auto t0 = std::chrono::steady_clock::now();
    if (!sim.step() && steps == 0) break;
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = process_cpu_s();
    if (k < warmup) continue;
    ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    cpu.push_back((c1 - c0) * 1e6 / spec.agents);
    for (int i = 0; i < spec.agents; ++i) {
      solve.push_back(sim.solve_us()[i]);
      r.relaxed += sim.statuses()[i] == AgentStatus::kRelaxed;
      r.fallback += sim.statuses()[i] == AgentStatus::kFallback;
    }
  }
  r.steps = static_cast<int>(ms.size());
  if (ms.empty()) throw std::invalid_argument("bench_swarm: the run ended during the warm-up");
  std::sort(ms.begin(), ms.end());
  std::sort(cpu.begin(), cpu.end());
  std::sort(solve.begin(), solve.end());
  auto rank = [](size_t size, double p) { return std::clamp<size_t>(static_cast<size_t>(std::ceil(p * static_cast<double>(size))), 1, size) - 1; };
  r.step_ms_median = ms[rank(ms.size(), 0.5)];
  r.step_ms_p99 = ms[rank(ms.size(), 0.99)];
  r.realtime_factor = s.dt * 1e3 / r.step_ms_median;
  r.agent_us = r.step_ms_median * 1e3 / spec.agents;
  r.cpu_us_per_agent = cpu[rank(cpu.size(), 0.5)];
  r.solve_us_median = solve[rank(solve.size(), 0.5)];
  r.rss_mb = rss_mb();
  r.load_average = load_average();
  return r;
}

std::string swarm_bench_json(const std::vector<SwarmBenchResult>& results) {
  nlohmann::ordered_json j;
  j["swarm"] = nlohmann::ordered_json::array();
  for (const auto& r : results)
    j["swarm"].push_back({{"workload", to_string(r.workload)},
                          {"agents", r.agents},
                          {"step_ms_median", r.step_ms_median},
                          {"step_ms_p99", r.step_ms_p99},
                          {"realtime_factor", r.realtime_factor},
                          {"rss_mb", r.rss_mb},
                          {"agent_us", r.agent_us},
                          {"cpu_us_per_agent", r.cpu_us_per_agent},
                          {"solve_us_median", r.solve_us_median},
                          {"steps", r.steps},
                          {"threads", r.threads},
                          {"relaxed", r.relaxed},
                          {"fallback", r.fallback},
                          {"load_average", r.load_average}});
  return j.dump(2) + "\n";
}

}  // namespace fmpc::sim
