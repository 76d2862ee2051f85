#include <fmpc/sim/simulator.hpp>
#include <fmpc/sim/predicted.hpp>

#include <fmpc/sim/agents.hpp>

#include "grid.hpp"

#include <algorithm>
#include <atomic>
#include <barrier>
#include <cmath>
#include <functional>
#include <limits>
#include <thread>

#include <time.h>

namespace fmpc::sim {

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

double formation_error(std::span<const Eigen::Vector3d> x, std::span<const Eigen::Vector3d> d,
                       const std::vector<AgentSpec>& agents, const Eigen::Vector3d* leader) {
  double worst = 0.0;
  const size_t n = x.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d zi = x[i] - d[i];
    if (leader != nullptr) {  // every controlled quadcopter at L + its slot's displacement
      if (agents[i].controlled) worst = std::max(worst, (zi - *leader).squaredNorm());
      continue;
    }
    for (size_t j = i + 1; j < n; ++j) worst = std::max(worst, (zi - (x[j] - d[j])).squaredNorm());
  }
  return std::sqrt(worst);
}

namespace {

//! CPU time of the calling thread [us] (POSIX thread CPU clock; not inflated by preemption).
double thread_cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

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

//! Uniform in [0, 1), a pure function of (seed, step, receiver, sender) like gaussian3.
double uniform01(std::uint64_t seed, std::uint64_t k, std::uint64_t i, std::uint64_t j) {
  const std::uint64_t h = mix(seed ^ mix(k ^ mix(i ^ mix(j ^ 0xBB67AE8584CAA73Bull))));
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

//! The network of issue 13 (NetworkSettings): what each quadcopter sent in the last `depth` steps
//! (its position and the plan it published), and which of those messages reach whom. A message
//! from j to i sent at step s is lost when uniform01(seed, s, i, j) < drop, otherwise it arrives
//! at step s + delay; the receiver holds the newest message that has arrived. Messages older than
//! `depth` steps are forgotten (with drop 0.5, all 64 lost has probability 5e-20).
class Network {
 public:
  static constexpr int kDepth = NetworkSettings::kMaxDelaySteps + 16;  // + 16 periods of loss to look back over
  void setup(const NetworkSettings& ns, double dt, int agents, int hu) {
    active_ = ns.active();
    if (!active_) return;
    drop_ = ns.drop;
    seed_ = ns.seed;
    delay_ = ns.delay_steps(dt);
    n_ = agents;
    hu_ = hu;
    x_.assign(static_cast<size_t>(kDepth) * n_, Eigen::Vector3d::Zero());
    plans_.assign(static_cast<size_t>(kDepth) * n_ * hu_, Eigen::Vector3d::Zero());
    len_.assign(static_cast<size_t>(kDepth) * n_, 0);
    stamp_.assign(kDepth, 0.0);
  }
  bool active() const { return active_; }
  //! Records what everyone sends at step k: positions x(k) and the published plans (stamped plan_stamp).
  void record(int k, std::span<const Eigen::Vector3d> x, const std::vector<Eigen::Vector3d>& plans,
              const std::vector<int>& len, double plan_stamp) {
    const size_t slot = static_cast<size_t>(k % kDepth);
    std::copy(x.begin(), x.end(), x_.begin() + static_cast<std::ptrdiff_t>(slot * n_));
    std::copy(plans.begin(), plans.end(), plans_.begin() + static_cast<std::ptrdiff_t>(slot * n_ * hu_));
    std::copy(len.begin(), len.end(), len_.begin() + static_cast<std::ptrdiff_t>(slot * n_));
    stamp_[slot] = plan_stamp;
  }
  //! The step whose message from j is the newest that i holds at step k, or -1 (none yet).
  int newest(int k, int i, int j) const {
    const int last = k - delay_;
    for (int sent = last; sent >= 0 && sent > k - kDepth; --sent)
      if (!(drop_ > 0.0) || uniform01(seed_, static_cast<std::uint64_t>(sent), static_cast<std::uint64_t>(i),
                                      static_cast<std::uint64_t>(j)) >= drop_)
        return sent;
    return -1;
  }
  const Eigen::Vector3d& position(int sent, int j) const { return x_[slot(sent) * n_ + j]; }
  int plan_length(int sent, int j) const { return len_[slot(sent) * n_ + j]; }
  const Eigen::Vector3d* plan(int sent, int j) const { return &plans_[(slot(sent) * n_ + j) * hu_]; }
  double plan_stamp(int sent) const { return stamp_[slot(sent)]; }

 private:
  static size_t slot(int sent) { return static_cast<size_t>(sent % kDepth); }
  bool active_ = false;
  double drop_ = 0.0;
  std::uint64_t seed_ = 1;
  int delay_ = 0, n_ = 0, hu_ = 1;
  std::vector<Eigen::Vector3d> x_, plans_;  //!< (depth x n), (depth x n x Hu)
  std::vector<int> len_;                    //!< (depth x n)
  std::vector<double> stamp_;               //!< (depth) plan stamp of each recorded step
};

}  // namespace

Eigen::Vector3d measurement_noise(const Scenario& sc, int step, int receiver, int sender) {
  return sc.noise.position_stddev * gaussian3(sc.seed, static_cast<std::uint64_t>(step), static_cast<std::uint64_t>(receiver),
                                              static_cast<std::uint64_t>(sender));
}

namespace {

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
};

//! One worker's buffers for the quadcopter it is computing: the controller input is assembled
//! here, not in per-quadcopter buffers, so it stays in the worker's cache from one quadcopter to
//! the next (a 1000-quadcopter swarm otherwise touches ~1000 cold inboxes per step). Aligned to
//! a cache line: the vectors' end pointers of two workers never share one (false sharing).
struct alignas(64) Scratch {
  std::vector<AgentMessage> inbox;                 //!< (|N_i|) messages, capacity the largest |N_i|
  std::vector<SensedAgent> sensed;                 //!< (<= max_sensed) sensed quadcopters
  std::vector<Obstacle> obstacles;                 //!< (<= max_obstacles) seen (finite sensing radius)
  NearestFirst nearby;                             //!< other quadcopters by distance, sized n
  NearestFirst seen;                               //!< obstacles by clearance, sized to the obstacles
};

}  // namespace

