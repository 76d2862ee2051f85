// Placeholder: implemented by its component's work (see commands.hpp).
#include "commands.hpp"
#include <cstdio>
namespace fmpc::app {
int cmd_agent(const Args&) { std::fputs("fmpc: 'agent' is not implemented yet\n", stderr); return 1; }
int cmd_world(const Args&) { std::fputs("fmpc: 'world' is not implemented yet\n", stderr); return 1; }
int cmd_launch(const Args&) { std::fputs("fmpc: 'launch' is not implemented yet\n", stderr); return 1; }
int cmd_bench_dds(const Args&) { std::fputs("fmpc: 'bench dds' is not implemented yet\n", stderr); return 1; }
}  // namespace fmpc::app
