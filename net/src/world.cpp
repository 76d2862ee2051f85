// `fmpc world`: the stand-in for motion capture and the vehicles. Integrates the commanded
// velocities through the simulator's Plant (sim/plant.hpp), adds the scenario's measurement
// noise to the poses it publishes, publishes the states of uncontrolled (hovering) quadcopters,
// and records the run like `fmpc run` (trajectory.csv, summary.json) plus world.json.
#include "runtime_common.hpp"
#include "signals.hpp"

#include <fmpc/net/convert.hpp>
#include <fmpc/net/dds.hpp>
#include <fmpc/net/mission_command.hpp>
#include <fmpc/net/runtime.hpp>
#include <fmpc/net/security.hpp>
#include <fmpc/net/stats.hpp>
#include <fmpc/net/topics.hpp>
#include <fmpc/sim/agents.hpp>
#include <fmpc/sim/metrics.hpp>
#include <fmpc/sim/plant.hpp>
#include <fmpc/sim/predicted.hpp>
#include <fmpc/sim/simulator.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <random>
#include <span>
#include <vector>

namespace fmpc::net {

namespace {

class World {
 public:
  World(const sim::Scenario& sc, const RuntimeOptions& opt) : sc_(sc), opt_(opt), n_(sc.size()), dt_(sc.dt), mission_(sc) {
    plant_ = sim::make_plant(sc_);
    bounds_ = bounds_of(sc_, opt_);
    noise_.seed(sc_.seed * 0x2545F4914F6CDD1DULL + 17);
    node_ = std::make_unique<Node>(opt.dds);
    const Participant& participant = node_->participant();
    cmds_.resize(n_);
    cmd_.resize(n_);
    have_cmd_.assign(n_, false);
    ready_.assign(n_, false);
    for (int i = 0; i < n_; ++i) {
      pose_writers_.push_back(std::make_unique<Writer<PoseMsg>>(participant, pose_topic(i), kPoseQos));
      if (sc_.agents[i].controlled) {
        cmds_[i] = std::make_unique<Reader<VelocityCommandMsg>>(participant, cmd_topic(i), kCmdReaderQos);
        enable_matched_status(cmds_[i]->get(), false);
        node_->waitset().attach(cmds_[i]->condition());
        node_->waitset().attach(cmds_[i]->get());
      } else {
        state_writers_.emplace_back(i, std::make_unique<Writer<AgentStateMsg>>(participant, state_topic(i), kStateQos));
      }
    }
    u_.assign(n_, Eigen::Vector3d::Zero());
    status_.assign(n_, sim::AgentStatus::kUncontrolled);
    solve_us_.assign(n_, 0.0f);
    traj_.agents = n_;
    traj_.reserve(n_, sc_.steps() + 2);
    // Issue 14: the mission as the agents follow it (the scenario's and the live commands), for
    // mission.csv and the per-event results.
    mission_commands_ = std::make_unique<MissionFollower>(participant, sc_, bounds_, opt_.quarantine);
    node_->waitset().attach(mission_commands_->condition());
    traj_.mission.reserve(n_, sc_.steps() + 2);
    // The anchors' states "of step -1" (stamped -T: what a neighbour has heard from them when it
    // computes step 0), so that at step 0 an agent sees an anchor's zero plan as in-process
    // (sim/simulator.cpp: uncontrolled quadcopters always share one), not a position without a
    // plan. Transient-local: agents that are discovered later still get it.
    publish_anchor_states(-dt_, plant_->positions());
  }

  int run() {
    if (!wait_ready()) {
      std::fprintf(stderr, "fmpc world: agents not ready within %.0f s:", opt_.start_timeout);
      for (int i = 0; i < n_; ++i)
        if (sc_.agents[i].controlled && !ready_[i]) std::fprintf(stderr, " %d", i);
      std::fprintf(stderr, "\n");
      return 1;
    }
    const bool complete = opt_.mode == TimingMode::kLockstep ? run_lockstep() : run_realtime();
    end_poses();  // if the run stopped early (settled): no pose follows the last one published
    pose_writers_.clear();
    state_writers_.clear();
    finish(complete);
    return 0;
  }