struct Simulator::Impl {
  Scenario sc;
  SimulatorOptions opt;
  std::unique_ptr<Plant> plant;
  std::vector<Agent> agents;
  // Published plans, double-buffered: agents write plans[1 - cur] while everyone reads plans[cur].
  int hu = 1;                            //!< Hu: plan slots per quadcopter
  std::vector<Eigen::Vector3d> plans[2]; //!< (n x Hu) [m/s]
  std::vector<int> plan_len[2];          //!< (n) valid entries (0: no plan)
  int cur = 0;
  double plan_stamp = 0.0;               //!< [s] when the published plans were computed
  bool share_plans = true;               //!< distributed architecture
  Network network;                       //!< message loss and delay (inactive: every message on time)
  std::vector<Eigen::Vector3d> commands;
  std::vector<AgentStatus> statuses;
  std::vector<float> solve_us;
  std::vector<Scratch> scratch;         //!< one per worker
  detail::Grid2 grid;
  bool use_grid = false;
  detail::Grid2 obstacle_grid;                 //!< static, over obstacle centres (finite sensing radius)
  double obstacle_reach = 0.0;                 //!< [m] largest centre-to-surface extent in x-y
  bool filter_obstacles = false;
  Workers workers;
  alignas(64) std::atomic<int> next{0};  //!< next quadcopter to compute; its own cache line
  char pad_[64 - sizeof(std::atomic<int>)] = {};  //!< keeps the fields below off that line
  int k = 0;
  SettleRule settle;
  bool finished = false;
  Trajectory traj;
  Mission mission;                          //!< issue 14 (does nothing without a mission)
  std::vector<Eigen::Vector3d> leader_path; //!< (Hp + 1) the leader along the horizon, this step
  std::vector<Eigen::Vector3d> neighbour_d; //!< scratch of apply_formation

