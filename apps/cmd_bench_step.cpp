// Placeholder: implemented by its component's work (see commands.hpp).
#include "commands.hpp"
#include <cstdio>
namespace fmpc::app {
int cmd_bench_step(const Args&) { std::fputs("fmpc: 'bench step' is not implemented yet\n", stderr); return 1; }
}  // namespace fmpc::app
