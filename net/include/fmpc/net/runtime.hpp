// The processes of the deployment (docs/dds.md): `fmpc agent` (one quadcopter's controller),
// `fmpc world` (motion capture + vehicles stand-in) and `fmpc launch` (both, plus fault injection
// and the gathering of trajectory.csv, summary.json and messages.json).
//
// Step semantics, the simulator's (docs/simulation.md) over the network: at step k the world
// publishes every pose x(k) stamped t_k; agent i takes its pose, the poses it senses, and its
// neighbours' latest states (published after their step k-1: position x_j(k-1), plan U_j*(k-1)
// stamped t_{k-1}); each neighbour's position is taken from its pose when motion capture sees it
// (else extrapolated along its plan to t_k, Eq. 6); it computes u_i(k), publishes its state and
// its command; the world applies the commands for T.
//   lockstep: the world publishes pose k+1 only when every live agent has answered step k, and an
//             agent computes step k only when every live neighbour's state of step k-1 is in:
//             deterministic, equal to `fmpc run` with noise off.
//   realtime: the world ticks every T of wall clock with the latest commands (a command older than
//             cmd_timeout means hover); each agent ticks every T, half a period after the world,
//             with the latest messages it has; a step finishing after the next world tick is a
//             missed deadline (counted; the command is still sent).
#pragma once

#include <fmpc/net/config.hpp>
#include <fmpc/net/validate.hpp>
#include <fmpc/sim/scenario.hpp>

#include <functional>
#include <string>
#include <vector>

namespace fmpc::net {

enum class TimingMode { kLockstep, kRealtime };
const char* to_string(TimingMode);
TimingMode parse_mode(const std::string& s);  //!< throws std::invalid_argument

//! Tests (net/tests/test_alloc.cpp): told when each control period of an in-process agent
//! begins and ends (realtime: a tick, from the wait to the sent command; lockstep: a step, from
//! the wait for its pose to the sent command). Called on the agent's thread; must not allocate.
class LoopProbe {
 public:
  virtual ~LoopProbe() = default;
  virtual void begin(long period) = 0;
  virtual void end(long period) = 0;
};

struct RuntimeOptions {
  DdsOptions dds;
  TimingMode mode = TimingMode::kLockstep;
  double speed = 1.0;             //!< realtime: simulated seconds per wall second
  double duration = -1.0;         //!< [s] overrides the scenario's duration if >= 0
  // Faults injected at the receiving agent (for tests and robustness studies).
  double drop = 0.0;              //!< probability that a neighbour's state message is lost
  double delay = 0.0;             //!< [s] added latency of neighbours' state messages
  // Fault handling.
  double stale_after = 0.25;      //!< [s] a neighbour's message older than this: predicted (reported)
  double lost_after = 1.0;        //!< [s] older than this: static obstacle, connectivity dropped
  double lost_inflation = 0.25;   //!< [m] radius of that obstacle (the neighbour's centre inside it)
  double future_tolerance = 0.05; //!< [s] clock skew allowed on received stamps
  //! [m] received positions must lie within the scenario's envelope (bounds.hpp: the box around
  //! the starts and the formation's possible places) grown by this margin.
  double envelope_margin = 5.0;
  //! [s wall] a writer that sent an implausible sample is ignored for this long (bounds.hpp).
  double quarantine = 2.0;
  double cmd_timeout = 0.5;       //!< [s] world: a vehicle whose command is older hovers
  double step_timeout = 10.0;     //!< [s wall] lockstep: longest wait for one step's answers
  double start_timeout = 60.0;    //!< [s wall] longest wait for every process to be discovered
  //! agent: it joins a run under way (a restart): its first pose may be of any step; otherwise
  //! the first is of step 0, stamped after its own "ready" (docs/dds.md, validation).
  bool joining = false;
  std::string neighbour_positions = "mocap";  //!< mocap: from poses when seen | message: from states only
  std::string stats;              //!< agent: write its statistics (JSON) here at exit
  std::string out;                //!< world: write trajectory.csv, summary.json, world.json here
  std::uint64_t seed = 0;         //!< drop decisions (0: the scenario's seed)
  LoopProbe* probe = nullptr;     //!< tests only (in-process agent); not an option of the commands

  void validate() const;          //!< throws std::invalid_argument naming the option and value
};

//! What is physically possible in `scenario` (docs/dds.md, "Hostile messages"): positions in the
//! envelope = the box around every start x_i(0) and every place the formation can settle,
//! x_j(0) - d_j + d_i (the consensus reference stays in the hull of the z_j(0) = x_j(0) - d_j),
//! grown by options.envelope_margin (with a workspace box, controller.workspace, that box grown
//! by 1 m instead); velocities within the controller's limits (1e-6 relative
//! tolerance); a vehicle's speed at most 1.5 times the corner of the velocity box (rigid bodies
//! overshoot their command), plus 0.05 m and 12 sqrt(3) noise standard deviations per jump;
//! states older than lost_after + delay + 2 T stale; a plan stamp within a horizon of its stamp.
MessageBounds bounds_of(const sim::Scenario& scenario, const RuntimeOptions& options);

//! Options shared by agent, world and launch, parsed from "--name value" pairs (see cmd_net.cpp).
//! `fmpc agent SCENARIO --id I`: runs until the world goes away or SIGTERM/SIGINT. Returns 0.
int run_agent(const sim::Scenario& scenario, int id, const RuntimeOptions& options);
//! `fmpc world SCENARIO`: waits for every controlled agent, steps to the end, writes `out`.
int run_world(const sim::Scenario& scenario, const RuntimeOptions& options);

struct KillSpec {
  int agent = -1;
  double time = 0.0;  //!< [s] simulated time at which the agent's process is killed (SIGKILL)
};

struct LaunchOptions {
  RuntimeOptions runtime;
  std::string scenario_path;
  std::string out = "out/launch";
  std::vector<KillSpec> kills;
  double restart_after = -1.0;    //!< [s] simulated; >= 0: a killed agent is started again after this
  double timeout = 600.0;         //!< [s wall] everything is killed after this
  std::string executable;         //!< the fmpc binary (default: this process's)
  //! Called with the simulated time whenever the launcher's clock (the poses) advances.
  std::function<void(double t)> on_time;
};

//! `fmpc launch`: world + one agent process per controlled quadcopter, faults, outputs gathered
//! into `out` (trajectory.csv, summary.json, scenario.yaml, messages.json, logs/). Returns 0 when
//! the run completed, 1 if a process failed or the timeout struck.
int run_launch(const sim::Scenario& scenario, const LaunchOptions& options);

}  // namespace fmpc::net
