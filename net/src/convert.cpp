#include <fmpc/net/convert.hpp>

namespace fmpc::net {

void to_dds(const AgentMessage& in, AgentStateMsg& out) {
  out.id = in.id;
  out.stamp = in.stamp;
  out.position = to_dds(in.position);
  out.plan_stamp = in.plan_stamp;
  out.plan_length = in.plan_length;
  for (int s = 0; s < kMaxHorizon; ++s) out.plan[s] = to_dds(in.plan[s]);
}

void from_dds(const AgentStateMsg& in, AgentMessage& out) {
  out.id = in.id;
  out.stamp = in.stamp;
  out.position = from_dds(in.position);
  out.plan_stamp = in.plan_stamp;
  out.plan_length = in.plan_length;
  for (int s = 0; s < kMaxHorizon; ++s) out.plan[s] = from_dds(in.plan[s]);
}

}  // namespace fmpc::net
