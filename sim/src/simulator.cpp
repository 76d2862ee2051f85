#include <fmpc/sim/simulator.hpp>

#include "grid.hpp"

#include <algorithm>
#include <atomic>
#include <barrier>
#include <cmath>
#include <functional>
#include <limits>
#include <thread>

namespace fmpc::sim {

const char* to_string(AgentStatus s) {
  switch (s) {
    case AgentStatus::kOptimal: return "optimal";
    case AgentStatus::kRelaxed: return "relaxed";
    case AgentStatus::kFallback: return "fallback";
    case AgentStatus::kUncontrolled: return "uncontrolled";
  }
  return "?";
}

AgentStatus agent_status(StepStatus s) {
  switch (s) {
    case StepStatus::kOptimal: return AgentStatus::kOptimal;
    case StepStatus::kRelaxed: return AgentStatus::kRelaxed;
    case StepStatus::kFallback: return AgentStatus::kFallback;
  }
  return AgentStatus::kFallback;
}

void Trajectory::reserve(int n, int records) {
  agents = n;
  const size_t total = static_cast<size_t>(n) * static_cast<size_t>(records);
  step.reserve(records);
  time.reserve(records);
  position.reserve(total);
  command.reserve(total);
  status.reserve(total);
  solve_us.reserve(total);
}

double formation_error(std::span<const Eigen::Vector3d> x, const std::vector<AgentSpec>& agents) {
  double worst = 0.0;
  const size_t n = x.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d zi = x[i] - agents[i].displacement;  // Eq. 2: virtual agent
    for (size_t j = i + 1; j < n; ++j)
      worst = std::max(worst, (zi - (x[j] - agents[j].displacement)).squaredNorm());
  }
  return std::sqrt(worst);
}

namespace {

std::uint64_t mix(std::uint64_t x) {  // splitmix64 finaliser
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

//! Standard normal 3-vector, a pure function of (seed, step, receiver, sender): counter-based
//! streams, so results do not depend on threads or query order.
Eigen::Vector3d gaussian3(std::uint64_t seed, std::uint64_t k, std::uint64_t i, std::uint64_t j) {
  std::uint64_t h = mix(seed ^ mix(k ^ mix(i ^ mix(j ^ 0x6A09E667F3BCC909ull))));
  double u[4];
  for (double& v : u) {
    h = mix(h);
    v = (static_cast<double>(h >> 11) + 0.5) * 0x1.0p-53;  // in (0, 1)
  }
  constexpr double kTwoPi = 6.283185307179586;
  const double r0 = std::sqrt(-2.0 * std::log(u[0])), r1 = std::sqrt(-2.0 * std::log(u[2]));
  return {r0 * std::cos(kTwoPi * u[1]), r0 * std::sin(kTwoPi * u[1]), r1 * std::cos(kTwoPi * u[3])};
}

//! Persistent workers for phase 1: run(fn) calls fn(worker) on every worker, the caller being
//! worker 0, and returns when all are done. No allocation per call.
class Workers {
 public:
  explicit Workers(int count) : count_(std::max(1, count)), start_(count_), done_(count_) {
    for (int w = 1; w < count_; ++w) threads_.emplace_back([this, w] { loop(w); });
  }
  ~Workers() {
    if (count_ > 1) {
      stop_ = true;
      start_.arrive_and_wait();
    }
    for (auto& t : threads_) t.join();
  }
  int count() const { return count_; }
  template <class F>
  void run(F& fn) {
    if (count_ == 1) {
      fn(0);
      return;
    }
    job_ = &fn;
    call_ = [](void* f, int w) { (*static_cast<F*>(f))(w); };
    start_.arrive_and_wait();
    fn(0);
    done_.arrive_and_wait();
  }

 private:
  void loop(int w) {
    for (;;) {
      start_.arrive_and_wait();
      if (stop_) return;
      call_(job_, w);
      done_.arrive_and_wait();
    }
  }
  int count_;
  std::barrier<> start_, done_;
  std::vector<std::thread> threads_;
  void* job_ = nullptr;
  void (*call_)(void*, int) = nullptr;
  bool stop_ = false;
};

struct Agent {
  std::unique_ptr<Controller> controller;       //!< null when not controlled
  std::vector<int> neighbours;                  //!< N_i, increasing ids
  std::vector<AgentMessage> inbox;              //!< (|N_i|) this step's messages
  std::vector<SensedAgent> sensed;              //!< (<= max_sensed) this step's sensed quadcopters
  std::array<Eigen::Vector3d, kMaxHorizon> plan{};  //!< U_i* of the latest compute
  int plan_length = 0;
};

struct Scratch {
  std::vector<std::pair<double, int>> candidates;  //!< (distance, id), sized n
};

}  // namespace

struct Simulator::Impl {
  Scenario sc;
  SimulatorOptions opt;
  std::unique_ptr<Plant> plant;
  std::vector<Agent> agents;
  std::vector<AgentMessage> broadcast;  //!< (n) what each quadcopter broadcasts at this step
  std::vector<Eigen::Vector3d> commands;
  std::vector<AgentStatus> statuses;
  std::vector<float> solve_us;
  std::vector<Scratch> scratch;         //!< one per worker
  detail::Grid2 grid;
  bool use_grid = false;
  Workers workers;
  std::atomic<int> next{0};
  int k = 0;
  int settled = 0;
  bool finished = false;
  Trajectory traj;

