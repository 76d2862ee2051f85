#include <fmpc/sim/metrics.hpp>
#include <fmpc/sim/safety_check.hpp>
#include <fmpc/sim/simulator.hpp>
#include <fmpc/sim/swap.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <random>
#include <thread>

namespace fmpc::sim {

const char* to_string(SwapShape s) { return s == SwapShape::kCircle ? "circle" : "sphere"; }

namespace {

constexpr double kPi = 3.14159265358979323846;

//! N points of the spherical Fibonacci lattice on the unit sphere.
std::vector<Eigen::Vector3d> fibonacci_sphere(int n) {
  std::vector<Eigen::Vector3d> p(static_cast<size_t>(n));
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    p[i] = Eigen::Vector3d(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return p;
}

double min_pairwise(const std::vector<Eigen::Vector3d>& p) {
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < p.size(); ++i)
    for (size_t j = i + 1; j < p.size(); ++j) best = std::min(best, (p[i] - p[j]).norm());
  return best;
}

//! Unit directions of the starts: the circle's N equally spaced angles, or the Fibonacci lattice.
std::vector<Eigen::Vector3d> unit_starts(const SwapSpec& s) {
  if (s.shape == SwapShape::kSphere) return fibonacci_sphere(s.agents);
  std::vector<Eigen::Vector3d> p(static_cast<size_t>(s.agents));
  for (int i = 0; i < s.agents; ++i) {
    const double a = 2.0 * kPi * i / s.agents;
    p[i] = Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
  }
  return p;
}

Eigen::Vector3d centre(const SwapSpec& s, double radius) {
  return s.shape == SwapShape::kSphere ? Eigen::Vector3d(0.0, 0.0, radius + 1.0) : Eigen::Vector3d(0.0, 0.0, 1.0);
}

std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

}  // namespace

double swap_radius(const SwapSpec& s) {
  const double spacing = 2.0 * (s.safety_distance + s.perturbation);  // unperturbed neighbours
  double unit_spacing;                                                // at radius 1
  if (s.shape == SwapShape::kCircle)
    unit_spacing = 2.0 * std::sin(kPi / s.agents);
  else
    unit_spacing = min_pairwise(fibonacci_sphere(s.agents));
  return std::max(s.min_radius, spacing / unit_spacing);
}

Eigen::MatrixXi power_of_two_graph(int n) {
  Eigen::MatrixXi a = Eigen::MatrixXi::Zero(n, n);
  for (int i = 0; i < n; ++i)
    for (int jump = 1; jump < n; jump *= 2) {
      if (2 * jump > n && jump != 1) break;
      a(i, (i + jump) % n) = a((i + jump) % n, i) = 1;
    }
  a.diagonal().setZero();
  return a;
}

const char* swap_graph_name(const SwapSpec& spec) {
  return spec.agents <= spec.complete_up_to ? "complete" : "powers-of-two";
}

double swap_lower_bound(const SwapSpec& s) { return 2.0 * swap_radius(s) / s.velocity_limit; }

Scenario make_swap(const SwapSpec& spec) {
  if (spec.agents < 2) throw std::invalid_argument("make_swap: needs at least 2 quadcopters");
  const int n = spec.agents;
  const double R = swap_radius(spec);
  const Eigen::Vector3d c = centre(spec, R);
  const bool sphere = spec.shape == SwapShape::kSphere;
  std::mt19937_64 rng(mix64(spec.seed ^ mix64(static_cast<std::uint64_t>(n) * 2 + (sphere ? 1 : 0))));
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  auto jitter = [&] {  // uniform in the disc (circle) or ball (sphere) of radius `perturbation`
    for (;;) {
      const Eigen::Vector3d v(unit(rng), unit(rng), sphere ? unit(rng) : 0.0);
      if (v.squaredNorm() <= 1.0) return Eigen::Vector3d(spec.perturbation * v);
    }
  };
  Scenario s;
  s.name = std::string("antipodal ") + to_string(spec.shape) + " swap of " + std::to_string(n);
  s.source = "swap(" + std::string(to_string(spec.shape)) + ", " + std::to_string(n) + ")";
  s.seed = spec.seed;
  s.dt = 0.1;
  s.duration = std::ceil(4.0 * swap_lower_bound(spec) + 60.0);
  const auto dirs = unit_starts(spec);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p = c + R * dirs[i] + jitter();
    // The formation is the reflected start configuration: slot of i at c - (p_i - c).
    s.agents.push_back({p, -(p - c), true});
  }
  s.adjacency = n <= spec.complete_up_to ? complete_graph(n) : power_of_two_graph(n);
  auto& cs = s.controller;
  cs.architecture = spec.architecture;
  cs.period = s.dt;
  cs.velocity_min = Eigen::Vector3d::Constant(-spec.velocity_limit);
  cs.velocity_max = Eigen::Vector3d::Constant(spec.velocity_limit);
  cs.collision.safety_distance = spec.safety_distance;
  cs.collision.plane = sphere ? Plane::kXYZ : Plane::kXY;
  cs.connectivity.constraints = ConstraintMode::kNone;
  cs.max_neighbours = static_cast<int>(s.adjacency.rowwise().sum().maxCoeff());
  s.noise.position_stddev = spec.noise;
  s.network.drop = spec.drop;
  s.network.delay = spec.delay;
  s.network.seed = spec.seed;
  s.success.stop_when_settled = true;
  return s;
}

