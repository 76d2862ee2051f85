#include <fmpc/sim/trajectory.hpp>

namespace fmpc::sim {

const char* to_string(AgentStatus s) {
  switch (s) {
    case AgentStatus::kOptimal: return "optimal";
    case AgentStatus::kRelaxed: return "relaxed";
    case AgentStatus::kFallback: return "fallback";
    case AgentStatus::kUncontrolled: return "uncontrolled";
  }
  return "?";
}

AgentStatus agent_status(StepStatus s) {
  switch (s) {
    case StepStatus::kOptimal: return AgentStatus::kOptimal;
    case StepStatus::kRelaxed: return AgentStatus::kRelaxed;
    case StepStatus::kFallback: return AgentStatus::kFallback;
  }
  return AgentStatus::kFallback;
}

void Trajectory::reserve(int n, int records) {
  agents = n;
  const size_t total = static_cast<size_t>(n) * static_cast<size_t>(records);
  step.reserve(records);
  time.reserve(records);
  position.reserve(total);
  command.reserve(total);
  status.reserve(total);
  solve_us.reserve(total);
}

void MissionTrack::reserve(int n, int records) {
  const size_t total = static_cast<size_t>(n) * static_cast<size_t>(records);
  leader.reserve(records);
  arrived.reserve(records);
  segment_time.reserve(records);
  path_event.reserve(records);
  formation_event.reserve(records);
  applied.reserve(records);
  slot.reserve(total);
  displacement.reserve(total);
}

void Trajectory::append(int k, double t, std::span<const Eigen::Vector3d> positions, std::span<const Eigen::Vector3d> commands,
                        std::span<const AgentStatus> statuses, std::span<const float> solve_times) {
  step.push_back(k);
  time.push_back(t);
  for (int i = 0; i < agents; ++i) {
    position.push_back(positions[i]);
    command.push_back(commands[i]);
    status.push_back(statuses[i]);
    solve_us.push_back(solve_times[i]);
  }
}

}  // namespace fmpc::sim
