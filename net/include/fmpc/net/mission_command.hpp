// Live mission commands over DDS (issue 14, docs/dds.md "Mission commands"): the MissionCommand_
// message and sim::MissionEvent, the judge of a received command (like every message: a
// malformed or implausible one is dropped, counted by reason, and its writer quarantined), and
// MissionFollower, with which an agent or the world takes its commands and hands the accepted
// ones to its sim::Mission.
//
// Agreement: every agent and the world hold the scenario's mission and apply the same accepted
// commands in the same order (the topic is reliable and transient-local, so a process that joins
// late receives the kept ones); a mission is a pure function of those events (mission.hpp), so
// they compute the same leader and the same slots, `assign: optimal` included. A command "at
// once" (at < 0) applies from the first control step at or after its source timestamp on the
// swarm's clock (realtime), the same number for every receiver.
#pragma once

#include <fmpc/net/dds.hpp>
#include <fmpc/net/topics.hpp>
#include <fmpc/net/validate.hpp>
#include <fmpc/sim/mission.hpp>

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <vector>

namespace fmpc::net {

inline constexpr int kMaxMissionPoints = fmpc_msg_dds__MAX_MISSION_POINTS;

//! A mission event as a command; at < 0: at once. Throws std::invalid_argument (naming the count)
//! if it has more points than kMaxMissionPoints.
void to_dds(const sim::MissionEvent& event, double at, MissionCommandMsg& out);
//! The event of an accepted command, applying from `at` [s] (the command's, or the agreed time
//! of an at-once command).
sim::MissionEvent from_dds(const MissionCommandMsg& in, double at);

//! What a command may ask of a swarm (from its scenario and the message bounds).
struct MissionLimits {
  int agents = 0;
  bool has_leader = false;
  double safety_distance = 0.5;  //!< [m] D: slots of a formation at least this far apart
  bool planar = true;            //!< ... in the collision plane
  //! [m] where a commanded formation may be taken: the envelope of the states and poses the
  //! receivers accept, shrunk by kMissionInset, so that tracking errors stay inside it.
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
};
inline constexpr double kMissionInset = 1.0;  //!< [m]
MissionLimits mission_limits(const sim::Scenario& scenario, const MessageBounds& bounds);

//! The verdict on command `c` given the mission as it stands: kMalformed (kind, assignment rule
//! or point count out of range, a formation not of the swarm's size or with slots closer than D,
//! a goal for a swarm without a leader), kNonFinite, kOutOfBounds (a goal or waypoint that takes
//! the formation in force outside the limits, a formation that does not fit around where the
//! leader holds, or without a leader does not fit in them at all), else kAccepted.
Verdict judge(const MissionCommandMsg& c, const MissionLimits& limits, const sim::Mission& mission);

//! One process's mission commands: its reader of rt/fmpc/mission, the verdicts and the
//! quarantine of writers of implausible commands, and the at-once commands not yet in effect
//! (how long a command takes to take effect: effective()).
class MissionFollower {
 public:
  MissionFollower(const Participant& participant, const sim::Scenario& scenario, const MessageBounds& bounds,
                  double quarantine_s);

  struct Taken {
    int accepted = 0;
    bool path_changed = false;  //!< a goal or waypoints accepted (Eq. 33's references change)
  };
  //! Takes every command received, judges it, adds the accepted ones to `mission`. An at-once
  //! command applies from at_once(source timestamp [ns]) [s]. Allocates only for an accepted one.
  template <class AtOnce>
  Taken take(sim::Mission& mission, AtOnce&& at_once) {
    Taken t;
    reader_.take([&](const MissionCommandMsg& c, const dds_sample_info_t& info) {
      const dds_time_t wall = dds_time();
      const Verdict v = quarantine_.holds(info.publication_handle, wall) ? Verdict::kQuarantined : judge(c, limits_, mission);
      counters_.count(v);
      if (quarantines(v)) quarantine_.add(info.publication_handle, wall + quarantine_ns_);
      if (v != Verdict::kAccepted) return;
      const double at = c.at >= 0.0 ? c.at : at_once(info.source_timestamp);
      mission.add(from_dds(c, at));
      if (c.at < 0.0) pending_.push_back({info.source_timestamp, at});
      ++t.accepted;
      t.path_changed = t.path_changed || c.kind != 2;
    });
    return t;
  }
  //! After a control step at time t [s], sent at wall time now [ns]: for each at-once command in
  //! effect by t, f(delay_ms, late_steps): the wall-clock delay [ms] from its source timestamp to
  //! now, and how many control steps after the agreed one (its `at`, the first step at or after
  //! the source timestamp) it took effect (0: at once; 1: it arrived after that step had begun).
  //! Within two periods of the swarm's clock: late_steps <= 1.
  template <class F>
  void effective(double t, dds_time_t now, double period, F&& f) {
    size_t keep = 0;
    for (const Pending& p : pending_) {
      if (p.at <= t + 1e-9) f(static_cast<double>(now - p.source) * 1e-6, static_cast<int>(std::lround((t - p.at) / period)));
      else pending_[keep++] = p;
    }
    pending_.resize(keep);
  }

  const ValidationCounters& counters() const { return counters_; }
  const Quarantine& quarantine() const { return quarantine_; }
  //! A read condition for the process's wait set.
  dds_entity_t condition() const { return reader_.condition(); }

 private:
  struct Pending {
    dds_time_t source;
    double at;
  };
  Reader<MissionCommandMsg> reader_;
  MissionLimits limits_;
  std::int64_t quarantine_ns_ = 0;
  ValidationCounters counters_;
  Quarantine quarantine_;
  std::vector<Pending> pending_;
};

}  // namespace fmpc::net
