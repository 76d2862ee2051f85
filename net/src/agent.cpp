// `fmpc agent`: one quadcopter's controller as its own process (runtime.hpp has the step
// semantics). Nothing here assumes a simulation: it reads poses (motion capture) and its
// neighbours' states, and writes its state and its velocity command.
#include "runtime_common.hpp"
#include "signals.hpp"

#include <fmpc/mpc/controller.hpp>
#include <fmpc/net/convert.hpp>
#include <fmpc/net/dds.hpp>
#include <fmpc/net/inbox.hpp>
#include <fmpc/net/mission_command.hpp>
#include <fmpc/net/runtime.hpp>
#include <fmpc/net/security.hpp>
#include <fmpc/net/stats.hpp>
#include <fmpc/net/topics.hpp>
#include <fmpc/net/validate.hpp>
#include <fmpc/sim/agents.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

namespace fmpc::net {

namespace {

constexpr double kEps = 1e-9;

//! One neighbour j of this agent: its state topic, its accepted messages in stamp order (waiting
//! for their release: lockstep rule, injected delay) and the last one released.
struct Neighbour {
  int id = -1;
  Reader<AgentStateMsg> reader;
  NeighbourInbox inbox;
  bool lost = false;                     //!< currently treated as a static obstacle
  double lost_since = 0.0;
  std::int64_t stale_steps = 0, lost_steps = 0;
  std::int64_t planless_steps = 0;       //!< steps it was handed to the controller without a plan
  int matched = 0;                       //!< writers matched on its topic (0: gone)
};

//! Why a realtime step missed its deadline.
enum class MissKind : std::uint8_t {
  kLatePose,    //!< the pose of the tick had not arrived: computed from an older one
  kLateFinish,  //!< fresh pose, but the command was sent after the deadline
  kSkipped,     //!< the agent woke more than a period late: a whole tick passed without a step
};
constexpr const char* kMissKindNames[] = {"late_pose", "late_finish", "skipped"};
constexpr int kMaxMissEvents = 64;  //!< the first misses are kept in detail
constexpr double kPhase = 0.5;      //!< realtime: an agent ticks half a period after the world...
//! ... plus (id mod kPhaseSlots) / kPhaseSlots of kPhaseSpread periods: the agents' steps spread
//! over 10 % of the period instead of all waking at the same instant (on two cores 16 processes
//! woken together queue for the CPU; each keeps at least 0.4 T of slack).
constexpr int kPhaseSlots = 8;
constexpr double kPhaseSpread = 0.1;
//! Realtime: a pose late for the tick is awaited until this fraction of the period after the
//! world's tick (its deadline is the next world tick, 1.0; a step takes < 1 ms).
constexpr double kPoseCutoff = 0.9;

struct MissEvent {
  MissKind kind = MissKind::kLateFinish;
  long tick = 0;           //!< agent tick index k (at (k + phase) T)
  double t_tick = 0.0;     //!< [s] simulated time of the tick
  double t_pose = 0.0;     //!< [s] stamp of the pose used
  double wake_ms = 0.0;    //!< [ms wall] how late the agent woke for the tick
  double late_ms = 0.0;    //!< [ms wall] command sent after the deadline by this much
};

struct LinkEvent {
  int neighbour;
  double lost_at;
  double back_at;  //!< -1: still lost at the end
};

class Agent {
 public:
  Agent(const sim::Scenario& sc, int id, const RuntimeOptions& opt)
      : sc_(sc), id_(id), opt_(opt), n_(sc.size()), dt_(sc.dt), mission_(sc) {
    const auto nb = sc.neighbours(id);
    controller_ = std::make_unique<Controller>(sc.controller, sim::formation_data(sc, id, sim::scenario_references(sc, mission_)));
    leader_path_.assign(static_cast<size_t>(sc.controller.prediction_horizon) + 1, Eigen::Vector3d::Zero());
    const MessageBounds bounds = bounds_of(sc, opt);
    validator_ = std::make_unique<MessageValidator>(id, n_, nb, opt.future_tolerance, bounds, opt.quarantine);
    pose_validator_ = std::make_unique<PoseValidator>(n_, sc.dt, opt.future_tolerance, bounds, opt.quarantine);
    const std::uint64_t seed = (opt.seed != 0 ? opt.seed : sc.seed) * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(id) + 1;
    rng_.seed(seed);

    node_ = std::make_unique<Node>(opt.dds);
    const Participant& participant = node_->participant();
    poses_.resize(n_);
    pose_.resize(n_);
    have_pose_.assign(n_, false);
    for (int j = 0; j < n_; ++j) {
      if (j != id && !sensing_needed()) continue;
      poses_[j] = std::make_unique<Reader<PoseMsg>>(participant, pose_topic(j), kPoseReaderQos);
      node_->waitset().attach(poses_[j]->condition());
    }
    enable_matched_status(poses_[id]->get(), false);
    node_->waitset().attach(poses_[id]->get());
    for (int j : nb) {
      auto& s = neighbours_.emplace_back(std::make_unique<Neighbour>());
      s->id = j;
      s->reader = Reader<AgentStateMsg>(participant, state_topic(j), kStateQos);
      enable_matched_status(s->reader.get(), false);
      node_->waitset().attach(s->reader.condition());
      node_->waitset().attach(s->reader.get());
    }
    state_writer_ = Writer<AgentStateMsg>(participant, state_topic(id), kStateQos);
    cmd_writer_ = Writer<VelocityCommandMsg>(participant, cmd_topic(id), kCmdQos);
    // Live mission commands (issue 14), judged like every message.
    mission_commands_ = std::make_unique<MissionFollower>(participant, sc, bounds, opt.quarantine);
    node_->waitset().attach(mission_commands_->condition());

    // Buffers of the step, sized once.
    inbox_.reserve(nb.size());
    sensed_.reserve(static_cast<size_t>(sim::sensing_capacity(sc.controller)));
    nearby_.reserve(n_);
    obstacles_ = sc.obstacles;
    base_obstacles_ = obstacles_.size();
    obstacles_.reserve(base_obstacles_ + nb.size());
  }

