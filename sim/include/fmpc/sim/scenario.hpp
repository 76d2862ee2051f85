// sim/: scenarios, the kinematic swarm simulator and run metrics. May use mpc/ (and dyn/ for the
// rigid-body plant); used by net/, apps/ and bench/.
//
// A Scenario is everything one run needs: quadcopters, formation, graph, obstacles, controller
// settings, noise and the success criterion. It is a plain value (copy it, edit it, run it);
// load_scenario() reads the YAML format of docs/scenario.md and write_scenario() writes it back,
// both along the one key list of scenario_keys.hpp.
#pragma once

#include <fmpc/mpc/obstacle.hpp>
#include <fmpc/mpc/settings.hpp>

#include <Eigen/Core>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace fmpc::sim {

//! Invalid scenario: the message reads "file: key.path: problem". An std::invalid_argument, so the
//! `fmpc` front end maps it to exit status 2.
class ScenarioError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct AgentSpec {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();      //!< x_i(0) [m]
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();  //!< d_i [m] (Eq. 2)
  bool controlled = true;  //!< false: holds its position (hovering anchor, Sec. 4.3) and still broadcasts
};

struct NoiseSettings {
  double position_stddev = 0.0;  //!< [m] Gaussian noise on neighbours' communicated (and sensed) positions
};

//! In-process message loss and delay (issue 13): each message from j to i is lost with
//! probability `drop`, independently per receiver, sender and step (a pure function of `seed`),
//! and otherwise delivered `delay` seconds late, rounded up to whole periods; the receiver holds
//! the newest message that has arrived. Sensing (positions within the sensing radius) is not
//! affected. drop = delay = 0: every message on time, as before.
struct NetworkSettings {
  double drop = 0.0;       //!< [0, 1) probability that one message is lost
  double delay = 0.0;      //!< [s] >= 0
  std::uint64_t seed = 1;  //!< the loss pattern
  //! The simulator keeps this many periods of messages: a delay of more periods is refused.
  static constexpr int kMaxDelaySteps = 48;
  bool active() const { return drop > 0.0 || delay > 0.0; }
  //! Delay in whole periods of `dt`: ceil(delay / dt) (a hair above a multiple counts as it).
  int delay_steps(double dt) const;
};

struct SuccessSettings {
  double formation_tolerance = 0.05;  //!< [m] formation error that counts as converged
  //! Stop the run early once converged and settled (experiments use it; `fmpc run` does not by default).
  bool stop_when_settled = false;
  int settle_steps = 20;              //!< consecutive converged steps with every command below settle_speed
  double settle_speed = 0.5;          //!< [m/s] (noise keeps commands jittering at a few cm/s)
};

//! The vehicle model. `kinematic` is Eq. 6; `mujoco` (dyn/) reads its own keys from `options_yaml`.
struct DynamicsSpec {
  std::string model = "kinematic";
  std::string options_yaml;  //!< the `dynamics` mapping without `model`, as YAML text ("" if none)
};

//! One step of a mission (issue 14, docs/scenario.md "mission"): from `at` on, the leader flies to
//! a goal, or along waypoints, or the formation changes.
struct MissionEvent {
  enum class Kind : std::uint8_t { kGoal, kWaypoints, kFormation };
  enum class Assign : std::uint8_t { kKeep, kOptimal };  //!< keep: each slot keeps its quadcopter
  double at = 0.0;                         //!< [s] applies from this time on
  Kind kind = Kind::kGoal;
  std::vector<Eigen::Vector3d> points;     //!< [m] goal: one point; waypoints: in order
  std::vector<Eigen::Vector3d> formation;  //!< [m] kFormation: the new displacements, one per slot
  Assign assign = Assign::kKeep;
};

