// The MJCF of a swarm of quadcopters, generated from VehicleParams so the parameters have one
// source, and an owning handle on an mjModel + mjData loaded from MJCF text.
#pragma once

#include "fmpc/dyn/params.hpp"

#include <memory>
#include <string>

struct mjModel_;
struct mjData_;

namespace fmpc::dyn {

//! MJCF text of n quadcopters named quad0..quad{n-1} (bodies), with sites and actuators
//! quad{i}_rotor{0..3}. Each body: free joint, explicit inertial (diaginertia, so MuJoCo keeps
//! our axes), visual-only geoms (no contacts: separation is the controller's job and is
//! measured, not enforced). Rotors: general actuators, dyntype filter (act' = (ctrl - act)/tau),
//! ctrl = commanded thrust [N], act = thrust, gear (0 0 1 0 0 +-c_yaw) in the rotor site frame.
std::string swarm_mjcf(const VehicleParams& vehicle, int count, double physics_dt, bool rk4);

//! Owns an mjModel and its mjData. Throws MujocoError (with MuJoCo's message) if the text does
//! not compile or the data cannot be made / forwarded.
class MujocoModel {
 public:
  explicit MujocoModel(const std::string& mjcf_text);
  ~MujocoModel();
  MujocoModel(const MujocoModel&) = delete;
  MujocoModel& operator=(const MujocoModel&) = delete;

  const mjModel_* model() const { return model_; }
  mjModel_* model() { return model_; }
  mjData_* data() const { return data_; }

  //! mj_forward under the throwing handler (setup only).
  void forward();

 private:
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
};

}  // namespace fmpc::dyn