  int run() {
    if (!wait_ready()) {
      std::fprintf(stderr, "fmpc agent %d: the world or a neighbour was not discovered within %.0f s\n", id_,
                   opt_.start_timeout);
      write_stats();
      return 1;
    }
    if (opt_.mode == TimingMode::kLockstep) run_lockstep();
    else run_realtime();
    write_stats();
    return 0;
  }

 private:
  bool sensing_needed() const { return true; }  // poses of everyone: sensing and neighbour positions

  //! Simulated time now (realtime; requires the epoch).
  double now_sim() const { return static_cast<double>(dds_time() - epoch_ns_) * 1e-9 * opt_.speed; }
  dds_time_t wall_of(double t) const { return epoch_ns_ + static_cast<dds_time_t>(t / opt_.speed * 1e9); }

  //! The pose source is gone: its writer left (lease or deletion: matched count 0), or its
  //! instance was unregistered / disposed in-band, after its last pose (the world does that when
  //! the run ends, before it writes its outputs).
  bool world_gone() const {
    return seen_world_ && (world_matched_ == 0 || (pose_ended_ && last_stepped_ >= pose_[id_].stamp));
  }
  bool stopping() const { return detail::stop_requested() || world_gone(); }

  //! Waits for the world's pose writers and every neighbour's state writer, then says "ready"
  //! with a command of step -1 (the world starts only when every agent is ready).
  bool wait_ready() {
    const dds_time_t deadline = dds_time() + static_cast<dds_duration_t>(opt_.start_timeout * 1e9);
    auto ready = [&] {
      for (int j = 0; j < n_; ++j)
        if (poses_[j] && poses_[j]->matched() == 0) return false;
      for (const auto& s : neighbours_)
        if (s->reader.matched() == 0) return false;
      return cmd_writer_.matched() > 0;
    };
    while (!ready()) {
      if (detail::stop_requested() || dds_time() > deadline) return false;
      node_->waitset().wait_until(std::min(deadline, dds_time() + DDS_MSECS(200)));
      ingest();
    }
    seen_world_ = true;
    VelocityCommandMsg c{};
    c.id = id_;
    c.step = -1;
    c.status = 255;
    ready_at_ = dds_time();
    cmd_writer_.write(c);
    return true;
  }

  //! Takes every available sample: poses (latest), states (validated, maybe dropped, queued).
  void ingest() {
    // Matched counts (this also resets the matched statuses that wake the wait set).
    world_matched_ = poses_[id_]->matched();
    for (auto& sp : neighbours_) sp->matched = sp->reader.matched();
    for (int j = 0; j < n_; ++j) {
      if (!poses_[j]) continue;
      poses_[j]->take([&](const PoseMsg& p, const dds_sample_info_t& info) { take_pose(j, p, info); },
                      [&](const dds_sample_info_t& info) {
                        // The pose source's end of the run (unregistered after its last pose):
                        // only the writer whose poses this agent flies by may end it.
                        if (j == id_ && info.instance_state != DDS_IST_ALIVE && info.publication_handle == pose_writer_)
                          pose_ended_ = true;
                      });
    }
    const double now = validation_now();
    for (auto& sp : neighbours_) {
      Neighbour& s = *sp;
      s.reader.take([&](const AgentStateMsg& d, const dds_sample_info_t& info) {
        ++received_;
        // Latency of live samples only (not the history a late joiner receives).
        if (info.source_timestamp >= created_) latency_.record(static_cast<double>(dds_time() - info.source_timestamp) * 1e-3);
        from_dds(d, scratch_);
        // Lockstep: stale means not newer than the last state handed to the controller (or a
        // duplicate of one waiting), so that a state arriving after a newer one (a late reader's
        // history) still takes its turn; realtime: not newer than the last accepted.
        const double floor = opt_.mode == TimingMode::kLockstep ? s.inbox.stale_floor(scratch_.stamp)
                                                                : validator_->last_stamp(s.id);
        const Verdict v = validator_->check(scratch_, s.id, now, floor, info.publication_handle, dds_time());
        if (v != Verdict::kAccepted) return;
        if (opt_.drop > 0.0 && uniform_(rng_) < opt_.drop) {
          ++dropped_injected_;
          return;
        }
        const double release = opt_.mode == TimingMode::kLockstep ? scratch_.stamp + dt_ + opt_.delay
                               : epoch_ns_ != 0                   ? now_sim() + opt_.delay
                                                                  : -std::numeric_limits<double>::infinity();
        if (s.inbox.insert(scratch_, release)) ++queue_overflow_;  // full: the oldest went
      });
    }
    take_mission_commands();
  }