  Impl(const Scenario& s, SimulatorOptions o) : sc(s), opt(o), workers(o.threads), mission(s) {}

  int n() const { return sc.size(); }
  double t() const { return k * sc.dt; }

  //! x as `receiver` measures it at step `at` (default: now).
  Eigen::Vector3d noisy(int receiver, int sender, const Eigen::Vector3d& x, int at = -1) const {
    if (sc.noise.position_stddev == 0.0) return x;
    return x + sc.noise.position_stddev * gaussian3(sc.seed, static_cast<std::uint64_t>(at < 0 ? k : at),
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
    // Messages of the graph neighbours, positions with this receiver's noise; with a network
    // model (issue 13), the newest message from each that has reached i.
    auto& inbox = scr.inbox;
    inbox.resize(a.neighbours.size());  // capacity reserved at setup
    size_t received = 0;
    for (size_t m = 0; m < a.neighbours.size(); ++m) {
      const int j = a.neighbours[m];
      AgentMessage& dst = inbox[received];
      dst.id = j;
      if (network.active()) {
        const int sent = network.newest(k, i, j);
        if (sent < 0) continue;  // nothing from j has arrived yet
        dst.stamp = sent * sc.dt;
        dst.position = noisy(i, j, network.position(sent, j), sent);
        dst.plan_stamp = network.plan_stamp(sent);
        dst.plan_length = share_plans ? network.plan_length(sent, j) : 0;
        std::copy_n(network.plan(sent, j), dst.plan_length, dst.plan.begin());
      } else {
        dst.stamp = t();
        dst.position = noisy(i, j, x[j]);
        dst.plan_stamp = plan_stamp;
        dst.plan_length = share_plans ? plan_len[cur][j] : 0;
        std::copy_n(plans[cur].begin() + static_cast<std::ptrdiff_t>(j) * hu, dst.plan_length, dst.plan.begin());
      }
      ++received;
    }
    inbox.resize(received);
    // Sensing: every other quadcopter within the sensing radius (collision plane), nearest first.
    const auto& cs = sc.controller.collision;
    const bool planar = sc.planar();
    scr.nearby.clear();
    auto consider = [&](int j) {
      if (j != i) scr.nearby.offer(j, plane_distance(x[j], x[i], planar), cs.sensing_radius);
    };
    if (use_grid) {
      grid.query(x[i], cs.sensing_radius, consider);
    } else {
      for (int j = 0; j < n(); ++j) consider(j);
    }
    const auto nearest = pick_sensed(scr.nearby, sc.controller);
    auto& sensed = scr.sensed;
    sensed.resize(nearest.size());  // capacity reserved at setup (sensing_capacity)
    for (size_t s = 0; s < nearest.size(); ++s) {
      const int j = nearest[s].id;
      // A neighbour's sensed position is its message's (one noisy observation per step); with
      // loss or delay the message may be old while sensing is current.
      const auto it = std::lower_bound(a.neighbours.begin(), a.neighbours.end(), j);
      sensed[s] = SensedAgent{j, !network.active() && it != a.neighbours.end() && *it == j
                                     ? inbox[static_cast<size_t>(it - a.neighbours.begin())].position
                                     : noisy(i, j, x[j])};
    }

    StepInput in;
    in.time = t();
    in.position = x[i];
    in.messages = inbox;
    in.sensed = sensed;
    in.obstacles = sc.obstacles;
    if (mission.gain(i) > 0.0) in.leader = {leader_path, mission.gain(i)};  // the leader along the horizon, this step's
    if (filter_obstacles) {  // obstacles within the sensing radius only, nearest first
      scr.seen.clear();
      auto see = [&](int o) { scr.seen.offer(o, clearance(sc.obstacles[o], x[i], planar), cs.sensing_radius); };
      if (opt.brute_force) {
        for (int o = 0; o < static_cast<int>(sc.obstacles.size()); ++o) see(o);
      } else {
        obstacle_grid.query(x[i], cs.sensing_radius + obstacle_reach, see);
      }
      const auto nearest_obstacles = scr.seen.pick(sc.controller.max_obstacles);
      scr.obstacles.resize(nearest_obstacles.size());
      for (size_t o = 0; o < nearest_obstacles.size(); ++o) scr.obstacles[o] = sc.obstacles[nearest_obstacles[o].id];
      in.obstacles = scr.obstacles;
    }
    if (opt.observer) opt.observer(i, in);
    const double cpu_start = opt.cpu_time ? thread_cpu_us() : 0.0;
    const StepOutput& out = a.controller->step(in);
    const double step_us = opt.cpu_time ? thread_cpu_us() - cpu_start : out.solve_us;
    Eigen::Vector3d u = out.command;
    AgentStatus st = agent_status(out.status);
    if (!u.allFinite()) {  // never propagate a NaN into the plant
      u.setZero();
      st = AgentStatus::kFallback;
    }
    commands[i] = u;
    statuses[i] = st;
    solve_us[i] += static_cast<float>(step_us);
    if (opt.plan_sink) opt.plan_sink->on_predicted(i, k, out.predicted);
    const int len = static_cast<int>(std::min<size_t>(out.plan.size(), static_cast<size_t>(hu)));
    plan_len[1 - cur][i] = len;
    std::copy_n(out.plan.begin(), len, plans[1 - cur].begin() + static_cast<std::ptrdiff_t>(i) * hu);
  }

  void pass() {
    next.store(0, std::memory_order_relaxed);
    auto job = [this](int w) {
      constexpr int kChunk = 16;  // per-quadcopter outputs of two workers rarely share a cache line
      for (;;) {
        const int b = next.fetch_add(kChunk, std::memory_order_relaxed);
        if (b >= n()) return;
        const int e = std::min(n(), b + kChunk);
        for (int i = b; i < e; ++i) compute_agent(i, scratch[w]);
      }
    };
    workers.run(job);
  }

  //! Publishes the plans just computed (stamped plan_time): a buffer swap, no copy.
  void publish(double plan_time) {
    cur = 1 - cur;
    plan_stamp = plan_time;
  }

  //! The mission's events due at t_k (a formation change: every controller's displacements) and
  //! the leader along the horizon, the same for every informed quadcopter.
  void advance_mission() {
    if (mission.advance(t()))
      for (auto& a : agents)
        if (a.controller) apply_formation(*a.controller, mission, neighbour_d);
    if (mission.has_leader()) mission.preview(t(), sc.dt, leader_path);
  }

  void compute() {
    advance_mission();
    std::fill(solve_us.begin(), solve_us.end(), 0.0f);
    const auto x = plant->positions();
    use_grid = !opt.brute_force && std::isfinite(sc.controller.collision.sensing_radius) && n() > 32;
    if (use_grid) grid.build(x, std::max(sc.controller.collision.sensing_radius, 1e-3));
    // The plans of step k-1 (none at k = 0; uncontrolled quadcopters always share a zero plan).
    if (k > 0) publish(t() - sc.dt);
    if (network.active()) network.record(k, x, plans[cur], plan_len[cur], plan_stamp);
    pass();
    if (sc.second_pass) {  // re-broadcast the first-pass plans, stamped t_k, and solve again
      publish(t());
      pass();
    }
  }

  void record() {
    traj.append(k, t(), plant->positions(), commands, statuses, solve_us);
    if (mission.enabled()) mission.record(t(), traj.mission);
  }
};

Simulator::Simulator(const Scenario& scenario, SimulatorOptions options)
    : impl_(std::make_unique<Impl>(scenario, options)) {
  auto& m = *impl_;
  if (m.opt.check_scenario) validate_scenario(m.sc);
  m.plant = make_plant(m.sc);
  const int n = m.n();
  const auto& cs = m.sc.controller;
  const auto references = scenario_references(m.sc, m.mission);
  m.leader_path.assign(static_cast<size_t>(cs.prediction_horizon) + 1, Eigen::Vector3d::Zero());
  m.agents.resize(n);
  size_t max_degree = 0;
  for (int i = 0; i < n; ++i) {
    Agent& a = m.agents[i];
    a.neighbours = m.sc.neighbours(i);
    max_degree = std::max(max_degree, a.neighbours.size());
    if (!m.sc.agents[i].controlled) continue;
    try {
      a.controller = std::make_unique<Controller>(cs, formation_data(m.sc, i, references));
      if (m.opt.qp_sink) a.controller->set_qp_sink(m.opt.qp_sink);
    } catch (const std::invalid_argument& e) {
      throw ScenarioError(m.sc.source + ": controller: " + e.what());
    }
  }
  m.hu = cs.control_horizon;
  m.share_plans = cs.architecture == Architecture::kDistributed;
  for (int b = 0; b < 2; ++b) {
    m.plans[b].assign(static_cast<size_t>(n) * m.hu, Eigen::Vector3d::Zero());
    m.plan_len[b].assign(n, 0);
    for (int i = 0; i < n; ++i)
      if (!m.sc.agents[i].controlled) m.plan_len[b][i] = m.hu;  // hovering: a zero plan, truthfully
  }
  m.network.setup(m.sc.network, m.sc.dt, n, m.hu);
  m.commands.assign(n, Eigen::Vector3d::Zero());
  m.statuses.assign(n, AgentStatus::kOptimal);
  m.solve_us.assign(n, 0.0f);
  m.scratch.resize(m.workers.count());
  for (auto& s : m.scratch) {
    s.inbox.reserve(max_degree);
    s.sensed.reserve(static_cast<size_t>(sensing_capacity(cs)));
    s.obstacles.reserve(static_cast<size_t>(std::max(0, cs.max_obstacles)));
    s.nearby.reserve(n);
    s.seen.reserve(static_cast<int>(m.sc.obstacles.size()));
  }
  // A finite sensing radius: each quadcopter sees the obstacles within it, through a static grid.
  m.filter_obstacles = std::isfinite(cs.collision.sensing_radius) && !m.sc.obstacles.empty();
  if (m.filter_obstacles) {
    std::vector<Eigen::Vector3d> centres;
    for (const auto& o : m.sc.obstacles) {
      if (o.type == Obstacle::Type::kBox) {
        centres.push_back(0.5 * (o.min + o.max));
        m.obstacle_reach = std::max(m.obstacle_reach, 0.5 * (o.max - o.min).head<2>().norm());
      } else {
        centres.push_back(o.center);
        m.obstacle_reach = std::max(m.obstacle_reach, o.radius);
      }
    }
    m.obstacle_grid.build(centres, std::max(cs.collision.sensing_radius, 1e-3));
  }
  if (m.opt.record) m.traj.reserve(n, m.sc.steps() / std::max(1, m.opt.record_every) + 2);
  if (m.opt.record && m.mission.enabled()) m.traj.mission.reserve(n, m.sc.steps() / std::max(1, m.opt.record_every) + 2);
  m.traj.agents = n;
}

Simulator::~Simulator() = default;

const Scenario& Simulator::scenario() const { return impl_->sc; }
int Simulator::step_index() const { return impl_->k; }
double Simulator::time() const { return impl_->t(); }
std::span<const Eigen::Vector3d> Simulator::positions() const { return impl_->plant->positions(); }
const Plant& Simulator::plant() const { return *impl_->plant; }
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
  const bool settled = m.mission.enabled()
                           ? m.settle.update(m.sc, mission_formation_error(m.sc, m.mission, m.t(), m.plant->positions()),
                                             m.commands, mission_done(m.mission, m.t()))
                           : m.settle.update(m.sc, m.plant->positions(), m.commands);
  const bool last = m.k >= m.sc.steps() || settled;
  if (m.opt.record && (last || m.k % std::max(1, m.opt.record_every) == 0)) m.record();
  if (last) {
    m.finished = true;
    m.traj.stopped_early = settled && m.k < m.sc.steps();
    if (m.mission.enabled()) m.traj.mission.events = m.mission.events();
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
