// Placeholder: implemented by its component's work (see commands.hpp).
#include "commands.hpp"
#include <cstdio>
namespace fmpc::app {
int cmd_run(const Args&) { std::fputs("fmpc: 'run' is not implemented yet\n", stderr); return 1; }
int cmd_validate(const Args&) { std::fputs("fmpc: 'validate' is not implemented yet\n", stderr); return 1; }
int cmd_plot(const Args&) { std::fputs("fmpc: 'plot' is not implemented yet\n", stderr); return 1; }
int cmd_experiment(const Args&) { std::fputs("fmpc: 'experiment' is not implemented yet\n", stderr); return 1; }
int cmd_bench_swarm(const Args&) { std::fputs("fmpc: 'bench swarm' is not implemented yet\n", stderr); return 1; }
}  // namespace fmpc::app