  //! Mission commands (issue 14): the accepted ones join the mission; with the predefined
  //! reference (Eq. 33 extended) a new leader path changes it, recomputed for the whole swarm as
  //! every quadcopter does (the same numbers everywhere). Allocates only when one is accepted.
  void take_mission_commands() {
    const MissionFollower::Taken got = mission_commands_->take(mission_, [&](dds_time_t source) { return at_once(source); });
    if (got.path_changed && sc_.controller.reference == ReferenceKind::kPredefined)
      controller_->set_predefined_reference(sim::scenario_references(sc_, mission_)[id_]);
  }

  //! [s] when a command "at once" applies: realtime, the first control step at or after its
  //! source timestamp on the swarm's clock (the same for every receiver); lockstep, this agent's
  //! next step.
  double at_once(dds_time_t source) const {
    if (opt_.mode == TimingMode::kRealtime && epoch_ns_ != 0) {
      const double t = static_cast<double>(source - epoch_ns_) * 1e-9 * opt_.speed;
      return std::max(0.0, std::ceil(t / dt_ - 1e-9) * dt_);
    }
    return std::isfinite(last_stepped_) ? last_stepped_ + dt_ : 0.0;
  }

  //! One pose sample of quadcopter j: judged (validate.hpp; in realtime also against this
  //! agent's clock), then kept as j's latest pose if accepted.
  void take_pose(int j, const PoseMsg& p, const dds_sample_info_t& info) {
    const dds_time_t wall = dds_time();
    if (pose_validator_->quarantine().holds(info.publication_handle, wall)) {
      pose_validator_->reject(Verdict::kQuarantined, info.publication_handle, wall);
      return;
    }
    const PoseSample sample{p.id, p.step, p.stamp, from_dds(p.position)};
    const double inf = std::numeric_limits<double>::infinity();
    // Before this agent's first own pose: a run it joins may be anywhere in its duration; in
    // lockstep a run it starts with begins at step 0 (the world starts only once every agent is
    // ready, and publishes step 1 only once every agent has answered step 0).
    const bool fresh = !opt_.joining && opt_.mode == TimingMode::kLockstep;
    double earliest = -inf, latest = fresh ? 0.0 : sc_.duration + dt_;
    if (!opt_.joining && ready_at_ == 0) {  // no genuine pose exists before this agent said ready
      pose_validator_->reject(Verdict::kStampWindow, info.publication_handle, wall);
      return;
    }
    if (opt_.mode == TimingMode::kLockstep) {
      if (have_pose_[id_]) latest = pose_[id_].stamp + dt_;  // the world is at most a step ahead
    } else if (epoch_ns_ != 0) {
      latest = now_sim();
      earliest = latest - opt_.lost_after;
      // The clock the pose claims (source time - stamp) must be this agent's: a pose cannot move
      // it, and one that disagrees is not from the motion capture the agent flies by.
      const double skew_s = static_cast<double>(info.source_timestamp - wall_of(p.stamp)) * 1e-9;
      if (std::isfinite(p.stamp) && !(std::abs(skew_s) <= clock_tolerance())) {
        pose_validator_->reject(Verdict::kStampWindow, info.publication_handle, wall);
        return;
      }
    } else {
      // No clock yet: the pose's source time must be this host's now (within the lease), and, in
      // a run this agent starts with, the world's t = 0 (the epoch it implies) after this agent's
      // "ready" on its own clock: so the first pose cannot set the clock either, beyond that.
      const double age_s = static_cast<double>(wall - info.source_timestamp) * 1e-9;
      const dds_time_t epoch = info.source_timestamp - static_cast<dds_time_t>(p.stamp / opt_.speed * 1e9);
      const bool after_ready = opt_.joining || epoch >= ready_at_ - static_cast<dds_time_t>(opt_.future_tolerance * 1e9);
      if (!(age_s >= -opt_.future_tolerance && age_s <= opt_.dds.lease_duration) || !std::isfinite(p.stamp) || !after_ready) {
        pose_validator_->reject(Verdict::kStampWindow, info.publication_handle, wall);
        return;
      }
    }
    if (pose_validator_->check(sample, j, earliest, latest, info.publication_handle, wall) != Verdict::kAccepted) return;
    pose_[j] = p;
    have_pose_[j] = true;
    if (j == id_) pose_writer_ = info.publication_handle;
    if (j == id_ && info.instance_state != DDS_IST_ALIVE) pose_ended_ = true;  // its last pose
    if (opt_.mode != TimingMode::kRealtime) return;
    if (epoch_ns_ == 0) {
      // The mocap's clock, t = 0 at epoch, fixed once from the first accepted pose: the world
      // writes each pose with its tick time as source timestamp, so this is exact however late
      // the write ran; no later message changes it (poses that disagree are rejected above).
      epoch_ns_ = info.source_timestamp - static_cast<dds_time_t>(p.stamp / opt_.speed * 1e9);
      realtime_start_ = p.stamp;
    } else if (j == id_) {
      pose_delay_.record(static_cast<double>(wall - wall_of(p.stamp)) * 1e-3);
    }
  }

