// Topic names, types and QoS of the deployment (docs/dds.md). ROS 2 conventions: topic names
// prefixed `rt/`, types fmpc::msg::dds_::<Name>_ (IDL in net/idl/fmpc_msgs.idl).
#pragma once

#include <fmpc/net/dds.hpp>

#include <fmpc_msgs.h>

#include <string>

namespace fmpc::net {

using AgentStateMsg = fmpc_msg_dds__AgentState_;      //!< fmpc::msg::dds_::AgentState_
using PoseMsg = fmpc_msg_dds__Pose_;                  //!< fmpc::msg::dds_::Pose_
using VelocityCommandMsg = fmpc_msg_dds__VelocityCommand_;  //!< fmpc::msg::dds_::VelocityCommand_
using MissionCommandMsg = fmpc_msg_dds__MissionCommand_;    //!< fmpc::msg::dds_::MissionCommand_ (issue 14)

template <>
struct TypeSupport<AgentStateMsg> {
  static const dds_topic_descriptor_t* descriptor() { return &fmpc_msg_dds__AgentState__desc; }
};
template <>
struct TypeSupport<PoseMsg> {
  static const dds_topic_descriptor_t* descriptor() { return &fmpc_msg_dds__Pose__desc; }
};
template <>
struct TypeSupport<VelocityCommandMsg> {
  static const dds_topic_descriptor_t* descriptor() { return &fmpc_msg_dds__VelocityCommand__desc; }
};

template <>
struct TypeSupport<MissionCommandMsg> {
  static const dds_topic_descriptor_t* descriptor() { return &fmpc_msg_dds__MissionCommand__desc; }
};

//! rt/fmpc/mission: MissionCommand_, `fmpc command` (a ground station) -> every agent and the world.
inline std::string mission_topic() { return "rt/fmpc/mission"; }

//! rt/fmpc/agent<i>/state: AgentState_, agent i -> its neighbours.
inline std::string state_topic(int i) { return "rt/fmpc/agent" + std::to_string(i) + "/state"; }
//! rt/fmpc/agent<i>/pose: Pose_, motion capture (the world process) -> agent i and anyone sensing.
inline std::string pose_topic(int i) { return "rt/fmpc/agent" + std::to_string(i) + "/pose"; }
//! rt/fmpc/agent<i>/cmd: VelocityCommand_, agent i -> vehicle i (the world process).
inline std::string cmd_topic(int i) { return "rt/fmpc/agent" + std::to_string(i) + "/cmd"; }

// Every topic is reliable and transient-local: a sample written before the reader side has
// discovered the writer is still delivered (volatile readers would miss it, and a lockstep agent
// waiting for it would stall), and a (re)starting process gets the latest samples at once.
//! Keep the last 32: a lockstep agent must see every state of the previous step.
inline constexpr TopicQos kStateQos{true, 32, true};
//! Keep the last 1: only the latest pose matters.
inline constexpr TopicQos kPoseQos{true, 1, true};
//! Keep the last 4.
inline constexpr TopicQos kCmdQos{true, 4, true};
//! Readers of poses and commands keep more than their writers: a sample from another writer on
//! the same (key-less) topic, a forged one, must not push the genuine one out of the reader's
//! history before it is taken; the validators then judge each (validate.hpp).
inline constexpr TopicQos kPoseReaderQos{true, 8, true};
inline constexpr TopicQos kCmdReaderQos{true, 16, true};
//! Mission commands: keep the last 16 (a restarted agent replays them in order), readers 32.
inline constexpr TopicQos kMissionQos{true, 16, true};
inline constexpr TopicQos kMissionReaderQos{true, 32, true};

}  // namespace fmpc::net