 private:
  void ingest() {
    for (int i = 0; i < n_; ++i) {
      if (!cmds_[i]) continue;
      cmds_[i]->matched();  // resets the matched status
      cmds_[i]->take([&](const VelocityCommandMsg& c, const dds_sample_info_t& info) {
        const dds_time_t wall = dds_time();
        const Verdict v = quarantine_.holds(info.publication_handle, wall) ? Verdict::kQuarantined : judge(c, i);
        ++cmd_verdicts_.by_verdict[static_cast<int>(v)];
        if (quarantines(v)) quarantine_.add(info.publication_handle, wall + static_cast<dds_time_t>(opt_.quarantine * 1e9));
        if (v != Verdict::kAccepted) return;
        if (c.step < 0) {
          ready_[i] = true;
          return;
        }
        ++cmds_received_;
        if (have_cmd_[i] && c.stamp < cmd_[i].stamp) return;
        cmd_[i] = c;
        have_cmd_[i] = true;
      });
    }
    mission_commands_->take(mission_, [&](dds_time_t source) {
      // At once: realtime, the first step at or after its source time (as every agent computes
      // it); lockstep, the next step.
      if (epoch_ != 0) return std::max(0.0, std::ceil(static_cast<double>(source - epoch_) * 1e-9 * opt_.speed / dt_ - 1e-9) * dt_);
      return static_cast<double>(step_ + 1) * dt_;
    });
  }

  //! A command for vehicle i is physically possible (validate.hpp): its topic's id, finite,
  //! velocity and plan within the velocity limits, stamped k T for its step k, and for a pose
  //! already published. Step -1 is the agent's "ready".
  Verdict judge(const VelocityCommandMsg& c, int i) const {
    if (c.id != i) return Verdict::kWrongTopic;
    if (c.step == -1) return Verdict::kAccepted;
    if (c.plan_length < 0 || c.plan_length > kMaxHorizon) return Verdict::kBadPlanLength;
    const Eigen::Vector3d v = from_dds(c.velocity);
    if (!v.allFinite() || !std::isfinite(c.stamp)) return Verdict::kNonFinite;
    for (int s = 0; s < c.plan_length; ++s)
      if (!from_dds(c.plan[s]).allFinite()) return Verdict::kNonFinite;
    if (c.step < 0 || !(std::abs(c.stamp - static_cast<double>(c.step) * dt_) <= 1e-6 * std::max(1.0, std::abs(c.stamp))))
      return Verdict::kStampWindow;
    if (c.stamp > last_pose_stamp_ + 1e-9) return Verdict::kFuture;  // answers no pose yet published
    if (!bounds_.velocity_ok(v)) return Verdict::kTooFast;
    for (int s = 0; s < c.plan_length; ++s)
      if (!bounds_.velocity_ok(from_dds(c.plan[s]))) return Verdict::kTooFast;
    return Verdict::kAccepted;
  }

  bool wait_ready() {
    const dds_time_t deadline = dds_time() + static_cast<dds_duration_t>(opt_.start_timeout * 1e9);
    for (;;) {
      ingest();
      bool all = true;
      for (int i = 0; i < n_; ++i) all = all && (!sc_.agents[i].controlled || ready_[i]);
      if (all) return true;
      if (detail::stop_requested() || dds_time() > deadline) return false;
      node_->waitset().wait_until(std::min(deadline, dds_time() + DDS_MSECS(200)));
    }
  }

  //! Publishes the poses of step k (measured: with the scenario's noise) and the states of the
  //! uncontrolled quadcopters (position, zero plan).
  void publish(long k) {
    const auto x = plant_->positions();
    const double t = static_cast<double>(k) * dt_;
    const double sd = sc_.noise.position_stddev;
    for (int i = 0; i < n_; ++i) {
      Eigen::Vector3d p = x[i];
      if (sd > 0) p += sd * Eigen::Vector3d(gauss_(noise_), gauss_(noise_), gauss_(noise_));
      measured_[i] = p;
      PoseMsg m{};
      m.id = i;
      m.step = k;
      m.stamp = t;
      m.position = to_dds(p);
      m.orientation = {0.0, 0.0, 0.0, 1.0};
      // Realtime: source timestamp = the tick the pose was measured at, so that every agent's
      // clock (epoch = source time - stamp) is the world's, however late this write runs.
      const bool ok = epoch_ != 0 ? pose_writers_[i]->write(m, epoch_ + static_cast<dds_time_t>(t / opt_.speed * 1e9))
                                  : pose_writers_[i]->write(m);
      if (ok) ++poses_sent_;
    }
    last_pose_stamp_ = t;
    if (k >= sc_.steps()) end_poses();  // the last pose of the run
    publish_anchor_states(t, measured_);
  }