  //! [s] how far a pose's source time may be from this agent's clock (rounding, a real mocap's jitter).
  double clock_tolerance() const { return std::max(0.002, 0.1 * dt_ / opt_.speed); }

  double validation_now() const {
    if (opt_.mode == TimingMode::kRealtime) return epoch_ns_ != 0 ? now_sim() : std::numeric_limits<double>::infinity();
    // Lockstep: the world may be a step ahead of the pose this agent has taken.
    return (have_pose_[id_] ? pose_[id_].stamp : 0.0) + dt_;
  }

  //! Hands the messages released by time t over (in stamp order; the newest becomes `latest`).
  void release(double t) {
    for (auto& sp : neighbours_) sp->inbox.release(t);
  }

  //! Position of neighbour message m at time t: along its plan (Eq. 6), plan[s] over
  //! [plan_stamp + sT, plan_stamp + (s+1)T), the last held; before plan_stamp, plan[0].
  Eigen::Vector3d extrapolate(const AgentMessage& m, double t) const {
    Eigen::Vector3d x = m.position;
    if (m.plan_length == 0 || t <= m.stamp) return x;
    double a = m.stamp;
    while (a < t - kEps) {
      const double rel = (a - m.plan_stamp) / dt_;
      int s = rel < 0 ? 0 : static_cast<int>(std::floor(rel + kEps));
      double b = rel < 0 ? m.plan_stamp : m.plan_stamp + (s + 1) * dt_;
      if (s >= m.plan_length - 1) {
        s = m.plan_length - 1;
        b = t;
      }
      b = std::min(b, t);
      // Whole periods use T itself, so that one step reproduces the plant's x + T u exactly.
      const double len = std::abs((b - a) - dt_) < kEps ? dt_ : (b - a);
      x += len * m.plan[s];
      a = b;
    }
    return x;
  }

  //! Lockstep: can step k be computed (every live neighbour's state of step k-1 in)? At this
  //! process's first step only the uncontrolled (hovering) neighbours have one: the world
  //! publishes their states from the start (the first stamped -T), the others have not stepped
  //! yet. "In" means that state itself (stamped (k-1) T), not any newer one: a newer one may
  //! arrive first (a late reader's history), and it is released only at step k+1.
  bool neighbours_in(long k) const {
    const double need = (static_cast<double>(k) - 1) * dt_;
    const double active = (static_cast<double>(k) - 2) * dt_ - kEps;
    for (const auto& s : neighbours_) {
      if (s->matched == 0) continue;  // gone (its lease expired) or never there
      const double last = validator_->last_stamp(s->id);  // the newest accepted
      const bool awaited = k <= first_step_ ? !sc_.agents[s->id].controlled : k == first_step_ + 1 || last >= active;
      if (awaited && !s->inbox.arrived(need)) return false;
    }
    return true;
  }

  bool poses_in(long k) const {
    for (int j = 0; j < n_; ++j)
      if (poses_[j] && (!have_pose_[j] || pose_[j].step < k)) {
        return false;
      }
    return true;
  }

  void run_lockstep() {
    long done = -1;
    for (;;) {
      if (opt_.probe) opt_.probe->begin(done + 1);
      // The next pose, then the other poses of that step and the neighbours' states of the previous.
      dds_time_t new_pose_at = 0;
      bool timed_out = false;
      for (;;) {
        ingest();
        if (stopping()) return;
        if (have_pose_[id_] && pose_[id_].step > done) {
          const long k = pose_[id_].step;
          if (first_step_ < 0) first_step_ = k;
          if (new_pose_at == 0) new_pose_at = dds_time();
          if (poses_in(k) && neighbours_in(k)) break;
          if (static_cast<double>(dds_time() - new_pose_at) * 1e-9 > opt_.step_timeout) {
            timed_out = true;
            break;
          }
        }
        node_->waitset().wait(DDS_MSECS(200));
      }
      if (timed_out) ++missed_deadlines_;
      const long period = done + 1;
      done = pose_[id_].step;
      step(pose_[id_].stamp, done, pose_[id_].stamp);
      if (opt_.probe) opt_.probe->end(period);
    }
  }

