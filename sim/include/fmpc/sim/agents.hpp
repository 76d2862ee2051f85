// What every runtime of a scenario does the same way for each quadcopter: the simulator
// (simulator.hpp) and the DDS agent and world (net/) take their FormationData, their sensed
// quadcopters (nearest first) and their stop rule from here, so the two cannot drift apart.
#pragma once

#include <fmpc/mpc/controller.hpp>
#include <fmpc/sim/mission.hpp>
#include <fmpc/sim/scenario.hpp>

#include <Eigen/Core>
#include <span>
#include <utility>
#include <vector>

namespace fmpc::sim {

//! Eq. 33: the predefined references r_i(k) of every quadcopter, [agent][step] for the steps
//! 0 .. steps() + Hp (from z(0) = x(0) - d, Euler step controller.reference_step); empty unless
//! controller.reference is predefined. With a mission's leader, Eq. 33 extended along the
//! leader's path (`mission`'s events so far and queued; default: the scenario's).
std::vector<std::vector<Eigen::Vector3d>> scenario_references(const Scenario& scenario);
std::vector<std::vector<Eigen::Vector3d>> scenario_references(const Scenario& scenario, const Mission& mission);

//! Issue 14: hands quadcopter i's controller the displacements in force in `mission`, its own
//! and its neighbours' (a formation change). `scratch` holds the neighbours' (sized once, no
//! allocation after). False if the controller refused them (it then keeps the old ones).
bool apply_formation(Controller& controller, const Mission& mission, std::vector<Eigen::Vector3d>& scratch);

//! The leader input of quadcopter i at time t: `path` (Hp + 1, sized by the caller) filled with the
//! leader's positions L(t + s dt), s = 0..Hp, when i is informed; none otherwise.
LeaderInput leader_input(const Mission& mission, int i, double t, double dt, std::span<Eigen::Vector3d> path);

//! The formation error the run is judged by now [m]: formation_error() without a mission; with
//! one, with the displacements in force and, with a leader, relative to it (simulator.hpp).
double mission_formation_error(const Scenario& scenario, const Mission& mission, double t,
                               std::span<const Eigen::Vector3d> positions);
//! Whether the mission is over at t: every event applied and the leader at the end of its path.
bool mission_done(const Mission& mission, double t);

//! What quadcopter i knows of the formation at setup: its displacement, its graph neighbours
//! N_i (increasing ids) with theirs, and its predefined reference (references from
//! scenario_references; empty: none).
FormationData formation_data(const Scenario& scenario, int i, const std::vector<std::vector<Eigen::Vector3d>>& references);

//! The quadcopters (or obstacles) one quadcopter takes into account: every candidate within the
//! sensing radius, nearest first (equal distances: smaller id first), at most `max` of them.
//! Sized once for `capacity` candidates; offer() and pick() do not allocate after that.
class NearestFirst {
 public:
  struct Candidate {
    double distance;  //!< [m] in the collision plane (plane_distance), or an obstacle's clearance
    int id;
    bool operator<(const Candidate& o) const { return distance < o.distance || (distance == o.distance && id < o.id); }
  };
  void reserve(int capacity) { candidates_.reserve(static_cast<size_t>(capacity)); }
  void clear() { candidates_.clear(); }
  //! Candidate `id` at `distance`: kept if distance <= radius.
  void offer(int id, double distance, double radius) {
    if (distance <= radius) candidates_.push_back({distance, id});
  }
  //! The nearest `max` candidates offered since clear(), nearest first.
  std::span<const Candidate> pick(int max);
  //! The same, but at least every candidate within `always_within`, at most `cap` in all.
  std::span<const Candidate> pick(int max, double always_within, int cap);

 private:
  std::vector<Candidate> candidates_;
};

//! The quadcopters a controller senses (StepInput::sensed): the nearest max_sensed and, in the
//! robust formulation, every one within safety_reach (its safety cells need them all, issue 13),
//! at most sensing_capacity.
std::span<const NearestFirst::Candidate> pick_sensed(NearestFirst& nearby, const ControllerSettings& settings);
//! How many sensed quadcopters a controller may be passed (buffers are sized to it).
int sensing_capacity(const ControllerSettings& settings);

//! The run's stop rule (success.stop_when_settled): converged (formation error within
//! success.formation_tolerance) with every command component within success.settle_speed for
//! success.settle_steps consecutive steps. Call once per step with that step's commands.
class SettleRule {
 public:
  //! True once the run may stop (always false unless stop_when_settled).
  bool update(const Scenario& scenario, std::span<const Eigen::Vector3d> positions,
              std::span<const Eigen::Vector3d> commands);
  //! The same with the step's formation error [m] given (a mission's: mission_formation_error),
  //! and never before `may_stop` (a mission: mission_done).
  bool update(const Scenario& scenario, double formation_error, std::span<const Eigen::Vector3d> commands, bool may_stop);

 private:
  int settled_ = 0;  //!< consecutive settled steps so far
};

}  // namespace fmpc::sim