  //! The end of the run, in-band: every pose instance is unregistered right after the last pose,
  //! so each agent learns it in order with the data (after that pose, whatever the scheduling)
  //! and stops once it has answered it, instead of ticking on with a stale pose while the world
  //! writes its outputs (those ticks were the realtime "missed deadlines" of the first bench).
  //! Unregistering is immediate (deleting a writer lingers until its data is acknowledged).
  void end_poses() {
    if (poses_ended_) return;
    poses_ended_ = true;
    PoseMsg last{};
    for (int i = 0; i < n_; ++i) {
      last.id = i;
      pose_writers_[i]->unregister(last);
    }
  }

  //! The states of the uncontrolled (hovering) quadcopters at time t: position, a zero plan.
  void publish_anchor_states(double t, std::span<const Eigen::Vector3d> position) {
    const bool share = sc_.controller.architecture == Architecture::kDistributed;
    for (auto& [i, w] : state_writers_) {
      AgentMessage m;
      m.id = i;
      m.stamp = t;
      m.position = position[i];
      m.plan_stamp = t;
      m.plan_length = share ? sc_.controller.control_horizon : 0;  // hovering: a zero plan, truthfully
      to_dds(m, state_out_);
      w->write(state_out_);
    }
  }

  //! The command applied to vehicle i over [t_k, t_k+1): the latest, or hover if none is fresh.
  void take_commands(double t, bool lockstep, long k) {
    for (int i = 0; i < n_; ++i) {
      if (!sc_.agents[i].controlled) {
        u_[i].setZero();
        status_[i] = sim::AgentStatus::kUncontrolled;
        solve_us_[i] = 0.0f;
        continue;
      }
      const bool fresh = have_cmd_[i] && (lockstep ? cmd_[i].step == k : cmd_[i].stamp >= t - opt_.cmd_timeout - 1e-9);
      if (fresh) {
        const VelocityCommandMsg& c = cmd_[i];
        u_[i] = from_dds(c.velocity);
        status_[i] = sim::agent_status(static_cast<StepStatus>(std::min<int>(c.status, 2)));
        solve_us_[i] = static_cast<float>(c.solve_us);
        // Realtime, the answer to the pose of t not in: follow the plan of the latest command
        // (plan[s] over [stamp + sT, stamp + (s+1)T), the last held), where the controller and
        // the neighbours predict this vehicle, rather than repeat that command.
        const long s = std::lround((t - c.stamp) / dt_);
        if (!lockstep && s > 0) {
          ++plan_followed_;
          if (c.plan_length > 0 && c.plan_length <= kMaxHorizon)
            u_[i] = from_dds(c.plan[std::min<long>(s, c.plan_length - 1)]);
        }
      } else {
        u_[i].setZero();  // no (fresh) command: the vehicle hovers
        status_[i] = sim::AgentStatus::kFallback;
        solve_us_[i] = 0.0f;
        ++held_;
      }
    }
  }

  void record(long k) {
    traj_.append(static_cast<int>(k), static_cast<double>(k) * dt_, plant_->positions(), u_, status_, solve_us_);
    step_ = k;
    mission_.advance(static_cast<double>(k) * dt_);  // the mission in force at step k, as the agents had it
    mission_.record(static_cast<double>(k) * dt_, traj_.mission);  // kept only if there is a mission by the end
    // predicted.f32 for the replay: the plan of each command that answers step k, from x(k).
    const auto x = plant_->positions();
    for (int i = 0; i < n_ && predicted_; ++i)
      if (have_cmd_[i] && cmd_[i].step == k)
        predicted_->on_plan(i, static_cast<int>(k), x[i], static_cast<int>(std::clamp<long>(cmd_[i].plan_length, 0, kMaxHorizon)),
                            [&](int s) { return from_dds(cmd_[i].plan[s]); });
    if (predicted_) predicted_->record(traj_);
  }

  //! The simulator's stop rule (sim/agents.hpp): converged and settled, when asked for.
  bool settled() {
    if (!mission_.enabled()) return settle_.update(sc_, plant_->positions(), u_);
    const double t = static_cast<double>(step_) * dt_;
    return settle_.update(sc_, sim::mission_formation_error(sc_, mission_, t, plant_->positions()), u_, sim::mission_done(mission_, t));
  }