  //! Realtime: tick k at (k + phase) T on the mocap's clock (absolute schedule: a late wake-up
  //! does not shift the later ticks), compute with the latest pose, send. The deadline of a step
  //! is the world's tick after the pose it used (the world applies the latest command over the
  //! period that ends there); a step is on time if it is sent by then. Every miss is recorded
  //! with its kind, its tick and by how much (write_stats, `fmpc bench dds`).
  void run_realtime() {
    // The epoch (mocap clock of t = 0) comes with the first own pose.
    while (epoch_ns_ == 0) {
      ingest();
      if (stopping()) return;
      node_->waitset().wait(DDS_MSECS(200));
    }
    const double phase = kPhase + kPhaseSpread * static_cast<double>(id_ % kPhaseSlots) / kPhaseSlots;
    long k = static_cast<long>(std::floor(now_sim() / dt_ - phase)) + 1;
    for (;;) {
      const long period = k;
      if (opt_.probe) opt_.probe->begin(period);
      const double t_tick = (static_cast<double>(k) + phase) * dt_;
      const dds_time_t tick = wall_of(t_tick);
      while (dds_time() < tick) {
        ingest();
        if (stopping()) return;
        node_->waitset().wait_until(tick);
      }
      const dds_time_t woke = dds_time();
      ingest();
      if (stopping()) return;
      wake_.record(static_cast<double>(woke - tick) * 1e-3);
      // The pose of the world's tick k not in yet (mocap late, world process starved): wait for
      // it up to the cutoff, then act on the latest one anyway.
      auto fresh = [&] { return have_pose_[id_] && pose_[id_].stamp >= static_cast<double>(k) * dt_ - kEps; };
      if (!fresh()) {
        const dds_time_t cutoff = wall_of((static_cast<double>(k) + kPoseCutoff) * dt_);
        const dds_time_t since = dds_time();
        while (!fresh() && dds_time() < cutoff) {
          node_->waitset().wait_until(cutoff);
          ingest();
          if (stopping()) return;
        }
        if (fresh()) {
          ++waited_poses_;
          pose_wait_.record(static_cast<double>(dds_time() - since) * 1e-3);
        }
      }
      if (!have_pose_[id_]) {
        ++k;
        if (opt_.probe) opt_.probe->end(period);
        continue;
      }
      const double t_pose = pose_[id_].stamp;
      if (t_pose < t_tick - 1.5 * dt_) ++stale_pose_ticks_;
      step(t_pose, pose_[id_].step, now_sim());
      const dds_time_t done = dds_time();
      // Deadline: the world's next tick after the pose it used.
      const double deadline = (std::floor(t_pose / dt_ + kEps) + 1) * dt_;
      const double late_ms = static_cast<double>(done - wall_of(deadline)) * 1e-6;
      const double wake_ms = static_cast<double>(woke - tick) * 1e-6;
      if (late_ms > 0) {
        // The pose of this tick (the world's tick k) had not come: the step is late whatever the
        // agent does (the mocap / world was late); else the agent itself finished too late.
        const bool pose_late = t_pose < static_cast<double>(k) * dt_ - kEps;
        record_miss(pose_late ? MissKind::kLatePose : MissKind::kLateFinish, k, t_tick, t_pose, wake_ms, late_ms);
      } else {
        slack_.record(-late_ms * 1e3);
      }
      // Next tick in the future (ticks already passed are missed too).
      const long next = static_cast<long>(std::floor(now_sim() / dt_ - phase)) + 1;
      for (long m = k + 1; m < next; ++m)
        record_miss(MissKind::kSkipped, m, (static_cast<double>(m) + phase) * dt_, t_pose, wake_ms, late_ms);
      k = std::max(k + 1, next);
      if (opt_.probe) opt_.probe->end(period);
    }
  }

  void record_miss(MissKind kind, long tick, double t_tick, double t_pose, double wake_ms, double late_ms) {
    ++missed_deadlines_;
    ++misses_by_kind_[static_cast<int>(kind)];
    if (n_miss_events_ < kMaxMissEvents) miss_events_[n_miss_events_++] = {kind, tick, t_tick, t_pose, wake_ms, late_ms};
  }

