// A mission as it unfolds (issue 14, docs/scenario.md "mission"): the virtual leader's path, the
// formation in force and which quadcopter holds which slot, event by event. A pure function of
// the scenario and of the events added to it (live commands), in the order they were added:
// every runtime that holds the same events computes the same leader and the same slots (the
// simulator once for all, each DDS agent and the world on their own). Setup and events
// allocate; advance() without a due event, leader() and preview() do not.
#pragma once

#include <fmpc/sim/scenario.hpp>
#include <fmpc/sim/trajectory.hpp>

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

namespace fmpc::sim {

//! The bottleneck assignment of n quadcopters to n slots: minimises the largest cost(i, slot),
//! then the total, over permutations (issue 14: `assign: optimal`). `cost` is row-major (n x n),
//! in metres; costs are compared in whole micrometres, so that the answer is the same integer
//! problem on every machine (ties that remain are broken by a fixed scan order). Returns slot[i].
//! O(n^3); throws std::invalid_argument if cost is not n x n or outside [0, 1e6) m.
std::vector<int> bottleneck_assignment(std::span<const double> cost, int n);

class Mission {
 public:
  //! The scenario's mission (its events queued); without one, a mission that does nothing.
  explicit Mission(const Scenario& scenario);

  bool enabled() const { return enabled_; }
  bool has_leader() const { return has_leader_; }

  //! Queues a live command's event: applied after every event queued with the same or an
  //! earlier `at`. An `at` before that of the last event applied becomes that time (events are
  //! applied in order, never undone). The event must be valid (its formation n long).
  void add(MissionEvent event);
  //! Applies every queued event with at <= t [s], in order. True if a formation changed (the
  //! displacements or the slots).
  bool advance(double t);

  //! L(t) [m] on the current path (t at or after the path's start; before it, its start).
  Eigen::Vector3d leader(double t) const;
  //! The leader has reached the end of its current path by t.
  bool arrived(double t) const;
  //! Where the leader's current path ends (where it holds once arrived) [m].
  const Eigen::Vector3d& hold() const { return path_.back(); }
  //! out[s] = L(t + s dt) for s = 0 .. out.size() - 1, on the current path. No allocation.
  void preview(double t, double dt, std::span<Eigen::Vector3d> out) const;
  //! [s] time on the current straight segment at t (-1 once arrived): steady-tracking windows.
  double segment_time(double t) const;
  //! g_i: the leader gain of quadcopter i (0: not informed, or no leader).
  double gain(int i) const;

  //! (n) each quadcopter's displacement now: its slot's in the formation in force [m].
  std::span<const Eigen::Vector3d> displacements() const { return displacement_; }
  //! (n) each quadcopter's slot in the formation in force.
  std::span<const int> slots() const { return slot_; }
  //! The event that set the leader's path, the one that set the formation (-1: none yet), and
  //! the number applied; indices into events().
  int path_event() const { return path_event_; }
  int formation_event() const { return formation_event_; }
  int applied() const { return next_; }
  //! Every event, applied ones first, in the order they apply.
  const std::vector<MissionEvent>& events() const { return events_; }

  //! The leader at the control steps 0..steps (dt apart) if no other event were added: the
  //! queued events applied on a copy (Eq. 33 extended needs the whole path in advance).
  std::vector<Eigen::Vector3d> leader_track(int steps, double dt) const;
  //! Appends the state at time t to `track` (its per-quadcopter rows: n entries).
  void record(double t, MissionTrack& track) const;

 private:
  void apply(const MissionEvent& e);

  bool enabled_ = false, has_leader_ = false;
  int n_ = 0;
  double speed_ = 0.5;
  std::vector<double> gain_;            //!< (n)
  std::vector<char> controlled_;        //!< (n)
  std::vector<MissionEvent> events_;
  int next_ = 0;                        //!< events_[0, next_) applied
  double last_at_ = 0.0;                //!< `at` of the last event applied
  // The leader's current path: a polyline from path_[0] at path_t0_, flown at speed_.
  std::vector<Eigen::Vector3d> path_;
  std::vector<double> arc_;             //!< arc length at each vertex [m]
  double path_t0_ = 0.0;
  int path_event_ = -1, formation_event_ = -1;
  std::vector<Eigen::Vector3d> formation_;     //!< (n) the slots' displacements in force
  std::vector<int> slot_;                      //!< (n) quadcopter -> slot
  std::vector<Eigen::Vector3d> displacement_;  //!< (n) formation_[slot_[i]]
};

}  // namespace fmpc::sim