  Impl(const Scenario& s, SimulatorOptions o) : sc(s), opt(o), workers(o.threads) {}

  int n() const { return sc.size(); }
  double t() const { return k * sc.dt; }

  Eigen::Vector3d noisy(int receiver, int sender, const Eigen::Vector3d& x) const {
    if (sc.noise.position_stddev == 0.0) return x;
    return x + sc.noise.position_stddev * gaussian3(sc.seed, static_cast<std::uint64_t>(k),
                                                    static_cast<std::uint64_t>(receiver), static_cast<std::uint64_t>(sender));
  }

  void compute_agent(int i, Scratch& scr) {
    Agent& a = agents[i];
    const auto x = plant->positions();
    if (!a.controller) {
      commands[i].setZero();
      statuses[i] = AgentStatus::kUncontrolled;
      solve_us[i] = 0.0f;
      return;
    }
    // Messages of the graph neighbours, positions with this receiver's noise.
    for (size_t m = 0; m < a.neighbours.size(); ++m) {
      const AgentMessage& src = broadcast[a.neighbours[m]];
      AgentMessage& dst = a.inbox[m];
      dst.id = src.id;
      dst.stamp = src.stamp;
      dst.position = noisy(i, src.id, src.position);
      dst.plan_stamp = src.plan_stamp;
      dst.plan_length = src.plan_length;
      std::copy_n(src.plan.begin(), src.plan_length, dst.plan.begin());
    }
    // Sensing: every other quadcopter within the sensing radius (collision plane), nearest first.
    const auto& cs = sc.controller.collision;
    const bool planar = sc.planar();
    auto& cand = scr.candidates;
    cand.clear();
    auto consider = [&](int j) {
      if (j == i) return;
      const Eigen::Vector3d d = x[j] - x[i];
      const double dist = planar ? d.head<2>().norm() : d.norm();
      if (dist <= cs.sensing_radius) cand.emplace_back(dist, j);
    };
    if (use_grid) {
      grid.query(x[i], cs.sensing_radius, consider);
    } else {
      for (int j = 0; j < n(); ++j) consider(j);
    }
    const size_t keep = std::min(cand.size(), static_cast<size_t>(sc.controller.max_sensed));
    std::partial_sort(cand.begin(), cand.begin() + static_cast<std::ptrdiff_t>(keep), cand.end());
    a.sensed.resize(keep);  // capacity reserved at setup
    for (size_t s = 0; s < keep; ++s) a.sensed[s] = SensedAgent{cand[s].second, noisy(i, cand[s].second, x[cand[s].second])};

    StepInput in;
    in.time = t();
    in.position = x[i];
    in.messages = a.inbox;
    in.sensed = a.sensed;
    in.obstacles = sc.obstacles;
    if (opt.observer) opt.observer(i, in);
    const StepOutput& out = a.controller->step(in);
    Eigen::Vector3d u = out.command;
    AgentStatus st = agent_status(out.status);
    if (!u.allFinite()) {  // never propagate a NaN into the plant
      u.setZero();
      st = AgentStatus::kFallback;
    }
    commands[i] = u;
    statuses[i] = st;
    solve_us[i] += static_cast<float>(out.solve_us);
    a.plan_length = static_cast<int>(std::min<size_t>(out.plan.size(), kMaxHorizon));
    std::copy_n(out.plan.begin(), a.plan_length, a.plan.begin());
  }

  void pass() {
    next.store(0, std::memory_order_relaxed);
    auto job = [this](int w) {
      constexpr int kChunk = 8;
      for (;;) {
        const int b = next.fetch_add(kChunk, std::memory_order_relaxed);
        if (b >= n()) return;
        const int e = std::min(n(), b + kChunk);
        for (int i = b; i < e; ++i) compute_agent(i, scratch[w]);
      }
    };
    workers.run(job);
  }

  //! Fills the broadcast of every quadcopter: position x_j(k), plan of `plan_time`.
  void publish(double plan_time, bool with_plans) {
    const auto x = plant->positions();
    const bool share = sc.controller.architecture == Architecture::kDistributed;
    for (int j = 0; j < n(); ++j) {
      AgentMessage& m = broadcast[j];
      m.id = j;
      m.stamp = t();
      m.position = x[j];
      m.plan_stamp = plan_time;
      m.plan_length = 0;
      if (share && with_plans) {
        const Agent& a = agents[j];
        if (a.controller) {
          m.plan_length = a.plan_length;
          std::copy_n(a.plan.begin(), a.plan_length, m.plan.begin());
        } else {  // hovering: a zero plan, truthfully
          m.plan_length = sc.controller.control_horizon;
          std::fill_n(m.plan.begin(), m.plan_length, Eigen::Vector3d::Zero());
        }
      }
    }
  }