  //! One control step at time t (own pose stamp), step index k; messages released by `avail`.
  void step(double t, long k, double avail) {
    if (start_time_ < 0) start_time_ = t;
    last_stepped_ = t;
    release(opt_.mode == TimingMode::kLockstep ? t : avail);
    const bool mocap = opt_.neighbour_positions == "mocap";
    const bool planar = sc_.planar();
    inbox_.clear();
    obstacles_.resize(base_obstacles_);
    for (auto& sp : neighbours_) {
      Neighbour& s = *sp;
      const bool pose_ok = have_pose_[s.id] && pose_[s.id].stamp <= t + kEps && pose_[s.id].stamp >= t - opt_.lost_after;
      const double heard = s.inbox.have() ? s.inbox.latest().stamp : start_time_;
      const double age = t - heard;
      const bool lost = age > opt_.lost_after + kEps;
      if (lost != s.lost) {
        s.lost = lost;
        if (lost) events_.push_back({s.id, t, -1.0});
        else
          for (auto& e : events_)
            if (e.neighbour == s.id && e.back_at < 0) e.back_at = t;
      }
      if (lost) {
        // Past the second threshold: a static obstacle at its last known position, no
        // consensus / connectivity term (it is not passed as a neighbour message).
        ++s.lost_steps;
        const Eigen::Vector3d at =
            pose_ok ? from_dds(pose_[s.id].position) : (s.inbox.have() ? extrapolate(s.inbox.latest(), heard) : sc_.agents[s.id].position);
        obstacles_.push_back(planar ? Obstacle::cylinder(at.head<2>(), opt_.lost_inflation)
                                    : Obstacle::sphere(at, opt_.lost_inflation));
        continue;
      }
      if (age > opt_.stale_after + kEps) ++s.stale_steps;  // predicted from its last plan
      AgentMessage& m = inbox_.emplace_back();
      if (s.inbox.have()) {
        m = s.inbox.latest();
        if (m.plan_length == 0) ++s.planless_steps;
        if (mocap && pose_ok && pose_[s.id].stamp >= m.stamp - kEps) {
          m.position = from_dds(pose_[s.id].position);
          m.stamp = pose_[s.id].stamp;
        } else {
          m.position = extrapolate(s.inbox.latest(), t);
          m.stamp = t;
        }
      } else if (pose_ok) {  // not heard yet (the first step): its position, no plan
        m.id = s.id;
        m.stamp = pose_[s.id].stamp;
        m.position = from_dds(pose_[s.id].position);
        m.plan_stamp = m.stamp;
        m.plan_length = 0;
        ++s.planless_steps;
      } else {
        inbox_.pop_back();
      }
    }
    // Sensing: every other quadcopter within the sensing radius (collision plane), nearest first.
    const Eigen::Vector3d xi = from_dds(pose_[id_].position);
    nearby_.clear();
    for (int j = 0; j < n_; ++j) {
      if (j == id_ || !have_pose_[j] || pose_[j].stamp < t - opt_.lost_after) continue;
      nearby_.offer(j, plane_distance(from_dds(pose_[j].position), xi, planar), sc_.controller.collision.sensing_radius);
    }
    const auto nearest = sim::pick_sensed(nearby_, sc_.controller);
    sensed_.resize(nearest.size());
    for (size_t q = 0; q < nearest.size(); ++q) sensed_[q] = SensedAgent{nearest[q].id, from_dds(pose_[nearest[q].id].position)};

    // The mission (issue 14): its events due by t (a formation change: new displacements) and
    // the leader along the horizon.
    if (mission_.advance(t)) sim::apply_formation(*controller_, mission_, neighbour_d_);

    StepInput in;
    in.time = t;
    in.position = xi;
    in.messages = inbox_;
    in.sensed = sensed_;
    in.obstacles = obstacles_;
    in.leader = sim::leader_input(mission_, id_, t, dt_, leader_path_);
    const StepOutput& out = controller_->step(in);
    Eigen::Vector3d u = out.command;
    std::uint8_t status = static_cast<std::uint8_t>(out.status);
    if (!u.allFinite()) {  // never send a NaN to a vehicle
      u.setZero();
      status = static_cast<std::uint8_t>(StepStatus::kFallback);
    }
    ++statuses_[std::min<int>(status, 2)];
    solve_.record(out.solve_us);

    // The state, unless it repeats the last one's stamp (no new pose since: receivers would drop
    // it as stale); the command is sent either way.
    if (t > last_sent_stamp_) {
      const AgentMessage msg = controller_->message(in);
      to_dds(msg, state_out_);
      if (state_writer_.write(state_out_)) ++sent_states_;
      last_sent_stamp_ = t;
    }
    VelocityCommandMsg& c = cmd_out_;
    c.id = id_;
    c.step = k;
    c.stamp = t;
    c.velocity = to_dds(u);
    c.status = status;
    c.solve_us = out.solve_us;
    // The plan it starts, for a vehicle whose next command is late (none if anything is not finite).
    c.plan_length = 0;
    const int len = static_cast<int>(std::min<size_t>(out.plan.size(), static_cast<size_t>(kMaxHorizon)));
    bool finite = out.command.allFinite();
    for (int s = 0; s < len; ++s) finite = finite && out.plan[s].allFinite();
    if (finite) {
      for (int s = 0; s < len; ++s) c.plan[s] = to_dds(out.plan[s]);
      c.plan_length = len;
    }
    if (cmd_writer_.write(c)) ++sent_cmds_;
    ++steps_;
    // How long each command "at once" took to take effect: from its source timestamp to this
    // command, the first computed with it.
    mission_commands_->effective(t, dds_time(), dt_, [&](double ms, int late_steps) {
      effect_.record(ms * 1e3);
      effect_late_steps_ = std::max(effect_late_steps_, late_steps);
      if (n_effects_ < kMaxMissEvents) effects_ms_[n_effects_++] = ms;
    });
  }

