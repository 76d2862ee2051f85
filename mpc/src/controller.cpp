// STUB so that the simulator can be developed: an unconstrained consensus law (Eq. 4), clipped.
// Replaced by the MPC of Sec. 3 / Appendix A (issue 2, controller helper).
#include <fmpc/mpc/controller.hpp>

#include <stdexcept>

namespace fmpc {

const char* to_string(StepStatus s) {
  switch (s) {
    case StepStatus::kOptimal: return "optimal";
    case StepStatus::kRelaxed: return "relaxed";
    case StepStatus::kFallback: return "fallback";
  }
  return "?";
}

struct Controller::Impl {
  ControllerSettings settings;
  FormationData formation;
  StepOutput out;
  std::vector<Eigen::Vector3d> plan, predicted;
};

Controller::Controller(const ControllerSettings& settings, const FormationData& formation)
    : impl_(std::make_unique<Impl>()) {
  settings.validate();
  impl_->settings = settings;
  impl_->formation = formation;
  impl_->plan.assign(settings.control_horizon, Eigen::Vector3d::Zero());
  impl_->predicted.assign(settings.prediction_horizon, Eigen::Vector3d::Zero());
}
Controller::~Controller() = default;
Controller::Controller(Controller&&) noexcept = default;
Controller& Controller::operator=(Controller&&) noexcept = default;

const StepOutput& Controller::step(const StepInput& in) {
  auto& s = impl_->settings;
  Eigen::Vector3d u = Eigen::Vector3d::Zero();
  const Eigen::Vector3d zi = in.position - impl_->formation.displacement;
  for (const auto& m : in.messages)
    for (const auto& n : impl_->formation.neighbours)
      if (n.id == m.id) u += (m.position - n.displacement) - zi;
  u = u.cwiseMax(s.velocity_min).cwiseMin(s.velocity_max);
  for (auto& p : impl_->plan) p = u;
  for (int t = 0; t < s.prediction_horizon; ++t) impl_->predicted[t] = in.position + (t + 1) * s.period * u;
  impl_->out.command = u;
  impl_->out.plan = impl_->plan;
  impl_->out.predicted = impl_->predicted;
  return impl_->out;
}

AgentMessage Controller::message(const StepInput& in) const {
  AgentMessage m;
  m.id = impl_->formation.id;
  m.stamp = in.time;
  m.position = in.position;
  m.plan_stamp = in.time;
  m.plan_length = impl_->settings.architecture == Architecture::kDistributed
                      ? static_cast<std::int32_t>(impl_->plan.size()) : 0;
  for (int s = 0; s < m.plan_length; ++s) m.plan[s] = impl_->plan[s];
  return m;
}

const ControllerSettings& Controller::settings() const { return impl_->settings; }
const FormationData& Controller::formation() const { return impl_->formation; }

std::vector<std::vector<Eigen::Vector3d>> predefined_references(const Eigen::MatrixXi&,
                                                                const std::vector<Eigen::Vector3d>& z0,
                                                                double, double, int steps) {
  std::vector<std::vector<Eigen::Vector3d>> r(z0.size());
  for (size_t i = 0; i < z0.size(); ++i) r[i].assign(steps + 1, z0[i]);
  return r;
}

}  // namespace fmpc