SwapRun run_swap(const Scenario& sc) {
  SimulatorOptions opt;
  opt.cpu_time = true;  // step cost as CPU time: the runs share the cores with each other
  Simulator sim(sc, opt);
  const Trajectory& tr = sim.run();
  const Summary sum = summarize(sc, tr);
  const ContinuousSafety cs = continuous_safety(tr, sc.planar(), sc.controller.collision.safety_distance);
  SwapRun r;
  r.min_distance = cs.min_distance.value_or(std::numeric_limits<double>::infinity());
  r.collision = cs.unsafe_periods > 0 || sum.collisions > 0;
  r.success = sum.converged_step.has_value() && !r.collision;
  r.makespan = sum.converged_step ? *sum.converged_step * sc.dt : std::nan("");
  std::vector<double> ratio;
  const int last = tr.records() - 1;
  for (int i = 0; i < tr.agents; ++i) {
    const double straight = (tr.x(last, i) - tr.x(0, i)).norm();
    if (straight > 1e-9) ratio.push_back(sum.path_length[i] / straight);
  }
  r.path_ratio = median(ratio);
  r.step_us.reserve(tr.status.size());
  for (size_t k = 0; k < tr.status.size(); ++k) {
    if (tr.status[k] == AgentStatus::kUncontrolled) continue;
    ++r.steps;
    r.fallback_steps += tr.status[k] == AgentStatus::kFallback;
    r.step_us.push_back(tr.solve_us[k]);
  }
  return r;
}