  void write_stats() const {
    if (opt_.stats.empty()) return;
    nlohmann::json j;
    j["agent"] = id_;
    j["mode"] = to_string(opt_.mode);
    j["steps"] = steps_;
    j["sent"] = {{"state", sent_states_}, {"cmd", sent_cmds_}};
    j["received"] = received_;
    const auto& c = validator_->counters();
    j["accepted"] = c.accepted();
    j["dropped_invalid"] = c.invalid();
    nlohmann::json reasons = nlohmann::json::object();
    for (int v = 1; v < kVerdictCount; ++v)
      if (v != static_cast<int>(Verdict::kStale)) reasons[to_string(static_cast<Verdict>(v))] = c.by_verdict[v];
    j["invalid_by_reason"] = reasons;
    j["stale"] = c.stale();
    j["dropped_injected"] = dropped_injected_;
    j["queue_overflow"] = queue_overflow_;
    const auto& pc = pose_validator_->counters();
    nlohmann::json pose_reasons = nlohmann::json::object();
    for (int v = 1; v < kVerdictCount; ++v)
      if (v != static_cast<int>(Verdict::kStale)) pose_reasons[to_string(static_cast<Verdict>(v))] = pc.by_verdict[v];
    j["poses"] = {{"accepted", pc.accepted()}, {"stale", pc.stale()}, {"dropped_invalid", pc.invalid()},
                  {"invalid_by_reason", pose_reasons}, {"writers_quarantined", pose_validator_->quarantine().added()}};
    j["writers_quarantined"] = validator_->quarantine().added();
    j["latency_us"] = {{"count", latency_.count()}, {"p50", latency_.quantile(0.5)}, {"p99", latency_.quantile(0.99)},
                       {"max", latency_.max()}};
    nlohmann::json bins = nlohmann::json::object();  // sparse, for merging in messages.json
    for (int b = 0; b < LatencyHistogram::kBins; ++b)
      if (latency_.bin(b) > 0) bins[std::to_string(b)] = latency_.bin(b);
    j["latency_bins"] = bins;
    j["solve_us"] = {{"p50", solve_.quantile(0.5)}, {"p99", solve_.quantile(0.99)}, {"max", solve_.max()}};
    j["missed_deadlines"] = missed_deadlines_;
    nlohmann::json kinds = nlohmann::json::object();
    for (int q = 0; q < 3; ++q) kinds[kMissKindNames[q]] = misses_by_kind_[q];
    j["misses_by_kind"] = kinds;
    nlohmann::json misses = nlohmann::json::array();
    for (int q = 0; q < n_miss_events_; ++q) {
      const MissEvent& e = miss_events_[q];
      misses.push_back({{"kind", kMissKindNames[static_cast<int>(e.kind)]}, {"tick", e.tick}, {"t", e.t_tick},
                        {"pose_stamp", e.t_pose}, {"wake_late_ms", e.wake_ms}, {"late_ms", e.late_ms}});
    }
    j["misses"] = misses;
    auto hist = [](const LatencyHistogram& h) {
      return nlohmann::json{{"count", h.count()}, {"p50", h.quantile(0.5)}, {"p99", h.quantile(0.99)},
                            {"p999", h.quantile(0.999)}, {"max", h.max()}};
    };
    j["wake_late_us"] = hist(wake_);
    j["deadline_slack_us"] = hist(slack_);
    j["pose_delay_us"] = hist(pose_delay_);
    j["late_poses_awaited"] = waited_poses_;
    j["late_pose_wait_us"] = hist(pose_wait_);
    j["realtime_start"] = realtime_start_;
    j["stale_pose_ticks"] = stale_pose_ticks_;
    j["statuses"] = {{"optimal", statuses_[0]}, {"relaxed", statuses_[1]}, {"fallback", statuses_[2]}};
    nlohmann::json nb = nlohmann::json::array();
    for (const auto& s : neighbours_)
      nb.push_back({{"id", s->id}, {"predicted_steps", s->stale_steps}, {"lost_steps", s->lost_steps},
                    {"planless_steps", s->planless_steps}});
    j["neighbours"] = nb;
    nlohmann::json ev = nlohmann::json::array();
    for (const auto& e : events_)
      ev.push_back({{"neighbour", e.neighbour}, {"lost_at", e.lost_at},
                    {"back_at", e.back_at < 0 ? nlohmann::json(nullptr) : nlohmann::json(e.back_at)}});
    j["lost_links"] = ev;
    {  // issue 14: the mission commands this agent judged, and how fast the at-once ones took effect
      const auto& mc = mission_commands_->counters();
      nlohmann::json why = nlohmann::json::object();
      for (int v = 1; v < kVerdictCount; ++v)
        if (mc.by_verdict[v] > 0) why[to_string(static_cast<Verdict>(v))] = mc.by_verdict[v];
      nlohmann::json effect_ms = nlohmann::json::array();
      for (int q = 0; q < n_effects_; ++q) effect_ms.push_back(effects_ms_[q]);
      j["mission_commands"] = {{"accepted", mc.accepted()}, {"dropped_invalid", mc.invalid()}, {"invalid_by_reason", why},
                               {"writers_quarantined", mission_commands_->quarantine().added()},
                               {"events_applied", mission_.applied()}, {"effect_ms", effect_ms},
                               {"effect_ms_max", effect_.count() > 0 ? nlohmann::json(effect_.max() * 1e-3) : nlohmann::json(nullptr)},
                               {"effect_late_steps_max", effect_.count() > 0 ? nlohmann::json(effect_late_steps_) : nlohmann::json(nullptr)}};
    }
    j["cpu_s"] = process_cpu_seconds();
    j["exit_reason"] = detail::stop_requested() ? "stop_requested"
                       : pose_ended_            ? "pose_ended"
                       : world_gone()           ? "pose_source_lost"
                                                : "running";
    std::ofstream f(opt_.stats + ".tmp");
    f << j.dump(2) << "\n";
    f.close();
    std::rename((opt_.stats + ".tmp").c_str(), opt_.stats.c_str());
  }

