// Run metrics computed from a recorded Trajectory (so the DDS runtime, which records its own,
// gets the same numbers), and the run's output files: trajectory.csv, summary.json, scenario.yaml.
#pragma once

#include <fmpc/sim/scenario.hpp>
#include <fmpc/sim/trajectory.hpp>

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace fmpc::sim {

struct Summary {
  bool success = false;                  //!< converged, no collision, no connectivity violation
  std::optional<int> converged_step;     //!< first step from which the formation error stays within tolerance
  double final_formation_error = 0.0;    //!< [m] max over pairs |z_i - z_j| at the last step
  std::optional<double> min_agent_distance;     //!< [m] collision plane; none with one quadcopter
  std::optional<double> min_obstacle_clearance; //!< [m] collision plane; none without obstacles
  std::optional<double> max_edge_distance;      //!< [m] 3-D, largest neighbour distance; none without edges
  int collisions = 0;                    //!< quadcopter-steps closer than D to a quadcopter or an obstacle
  int connectivity_violations = 0;       //!< edge-steps farther than E (when connectivity constraints are on)
  int steps = 0;                         //!< recorded steps (step 0 included)
  double final_time = 0.0;               //!< [s]
  bool stopped_early = false;
  struct Timing {
    double median = 0.0, p99 = 0.0, max = 0.0;  //!< [us] over controlled quadcopter-steps
  } solve_us;
  std::map<std::string, int> statuses;   //!< status -> quadcopter-steps
  std::vector<double> path_length;       //!< (n) [m] 3-D path length of each quadcopter
  //! RMS over controlled quadcopters and steps of |u(k+1) - u(k)| [m/s]: lower is smoother.
  double command_roughness = 0.0;

  //! Issue 14: what a mission achieved, event by event (none without a mission).
  struct Event {
    int index = 0;
    double at = 0.0;                     //!< [s]
    std::string kind;                    //!< goal | waypoints | formation
    std::vector<Eigen::Vector3d> points; //!< [m] the goal, the waypoints or the displacements
    std::string assign;                  //!< formation: keep | optimal ("" otherwise)
    //! [s] first record from `at` on at which the event is done: a goal / the last waypoint with
    //! the leader there and the formation around it, or the new formation reached (null: never,
    //! e.g. a later event came first).
    std::optional<double> reached_at;
    //! Over the event's window (from its `at` to the next event's, or the end).
    std::optional<double> min_agent_distance;  //!< [m] collision plane
    std::optional<double> max_edge_distance;   //!< [m] 3-D, linked pairs
    int collisions = 0;                  //!< quadcopter-steps closer than D (as `collisions`)
    int connectivity_violations = 0;     //!< edge-steps beyond E (connectivity on)
  };
  struct MissionResult {
    std::vector<Event> events;
    //! |mean over controlled i of (x_i - d_i) - L| [m]: the formation's reference point against
    //! the leader, over every record with a leader, and over the steady straight stretches
    //! (at least kSteadyTime on one straight segment of the leader's path).
    struct Error {
      int records = 0;
      double rms = 0.0, max = 0.0;
    } reference_point, steady_tracking;
  };
  std::optional<MissionResult> mission;
};

//! [s] time on one straight segment of the leader's path after which its tracking counts as steady.
inline constexpr double kSteadyTime = 3.0;

//! The metrics of issue 3 section 3 (docs/simulation.md defines each).
Summary summarize(const Scenario& scenario, const Trajectory& trajectory);

//! trajectory.csv: header `step,t,agent,x,y,z,ux,uy,uz,status,solve_us`, one row per quadcopter per step.
std::string trajectory_csv(const Trajectory& trajectory);
//! summary.json text (keys in a fixed order).
std::string summary_json(const Summary& summary, const Scenario& scenario);

//! mission.csv (issue 14): `step,t,leader_x,leader_y,leader_z,event,slot_0,...`, one row per
//! record: the leader (empty without one), the index of the last event applied (-1: none) and
//! each quadcopter's slot. Empty text without a mission.
std::string mission_csv(const Trajectory& trajectory);

//! Writes trajectory.csv, summary.json and scenario.yaml (and with a mission mission.csv) into
//! `dir` (created if needed); every file is written to a temporary name and renamed, so a reader
//! never sees half a file.
void write_run(const std::string& dir, const Scenario& scenario, const Trajectory& trajectory, const Summary& summary);

//! Writes `text` to `path` through a temporary file and a rename.
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace fmpc::sim