  bool answered(long k) const {
    for (int i = 0; i < n_; ++i) {
      if (!cmds_[i]) continue;
      if (cmds_[i]->matched() == 0) continue;  // its process is gone (lease expired)
      if (!have_cmd_[i] || cmd_[i].step < k) return false;
    }
    return true;
  }

  bool run_lockstep() {
    const int steps = sc_.steps();
    for (long k = 0;; ++k) {
      publish(k);
      const dds_time_t deadline = dds_time() + static_cast<dds_duration_t>(opt_.step_timeout * 1e9);
      for (;;) {
        ingest();
        if (detail::stop_requested()) return false;
        if (answered(k)) break;
        if (dds_time() > deadline) {
          ++timeouts_;
          break;
        }
        node_->waitset().wait_until(std::min(deadline, dds_time() + DDS_MSECS(200)));
      }
      take_commands(static_cast<double>(k) * dt_, true, k);
      record(k);
      const bool stop = settled();
      if (k >= steps || stop) {
        traj_.stopped_early = stop && k < steps;
        return true;
      }
      plant_->advance(u_, dt_);
    }
  }

  bool run_realtime() {
    const int steps = sc_.steps();
    epoch_ = dds_time() + DDS_MSECS(200);
    auto wall = [&](double t) { return epoch_ + static_cast<dds_time_t>(t / opt_.speed * 1e9); };
    for (long k = 0;; ++k) {
      const dds_time_t tick = wall(static_cast<double>(k) * dt_);
      while (dds_time() < tick) {
        ingest();
        if (detail::stop_requested()) return false;
        node_->waitset().wait_until(tick);
      }
      ingest();
      const dds_time_t woke = dds_time();
      tick_late_.record(static_cast<double>(woke - tick) * 1e-3);
      if (static_cast<double>(woke - tick) * 1e-9 * opt_.speed > 0.5 * dt_) ++late_ticks_;
      if (k > 0) {  // u(k-1): the latest commands, applied over [t_k-1, t_k)
        const double t_prev = static_cast<double>(k - 1) * dt_;
        // The deadline as the vehicle sees it: the command answering pose k-1 is in by tick k.
        for (int i = 0; i < n_; ++i)
          if (sc_.agents[i].controlled && !(have_cmd_[i] && cmd_[i].stamp >= t_prev - 1e-9)) ++unanswered_;
        take_commands(t_prev, false, k - 1);
        record(k - 1);
        const bool stop = settled();
        if (k - 1 >= steps || stop) {
          traj_.stopped_early = stop && k - 1 < steps;
          return true;
        }
        plant_->advance(u_, dt_);
      }
      publish(k);
    }
  }

