// Builds without MuJoCo (FMPC_WITH_MUJOCO=OFF): --render reports why it cannot work.
#include <fmpc/sim/render.hpp>

#include <stdexcept>

namespace fmpc::sim {

bool rendering_available() { return false; }

std::vector<std::string> render_run(const std::string&, const Scenario&, const Trajectory&, const Plant&,
                                    const RenderOptions&) {
  throw std::runtime_error("--render needs MuJoCo: this build has FMPC_WITH_MUJOCO=OFF (dyn/ not built)");
}

}  // namespace fmpc::sim
