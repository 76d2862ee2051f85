#include <fmpc/sim/paths.hpp>

#include <cstdlib>

namespace fmpc::sim {

std::string source_path(const std::string& relative) {
  const char* env = std::getenv("FMPC_SOURCE_DIR");
  const std::string root = env && *env ? env : FMPC_SOURCE_DIR;
  return root + "/" + relative;
}

}  // namespace fmpc::sim