//! The virtual leader: where the formation's reference point should be.
struct LeaderSpec {
  //! [m] its start; load_scenario fills the default, the mean of x_i(0) - d_i
  //! (default_leader_position); a scenario built in code sets it.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double speed = 0.5;          //!< [m/s] along its path, > 0
  bool informed_all = true;    //!< every controlled quadcopter hears the leader
  std::vector<int> informed;   //!< otherwise these (the others follow through the graph)
  double gain = 1.0;           //!< g: weight of the leader term in an informed quadcopter's consensus
};

//! `mission`: a virtual leader and a list of events. Absent (enabled false): today's behaviour.
struct MissionSpec {
  bool enabled = false;      //!< the scenario has a `mission` mapping
  bool has_leader = false;   //!< it has a `mission.leader` mapping
  LeaderSpec leader;
  std::vector<MissionEvent> events;  //!< in increasing (non-decreasing) `at`
};

struct Scenario {
  std::string name;
  std::string source;         //!< file it was read from (for messages); "" if built in code
  std::uint64_t seed = 1;
  double dt = 0.1;            //!< T [s] (Eq. 6); the key dt sets controller.period with it
  double duration = 30.0;     //!< [s] simulated time limit
  std::vector<AgentSpec> agents;  //!< index = quadcopter id
  //! (n x n) adjacency(i, j) = 1: i receives from j (j in N_i). Zero diagonal. Has a spanning tree.
  Eigen::MatrixXi adjacency;
  std::vector<Obstacle> obstacles;
  ControllerSettings controller;  //!< controller.period == dt
  bool second_pass = false;   //!< controller.second_pass: re-broadcast plans and solve again each step
  double reference_step = 0.01;  //!< controller.reference_step: Euler step T_r of Eq. 33 [s]
  NoiseSettings noise;
  NetworkSettings network;
  SuccessSettings success;
  DynamicsSpec dynamics;
  MissionSpec mission;        //!< issue 14; not enabled: none

  int size() const { return static_cast<int>(agents.size()); }
  //! Number of control steps taken after the initial state: round(duration / dt).
  int steps() const;
  //! N_i: whom agent i receives from, in increasing id order.
  std::vector<int> neighbours(int i) const;
  //! Collision distances in the x-y plane (controller.collision.plane == xy).
  bool planar() const { return controller.collision.plane == Plane::kXY; }
};

//! Reads and checks a scenario file: every key as it is read, then what needs the whole scenario
//! (once; validate_scenario need not run again). Throws ScenarioError. `warnings` (if given)
//! receives the warnings, one line each.
Scenario load_scenario(const std::string& path, std::vector<std::string>* warnings = nullptr);
//! Parses scenario text; `filename` only names the source in messages. Throws ScenarioError.
Scenario parse_scenario(const std::string& text, const std::string& filename, std::vector<std::string>* warnings = nullptr);
//! Checks a scenario built or edited in code: every key as the reader checks a file's, then what
//! needs the whole scenario. Throws ScenarioError. Returns warnings (empty if none), one line each.
std::vector<std::string> validate_scenario(const Scenario& scenario);
//! The scenario as YAML with every key explicit (resolved defaults), readable by parse_scenario.
std::string write_scenario(const Scenario& scenario);

//! A YAML file holding a non-empty list of [x, y, z] points (`fmpc command --waypoints FILE`,
//! `--formation FILE`). Throws ScenarioError ("file: [k]: problem") on bad input.
std::vector<Eigen::Vector3d> load_points(const std::string& path);

//! The leader's default start: the mean over the quadcopters of x_i(0) - d_i (where consensus of
//! the virtual agents would begin).
Eigen::Vector3d default_leader_position(const Scenario& scenario);

//! Assumption 3: some quadcopter (a root) reaches every other one along information flow
//! (j -> i when i receives from j). Returns a root, or -1 if there is none.
int spanning_tree_root(const Eigen::MatrixXi& adjacency);

//! Graph helpers: adjacency matrices in the "row i receives from column j" convention.
Eigen::MatrixXi complete_graph(int n);
Eigen::MatrixXi undirected_graph(int n, const std::vector<std::pair<int, int>>& edges);

}  // namespace fmpc::sim