  void finish(bool complete) {
    if (opt_.out.empty()) return;
    std::filesystem::create_directories(opt_.out);
    if (traj_.records() > 0) {
      if (mission_.enabled()) traj_.mission.events = mission_.events();
      else traj_.mission = sim::MissionTrack{};  // no mission, none of its outputs: as before issue 14
      const sim::Summary summary = sim::summarize(sc_, traj_);
      sim::write_run(opt_.out, sc_, traj_, summary);
      // The positions to the last bit (trajectory.csv rounds to 1e-6 m), for comparisons.
      std::string exact = "step,agent,x,y,z\n";
      char line[160];
      for (int r = 0; r < traj_.records(); ++r)
        for (int i = 0; i < n_; ++i) {
          const auto& x = traj_.x(r, i);
          std::snprintf(line, sizeof line, "%d,%d,%.17g,%.17g,%.17g\n", traj_.step[r], i, x.x(), x.y(), x.z());
          exact += line;
        }
      sim::write_file_atomic(opt_.out + "/positions_exact.csv", exact);
      plant_->write_outputs(opt_.out);  // the rigid-body plant: vehicles.csv
      if (predicted_) predicted_->finish();
    }
    nlohmann::json j;
    j["mode"] = to_string(opt_.mode);
    j["complete"] = complete;
    j["steps"] = traj_.records();
    j["poses_sent"] = poses_sent_;
    j["commands_received"] = cmds_received_;
    j["invalid_commands"] = cmd_verdicts_.invalid();
    nlohmann::json reasons = nlohmann::json::object();
    for (int v = 1; v < kVerdictCount; ++v)
      if (v != static_cast<int>(Verdict::kStale)) reasons[to_string(static_cast<Verdict>(v))] = cmd_verdicts_.by_verdict[v];
    j["invalid_commands_by_reason"] = reasons;
    j["writers_quarantined"] = quarantine_.added();
    j["held_vehicle_steps"] = held_;
    j["lockstep_timeouts"] = timeouts_;
    j["late_ticks"] = late_ticks_;
    j["tick_late_us"] = {{"count", tick_late_.count()}, {"p50", tick_late_.quantile(0.5)}, {"p99", tick_late_.quantile(0.99)},
                         {"p999", tick_late_.quantile(0.999)}, {"max", tick_late_.max()}};
    j["last_pose_stamp"] = last_pose_stamp_;
    j["unanswered_vehicle_ticks"] = unanswered_;
    j["plan_followed_vehicle_ticks"] = plan_followed_;
    {  // issue 14: the mission commands the world judged (it follows them for its records)
      const auto& mc = mission_commands_->counters();
      nlohmann::json why = nlohmann::json::object();
      for (int v = 1; v < kVerdictCount; ++v)
        if (mc.by_verdict[v] > 0) why[to_string(static_cast<Verdict>(v))] = mc.by_verdict[v];
      j["mission_commands"] = {{"accepted", mc.accepted()}, {"dropped_invalid", mc.invalid()}, {"invalid_by_reason", why},
                               {"events_applied", mission_.applied()}};
    }
    j["cpu_s"] = process_cpu_seconds();
    sim::write_file_atomic(opt_.out + "/world.json", j.dump(2) + "\n");
  }

  const sim::Scenario sc_;
  const RuntimeOptions opt_;
  const int n_;
  const double dt_;
  sim::Mission mission_;  //!< issue 14
  long step_ = -1;        //!< the step last recorded
  std::unique_ptr<sim::Plant> plant_;
  std::mt19937_64 noise_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
  std::unique_ptr<Node> node_;  //!< participant, stop guard, wait set (declared before the endpoints)
  std::vector<std::unique_ptr<Writer<PoseMsg>>> pose_writers_;
  std::vector<std::pair<int, std::unique_ptr<Writer<AgentStateMsg>>>> state_writers_;
  std::vector<std::unique_ptr<Reader<VelocityCommandMsg>>> cmds_;  //!< (n) null if uncontrolled
  std::vector<VelocityCommandMsg> cmd_;
  std::vector<char> have_cmd_, ready_;
  std::vector<Eigen::Vector3d> u_;
  std::vector<Eigen::Vector3d> measured_ = std::vector<Eigen::Vector3d>(static_cast<size_t>(n_));
  std::vector<sim::AgentStatus> status_;
  std::vector<float> solve_us_;
  sim::Trajectory traj_;
  std::unique_ptr<sim::PredictedWriter> predicted_ = opt_.out.empty() ? nullptr
      : std::make_unique<sim::PredictedWriter>(opt_.out + "/predicted.f32", n_, sc_.controller.prediction_horizon, dt_);
  AgentStateMsg state_out_{};
  dds_time_t epoch_ = 0;
  LatencyHistogram tick_late_;  //!< [us] realtime: wake-up lateness at each tick
  double last_pose_stamp_ = -1.0;
  bool poses_ended_ = false;
  std::int64_t unanswered_ = 0;  //!< realtime: vehicle-ticks without the answer to the previous pose
  std::int64_t plan_followed_ = 0;  //!< realtime: vehicle-ticks flown on the latest command's plan
  sim::SettleRule settle_;
  std::int64_t poses_sent_ = 0, cmds_received_ = 0, held_ = 0, timeouts_ = 0, late_ticks_ = 0;
  MessageBounds bounds_;
  ValidationCounters cmd_verdicts_;  //!< the commands' verdicts
  Quarantine quarantine_;            //!< command writers ignored for a while
  std::unique_ptr<MissionFollower> mission_commands_;  //!< after node_ (its reader is the participant's)
};

}  // namespace

int run_world(const sim::Scenario& scenario, const RuntimeOptions& options) {
  options.validate();
  check_supported(scenario);
  RuntimeOptions o = options;
  o.dds = in_enclave(o.dds, kWorldEnclave);
  World world(with_duration(scenario, o), o);
  return world.run();
}

}  // namespace fmpc::net