  void compute() {
    std::fill(solve_us.begin(), solve_us.end(), 0.0f);
    const auto x = plant->positions();
    use_grid = !opt.brute_force && std::isfinite(sc.controller.collision.sensing_radius) && n() > 32;
    if (use_grid) grid.build(x, std::max(sc.controller.collision.sensing_radius, 1e-3));
    // Uncontrolled quadcopters share their zero plan from the start; others from step 1 on.
    publish(k > 0 ? t() - sc.dt : t(), true);
    if (k == 0)
      for (int j = 0; j < n(); ++j)
        if (agents[j].controller) broadcast[j].plan_length = 0;
    pass();
    if (sc.second_pass) {  // re-broadcast the first-pass plans, stamped t_k, and solve again
      publish(t(), true);
      pass();
    }
  }

  void record() {
    traj.step.push_back(k);
    traj.time.push_back(t());
    const auto x = plant->positions();
    for (int i = 0; i < n(); ++i) {
      traj.position.push_back(x[i]);
      traj.command.push_back(commands[i]);
      traj.status.push_back(statuses[i]);
      traj.solve_us.push_back(solve_us[i]);
    }
  }

  bool settled_now() {
    if (!sc.success.stop_when_settled) return false;
    double speed = 0.0;
    for (const auto& u : commands) speed = std::max(speed, u.cwiseAbs().maxCoeff());
    if (speed <= sc.success.settle_speed &&
        formation_error(plant->positions(), sc.agents) <= sc.success.formation_tolerance)
      ++settled;
    else
      settled = 0;
    return settled >= sc.success.settle_steps;
  }
};

Simulator::Simulator(const Scenario& scenario, SimulatorOptions options)
    : impl_(std::make_unique<Impl>(scenario, options)) {
  auto& m = *impl_;
  validate_scenario(m.sc);
  m.plant = make_plant(m.sc);
  const int n = m.n();
  const auto& cs = m.sc.controller;
  std::vector<std::vector<Eigen::Vector3d>> reference;
  if (cs.reference == ReferenceKind::kPredefined) {  // Eq. 33 from z(0) = x(0) - d
    std::vector<Eigen::Vector3d> z0;
    for (const auto& a : m.sc.agents) z0.push_back(a.position - a.displacement);
    reference = predefined_references(m.sc.adjacency, z0, m.sc.dt, m.sc.reference_step,
                                      m.sc.steps() + cs.prediction_horizon + 1);
  }
  m.agents.resize(n);
  for (int i = 0; i < n; ++i) {
    Agent& a = m.agents[i];
    a.neighbours = m.sc.neighbours(i);
    a.inbox.resize(a.neighbours.size());
    a.sensed.reserve(cs.max_sensed);
    if (!m.sc.agents[i].controlled) continue;
    FormationData f;
    f.id = i;
    f.displacement = m.sc.agents[i].displacement;
    for (int j : a.neighbours) f.neighbours.push_back({j, m.sc.agents[j].displacement});
    if (!reference.empty()) f.predefined_reference = reference[i];
    try {
      a.controller = std::make_unique<Controller>(cs, f);
    } catch (const std::invalid_argument& e) {
      throw ScenarioError(m.sc.source + ": controller: " + e.what());
    }
  }
  m.broadcast.resize(n);
  m.commands.assign(n, Eigen::Vector3d::Zero());
  m.statuses.assign(n, AgentStatus::kOptimal);
  m.solve_us.assign(n, 0.0f);
  m.scratch.resize(m.workers.count());
  for (auto& s : m.scratch) s.candidates.reserve(n);
  if (m.opt.record) m.traj.reserve(n, m.sc.steps() / std::max(1, m.opt.record_every) + 2);
  m.traj.agents = n;
}

Simulator::~Simulator() = default;

const Scenario& Simulator::scenario() const { return impl_->sc; }
int Simulator::step_index() const { return impl_->k; }
double Simulator::time() const { return impl_->t(); }
std::span<const Eigen::Vector3d> Simulator::positions() const { return impl_->plant->positions(); }
std::span<const Eigen::Vector3d> Simulator::commands() const { return impl_->commands; }
std::span<const AgentStatus> Simulator::statuses() const { return impl_->statuses; }
std::span<const float> Simulator::solve_us() const { return impl_->solve_us; }
bool Simulator::finished() const { return impl_->finished; }
const Trajectory& Simulator::trajectory() const { return impl_->traj; }

void Simulator::compute() { impl_->compute(); }

void Simulator::advance() {
  impl_->plant->advance(impl_->commands, impl_->sc.dt);
  ++impl_->k;
}

bool Simulator::step() {
  auto& m = *impl_;
  if (m.finished) return false;
  m.compute();
  const bool settled = m.settled_now();
  const bool last = m.k >= m.sc.steps() || settled;
  if (m.opt.record && (last || m.k % std::max(1, m.opt.record_every) == 0)) m.record();
  if (last) {
    m.finished = true;
    m.traj.stopped_early = settled && m.k < m.sc.steps();
    return false;
  }
  advance();
  return true;
}

const Trajectory& Simulator::run() {
  while (step()) {
  }
  return impl_->traj;
}

}  // namespace fmpc::sim
