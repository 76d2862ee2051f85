// The one message type a quadcopter sends its neighbours: in-process in the simulator, over DDS in
// the deployment (net/ maps it field by field to its IDL type). Fixed capacity, no allocation.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>

namespace fmpc {

inline constexpr int kMaxHorizon = 50;  //!< largest prediction horizon Hp (and so Hu) supported

//! A zero plan (Eigen vectors are not zeroed by value-initialisation).
inline std::array<Eigen::Vector3d, kMaxHorizon> zero_plan() {
  std::array<Eigen::Vector3d, kMaxHorizon> p;
  for (auto& v : p) v.setZero();
  return p;
}

//! What quadcopter `id` tells its neighbours.
//! Semantics: `position` was measured at time `stamp`; `plan[0..plan_length)` is the input sequence
//! U* (Eq. 9) computed at time `plan_stamp`, plan[s] applied over [plan_stamp + s T, plan_stamp + (s+1) T),
//! the last element held after the end. plan[0] is the paper's first optimal input u*(k|k) (Eq. 13).
//! plan_length == 0 means no plan is shared (the decentralized architecture).
struct AgentMessage {
  std::int32_t id = -1;
  double stamp = 0.0;                          //!< [s] time of `position`
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  //!< [m] x_j(stamp), world frame
  double plan_stamp = 0.0;                     //!< [s] time the plan starts
  std::int32_t plan_length = 0;                //!< number of valid entries of plan (<= kMaxHorizon)
  std::array<Eigen::Vector3d, kMaxHorizon> plan = zero_plan();  //!< [m/s] planned velocities
};

//! A quadcopter seen by sensing (or motion capture) rather than by message: position only.
struct SensedAgent {
  std::int32_t id = -1;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  //!< [m] at the current time
};

}  // namespace fmpc