std::vector<SwapCell> experiment_swap(const SwapOptions& o) {
  struct Job {
    size_t cell;
    int run;
    double cost;  // for scheduling the largest first
  };
  std::vector<SwapCell> cells;
  std::vector<SwapSpec> specs;
  for (SwapShape shape : o.shapes)
    for (int n : o.agents)
      for (Architecture a : o.architectures) {
        SwapSpec sp;
        sp.agents = n;
        sp.shape = shape;
        sp.architecture = a;
        sp.drop = o.drop;
        sp.delay = o.delay;
        SwapCell c;
        c.shape = shape;
        c.agents = n;
        c.architecture = a;
        c.drop = o.drop;
        c.delay = o.delay;
        c.runs = o.runs;
        c.radius = swap_radius(sp);
        c.graph = swap_graph_name(sp);
        c.makespan_lower_bound_s = swap_lower_bound(sp);
        cells.push_back(c);
        specs.push_back(sp);
      }
  std::vector<Job> jobs;
  for (size_t c = 0; c < cells.size(); ++c)
    for (int r = 0; r < o.runs; ++r) jobs.push_back({c, r, static_cast<double>(cells[c].agents) * cells[c].agents * cells[c].radius});
  std::stable_sort(jobs.begin(), jobs.end(), [](const Job& a, const Job& b) { return a.cost > b.cost; });
  std::vector<std::vector<SwapRun>> runs(cells.size(), std::vector<SwapRun>(static_cast<size_t>(o.runs)));
  std::atomic<size_t> next{0};
  std::atomic<int> done{0};
  std::mutex mu;
  std::exception_ptr error;
  auto work = [&] {
    for (;;) {
      const size_t j = next.fetch_add(1);
      if (j >= jobs.size()) return;
      try {
        SwapSpec sp = specs[jobs[j].cell];
        sp.seed = o.seed + static_cast<std::uint64_t>(jobs[j].run);
        runs[jobs[j].cell][static_cast<size_t>(jobs[j].run)] = run_swap(make_swap(sp));
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
        next.store(jobs.size());
        return;
      }
      const int d = done.fetch_add(1) + 1;
      if (o.progress) {
        std::lock_guard<std::mutex> lock(mu);
        o.progress(d, static_cast<int>(jobs.size()));
      }
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < std::max(1, o.threads); ++w) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);

  for (size_t c = 0; c < cells.size(); ++c) {
    SwapCell& cell = cells[c];
    std::vector<double> makespan, ratio;
    std::vector<float> us;
    long fallback = 0, steps = 0;
    cell.min_distance = std::numeric_limits<double>::infinity();
    for (const SwapRun& r : runs[c]) {
      cell.successes += r.success;
      cell.collision_runs += r.collision;
      cell.min_distance = std::min(cell.min_distance, r.min_distance);
      if (!std::isnan(r.makespan)) makespan.push_back(r.makespan);
      ratio.push_back(r.path_ratio);
      us.insert(us.end(), r.step_us.begin(), r.step_us.end());
      fallback += r.fallback_steps;
      steps += r.steps;
    }
    cell.makespan_median_s = median(makespan);
    cell.path_ratio_median = median(ratio);
    if (!us.empty()) {
      std::sort(us.begin(), us.end());
      const size_t rank = static_cast<size_t>(std::ceil(0.99 * static_cast<double>(us.size())));
      cell.step_us_p99 = us[std::clamp<size_t>(rank, 1, us.size()) - 1];
      cell.step_us_max = us.back();
    }
    cell.fallback_share = steps > 0 ? static_cast<double>(fallback) / static_cast<double>(steps) : 0.0;
  }
  std::filesystem::create_directories(o.out);
  write_file_atomic(o.out + "/swap.csv", swap_csv(cells));
  return cells;
}

namespace {
std::string num(double v, const char* f = "%.4g") {
  if (std::isnan(v)) return "";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
}  // namespace

std::string swap_csv(const std::vector<SwapCell>& cells) {
  std::string s =
      "shape,agents,architecture,drop,delay,runs,successes,collision_runs,min_distance,makespan_median_s,"
      "makespan_lower_bound_s,path_ratio_median,step_us_p99,step_us_max,fallback_share,radius,graph\n";
  for (const SwapCell& c : cells)
    s += std::string(to_string(c.shape)) + "," + std::to_string(c.agents) + "," + to_string(c.architecture) + "," +
         num(c.drop) + "," + num(c.delay) + "," + std::to_string(c.runs) + "," + std::to_string(c.successes) + "," +
         std::to_string(c.collision_runs) + "," + num(c.min_distance, "%.4f") + "," + num(c.makespan_median_s, "%.2f") +
         "," + num(c.makespan_lower_bound_s, "%.2f") + "," + num(c.path_ratio_median, "%.3f") + "," +
         num(c.step_us_p99, "%.1f") + "," + num(c.step_us_max, "%.1f") + "," + num(c.fallback_share, "%.5f") + "," +
         num(c.radius, "%.3f") + "," + c.graph + "\n";
  return s;
}

std::string swap_table(const std::vector<SwapCell>& cells) {
  std::string s =
      "shape   agents  architecture   drop  delay  success  collisions  min dist [m]  makespan [s]  bound [s]  ratio  path  "
      "step p99 [us]  step max [us]  fallback\n";
  char b[256];
  for (const SwapCell& c : cells) {
    std::snprintf(b, sizeof b, "%-6s  %6d  %-13s  %4.2f  %5.2f  %3d/%-3d  %10d  %12.3f  %12s  %9.2f  %5s  %4s  %13.0f  %13.0f  %7.3f%%\n",
                  to_string(c.shape), c.agents, to_string(c.architecture), c.drop, c.delay, c.successes, c.runs,
                  c.collision_runs, c.min_distance, num(c.makespan_median_s, "%.2f").c_str(), c.makespan_lower_bound_s,
                  num(c.makespan_median_s / c.makespan_lower_bound_s, "%.2f").c_str(), num(c.path_ratio_median, "%.2f").c_str(),
                  c.step_us_p99, c.step_us_max, 100.0 * c.fallback_share);
    s += b;
  }
  return s;
}

}  // namespace fmpc::sim
