// What a run records, step by step and quadcopter by quadcopter: the input of the metrics and of
// trajectory.csv. The simulator fills it; the DDS runtime fills one from its logs to reuse both.
#pragma once

#include <fmpc/mpc/controller.hpp>
#include <fmpc/sim/scenario.hpp>

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

namespace fmpc::sim {

//! A quadcopter's outcome at one step: the controller's StepStatus, or not controlled at all.
enum class AgentStatus : std::uint8_t { kOptimal, kRelaxed, kFallback, kUncontrolled };
const char* to_string(AgentStatus);
AgentStatus agent_status(StepStatus);

//! A mission's state at each record (issue 14; empty without a mission): mission.csv and the
//! per-event metrics of summary.json. Filled by Mission::record alongside Trajectory::append.
struct MissionTrack {
  bool has_leader = false;
  std::vector<Eigen::Vector3d> leader;        //!< (records) L(t_k) [m] (with a leader)
  std::vector<char> arrived;                  //!< (records) the leader at the end of its path
  std::vector<double> segment_time;           //!< (records) [s] on the current straight segment, -1 arrived
  std::vector<int> path_event, formation_event, applied;  //!< (records) events in force (-1: none), events applied
  std::vector<int> slot;                      //!< (records x n) each quadcopter's slot
  std::vector<Eigen::Vector3d> displacement;  //!< (records x n) its slot's displacement [m]
  std::vector<MissionEvent> events;           //!< every event, in the order they applied (Mission::events)
  int records() const { return static_cast<int>(leader.size()); }
  void reserve(int n, int records);  //!< room for `records` records of n quadcopters
};

struct Trajectory {
  int agents = 0;                        //!< n
  std::vector<int> step;                 //!< (steps) control step index k of each record
  std::vector<double> time;              //!< (steps) t_k [s]
  std::vector<Eigen::Vector3d> position; //!< (steps x n) x_i(k) [m], record-major
  std::vector<Eigen::Vector3d> command;  //!< (steps x n) u_i(k) [m/s], computed at step k
  std::vector<AgentStatus> status;       //!< (steps x n)
  std::vector<float> solve_us;           //!< (steps x n) controller wall time [us]; 0 if uncontrolled
  bool stopped_early = false;            //!< the run stopped once converged and settled
  MissionTrack mission;                  //!< issue 14: empty without a mission

  int records() const { return static_cast<int>(time.size()); }
  const Eigen::Vector3d& x(int r, int i) const { return position[static_cast<size_t>(r) * agents + i]; }
  const Eigen::Vector3d& u(int r, int i) const { return command[static_cast<size_t>(r) * agents + i]; }
  AgentStatus s(int r, int i) const { return status[static_cast<size_t>(r) * agents + i]; }
  float us(int r, int i) const { return solve_us[static_cast<size_t>(r) * agents + i]; }
  //! Reserves room for `records` records of `n` quadcopters.
  void reserve(int n, int records);
  //! Appends the record of step k at time t [s]: every quadcopter's position, command, status
  //! and solve time (n = agents each). No allocation within the reserved room.
  void append(int k, double t, std::span<const Eigen::Vector3d> positions, std::span<const Eigen::Vector3d> commands,
              std::span<const AgentStatus> statuses, std::span<const float> solve_us);
};

}  // namespace fmpc::sim
