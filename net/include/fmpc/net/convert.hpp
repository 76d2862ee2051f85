// fmpc::AgentMessage (the message the simulator passes in-process) <-> its IDL type, field by field.
#pragma once

#include <fmpc/mpc/message.hpp>
#include <fmpc/net/topics.hpp>

namespace fmpc::net {

static_assert(fmpc_msg_dds__MAX_HORIZON == kMaxHorizon, "IDL MAX_HORIZON must equal fmpc::kMaxHorizon");

//! Copies every field; the whole plan array is copied (entries past plan_length included).
void to_dds(const AgentMessage& in, AgentStateMsg& out);
//! Copies every field as received, plan_length included even when out of range: the validator
//! (validate.hpp) judges it. Never reads past the fixed-size arrays.
void from_dds(const AgentStateMsg& in, AgentMessage& out);

inline fmpc_msg_dds__Vector3_ to_dds(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
inline Eigen::Vector3d from_dds(const fmpc_msg_dds__Vector3_& v) { return {v.x, v.y, v.z}; }

}  // namespace fmpc::net