  const sim::Scenario sc_;
  const int id_;
  const RuntimeOptions opt_;
  const int n_;
  const double dt_;
  sim::Mission mission_;                    //!< issue 14: the scenario's, plus accepted commands
  std::vector<Eigen::Vector3d> leader_path_;  //!< (Hp + 1) the leader along the horizon
  std::vector<Eigen::Vector3d> neighbour_d_;  //!< scratch of apply_formation
  std::unique_ptr<Controller> controller_;
  std::unique_ptr<MessageValidator> validator_;
  std::unique_ptr<PoseValidator> pose_validator_;
  dds_instance_handle_t pose_writer_ = 0;  //!< the writer of the last accepted own pose
  dds_time_t ready_at_ = 0;                //!< when this agent said "ready" (its own clock)
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};

  std::unique_ptr<Node> node_;  //!< participant, stop guard, wait set (declared before the endpoints)
  std::vector<std::unique_ptr<Reader<PoseMsg>>> poses_;  //!< (n) null where not read
  std::vector<PoseMsg> pose_;                            //!< (n) latest pose of each
  std::vector<char> have_pose_;
  std::vector<std::unique_ptr<Neighbour>> neighbours_;
  Writer<AgentStateMsg> state_writer_;
  Writer<VelocityCommandMsg> cmd_writer_;
  dds_time_t epoch_ns_ = 0;
  const dds_time_t created_ = dds_time();
  bool seen_world_ = false;
  int world_matched_ = 0;
  bool pose_ended_ = false;      //!< the pose source unregistered (after its last pose)
  double last_stepped_ = -std::numeric_limits<double>::infinity();  //!< [s] own pose stamp of the last step
  std::int64_t waited_poses_ = 0;  //!< realtime: ticks whose pose came late but before the cutoff
  long first_step_ = -1;
  double start_time_ = -1.0;
  double realtime_start_ = -1.0;  //!< [s] stamp of the first own pose (realtime)
  double last_sent_stamp_ = -std::numeric_limits<double>::infinity();

  std::vector<AgentMessage> inbox_;
  std::vector<SensedAgent> sensed_;
  sim::NearestFirst nearby_;  //!< the other quadcopters with a fresh pose, nearest first
  std::vector<Obstacle> obstacles_;
  size_t base_obstacles_ = 0;
  AgentMessage scratch_;
  AgentStateMsg state_out_{};
  VelocityCommandMsg cmd_out_{};

  std::int64_t received_ = 0, dropped_injected_ = 0, queue_overflow_ = 0;
  std::int64_t sent_states_ = 0, sent_cmds_ = 0, steps_ = 0, missed_deadlines_ = 0, stale_pose_ticks_ = 0;
  std::array<std::int64_t, 3> statuses_{};
  std::array<std::int64_t, 3> misses_by_kind_{};
  std::array<MissEvent, kMaxMissEvents> miss_events_{};
  int n_miss_events_ = 0;
  LatencyHistogram latency_, solve_;
  LatencyHistogram wake_;         //!< [us] realtime: wake-up lateness at each tick
  LatencyHistogram slack_;        //!< [us] realtime: time left to the deadline when sent (on time)
  LatencyHistogram pose_wait_;    //!< [us] realtime: how long such a late pose was awaited
  LatencyHistogram pose_delay_;   //!< [us] realtime: own pose taken after the world's tick (mocap clock)
  std::vector<LinkEvent> events_;
  std::unique_ptr<MissionFollower> mission_commands_;  //!< after node_: its reader is the participant's
  LatencyHistogram effect_;                            //!< [us] at-once mission commands: source time to effect
  std::array<double, kMaxMissEvents> effects_ms_{};
  int n_effects_ = 0;
  int effect_late_steps_ = 0;  //!< most steps an at-once command took effect after its agreed step
};

}  // namespace

int run_agent(const sim::Scenario& scenario, int id, const RuntimeOptions& options) {
  options.validate();
  if (id < 0 || id >= scenario.size())
    throw std::invalid_argument("--id: " + std::to_string(id) + " must be in [0, " + std::to_string(scenario.size() - 1) + "]");
  if (!scenario.agents[id].controlled)
    throw std::invalid_argument("--id: quadcopter " + std::to_string(id) + " is not controlled (the world holds it)");
  check_supported(scenario);
  RuntimeOptions o = options;
  o.dds = in_enclave(o.dds, agent_enclave(id));
  Agent agent(with_duration(scenario, o), id, o);
  return agent.run();
}

}  // namespace fmpc::net
