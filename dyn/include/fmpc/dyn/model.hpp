// The MJCF of a swarm of quadcopters, generated from VehicleParams so the parameters have one
// source, and an owning handle on an mjModel + mjData loaded from MJCF text.
#pragma once

#include "fmpc/dyn/params.hpp"

#include <array>
#include <memory>
#include <string>
#include <vector>

struct mjModel_;
struct mjData_;

namespace fmpc::dyn {

//! MJCF text of n quadcopters named quad0..quad{n-1} (bodies), with sites and actuators
//! quad{i}_rotor{0..3} (RigidBodySwarm uses n = 1 and one mjData per vehicle). Each body: free joint, explicit inertial (diaginertia, so MuJoCo keeps
//! our axes), visual-only geoms (no contacts: separation is the controller's job and is
//! measured, not enforced). Rotors: general actuators, dyntype filter (act' = (ctrl - act)/tau),
//! ctrl = commanded thrust [N], act = thrust, gear (0 0 1 0 0 +-c_yaw) in the rotor site frame.
std::string swarm_mjcf(const VehicleParams& vehicle, int count, double physics_dt, bool rk4);

//! The colour of vehicle i in renders and plots (RGBA in [0, 1], cycles through 8 colours).
std::array<float, 4> vehicle_colour(int i);

//! Owns one mjModel and `data_count` mjData of it (model apart from data: the swarm shares one
//! single-vehicle model and gives each vehicle its own data). Throws MujocoError (with MuJoCo's
//! message) if the text does not compile or a data cannot be made / forwarded.
class MujocoModel {
 public:
  explicit MujocoModel(const std::string& mjcf_text, int data_count = 1);
  ~MujocoModel();
  MujocoModel(const MujocoModel&) = delete;
  MujocoModel& operator=(const MujocoModel&) = delete;

  const mjModel_* model() const { return model_; }
  mjModel_* model() { return model_; }
  int data_count() const { return static_cast<int>(data_.size()); }
  mjData_* data(int i = 0) const { return data_[static_cast<std::size_t>(i)]; }

  //! mj_forward of data i under the throwing handler (setup only).
  void forward(int i = 0);

 private:
  void release();
  mjModel_* model_ = nullptr;
  std::vector<mjData_*> data_;
};

}  // namespace fmpc::dyn
