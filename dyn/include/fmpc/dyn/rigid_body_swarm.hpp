// N rigid-body quadcopters, each flown by its own LowLevelController. Model apart from data:
// one single-vehicle mjModel, fixed at construction, shared by N mjData (one per vehicle; the
// vehicles interact only through the formation controller, never through contacts); reset()
// and advance() write only the data, the controllers and the output buffers. The constructor allocates and may
// throw (std::invalid_argument for bad settings, MujocoError for MuJoCo); advance() does
// neither and always returns a status.
//
// Step semantics: advance(commands, period) holds each vehicle's command for `period`; inside,
// physics runs at physics_dt, the low-level controllers at control_dt (zero-order hold of the
// rotor commands), gusts are updated at control_dt, and in FeedMode::kPosition the position
// references are Euler-integrated from the commands every reference_period (T_r).
#pragma once

#include "fmpc/dyn/low_level_controller.hpp"
#include "fmpc/dyn/model.hpp"
#include "fmpc/dyn/params.hpp"

#include <Eigen/Core>
#include <random>
#include <vector>

namespace fmpc::dyn {

enum class StepStatus {
  kOk,
  kInvalidPeriod,     //!< period not a positive multiple of physics_dt: nothing advanced
  kInvalidCommand,    //!< wrong size: nothing advanced; non-finite entries: treated as zero
  kDiverged,          //!< MuJoCo reported a bad acceleration / state and reset the data
  kPhysicsError,      //!< MuJoCo raised an error; the swarm must be reset()
};
const char* to_string(StepStatus status);

struct StepResult {
  StepStatus status = StepStatus::kOk;
  int saturated_updates = 0;  //!< low-level updates with some limit active (all vehicles)
  int nonfinite_commands = 0;  //!< command entries replaced by zero
};

class RigidBodySwarm {
 public:
  RigidBodySwarm(int count, const SwarmSettings& settings);
  ~RigidBodySwarm();
  RigidBodySwarm(const RigidBodySwarm&) = delete;
  RigidBodySwarm& operator=(const RigidBodySwarm&) = delete;

  int size() const { return count_; }
  const SwarmSettings& settings() const { return settings_; }

  //! Hovering at rest, level, heading 0, rotors at hover thrust, at positions (3 x N) [m].
  //! Clears integrals, gusts (restarted from the seed) and the hold flags.
  void reset(const Eigen::Matrix3Xd& positions);
  //! Same, with initial attitudes (4 x N unit quaternions w, x, y, z) instead of level.
  void reset(const Eigen::Matrix3Xd& positions, const Eigen::Matrix4Xd& attitudes);

  //! Vehicle i ignores its commands and holds the position it has when this is called
  //! (the uncontrolled hovering anchor of Sec. 4.3), or resumes taking commands.
  void set_hold(int i, bool hold);

  //! Commands (3 x N) [m/s] held for `period` [s]. No allocation, never throws.
  StepResult advance(const Eigen::Ref<const Eigen::Matrix3Xd>& velocity_commands, double period);

  double time() const { return time_; }                                 //!< since reset [s]
  const Eigen::Matrix3Xd& positions() const { return positions_; }      //!< true (3 x N) [m]
  const Eigen::Matrix3Xd& velocities() const { return velocities_; }    //!< true (3 x N) [m/s]
  const Eigen::Matrix4Xd& attitudes() const { return attitudes_; }      //!< quaternions w,x,y,z (4 x N)
  const Eigen::Matrix4Xd& rotor_thrusts() const { return rotor_thrusts_; }  //!< actual (4 x N) [N]
  const Eigen::Matrix3Xd& position_references() const { return position_refs_; }  //!< kPosition (3 x N)
  Eigen::Vector3d wind() const { return settings_.disturbances.wind + gust_; }  //!< now [m/s]

  //! Places the vehicles' bodies (only the kinematics, for the renderer: replaying a recorded or
  //! kinematic run). Invalidates the flight state: reset() before flying again. Not real time.
  void pose_for_rendering(const Eigen::Matrix3Xd& positions, const Eigen::Matrix4Xd& attitudes,
                          const Eigen::Matrix4Xd& rotor_thrusts);

  //! Direct access for the renderer and for tests.
  const MujocoModel& mujoco() const { return mujoco_; }

 private:
  void read_state();
  void control_update();
  void apply_drag();
  long bad_state_warnings() const;

  int count_;
  SwarmSettings settings_;
  MujocoModel mujoco_;
  std::vector<LowLevelController> controllers_;
  int control_every_ = 1;    //!< physics steps per low-level update
  int reference_every_ = 1;  //!< physics steps per T_r
  long step_ = 0;            //!< physics steps since reset
  double time_ = 0.0;
  int body_id_ = 0, qpos_adr_ = 0, qvel_adr_ = 0, act_adr_ = 0, ctrl_adr_ = 0;  //!< in each data
  std::vector<bool> hold_;
  void shape_commands();     //!< command_ramp_time: signal_ and slope_ at the current time
  Eigen::Matrix3Xd positions_, velocities_, position_refs_, hold_positions_, commands_;
  Eigen::Matrix3Xd previous_commands_;  //!< the shaped signal at the start of this period
  Eigen::Matrix3Xd signal_, slope_;     //!< shaped command now [m/s] and its slope [m/s^2]
  long period_start_ = 0;               //!< physics step at which the current commands arrived
  Eigen::Matrix4Xd attitudes_, rotor_thrusts_;
  Eigen::Vector3d gust_ = Eigen::Vector3d::Zero();
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  int saturated_ = 0;
};

}  // namespace fmpc::dyn
