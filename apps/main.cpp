// fmpc: the command-line front end. Dispatches to the subcommands of commands.hpp.
#include "commands.hpp"

#include <cstdio>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>

namespace {

constexpr const char* kUsage =
    "usage: fmpc <command> [arguments]\n"
    "  run SCENARIO [--out DIR] [--plot] [--view]     fly a scenario, write trajectory.csv and summary.json\n"
    "  validate SCENARIO                              check a scenario file\n"
    "  schema [scenario|controller] [--update FILE]   every scenario key (markdown); --update: the tables in FILE\n"
    "  plot DIR                                       figures of a finished run\n"
    "  view DIR [--out FILE]                          the run as a 3-D replay in one HTML file\n"
    "  experiment NAME [--runs N] [--jobs J] [--out DIR]   the paper's experiments (table1, horizon, reference)\n"
    "  bench step|qp|swarm|dds ...                    benchmarks\n"
    "  agent SCENARIO --id I                          one quadcopter's controller as a DDS process\n"
    "  world SCENARIO                                 the simulated world (mocap + vehicles) as a DDS process\n"
    "  launch SCENARIO [--out DIR] [--secure DIR]     world + one agent process per quadcopter\n"
    "  keys init DIR | keys add DIR --agents N        DDS Security keystore (SROS2 layout)\n"
    "  command --goal x,y,z | --waypoints F | --formation F [--assign optimal] [--at T]   a live mission command\n";

int dispatch(const std::string& command, const fmpc::app::Args& rest) {
  using namespace fmpc::app;
  if (command == "run") return cmd_run(rest);
  if (command == "validate") return cmd_validate(rest);
  if (command == "schema") return cmd_schema(rest);
  if (command == "plot") return cmd_plot(rest);
  if (command == "view") return cmd_view(rest);
  if (command == "experiment") return cmd_experiment(rest);
  if (command == "agent") return cmd_agent(rest);
  if (command == "world") return cmd_world(rest);
  if (command == "launch") return cmd_launch(rest);
  if (command == "keys") return cmd_keys(rest);
  if (command == "command") return cmd_command(rest);
  if (command == "bench") {
    if (rest.empty()) throw std::invalid_argument("bench needs one of: step, qp, swarm, dds");
    const Args sub(rest.begin() + 1, rest.end());
    if (rest[0] == "step") return cmd_bench_step(sub);
    if (rest[0] == "qp") return cmd_bench_qp(sub);
    if (rest[0] == "swarm") return cmd_bench_swarm(sub);
    if (rest[0] == "dds") return cmd_bench_dds(sub);
    throw std::invalid_argument("unknown benchmark '" + rest[0] + "' (step, qp, swarm, dds)");
  }
  if (command == "help" || command == "--help" || command == "-h") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  throw std::invalid_argument("unknown command '" + command + "'\n" + kUsage);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fputs(kUsage, stderr);
    return 2;
  }
  const fmpc::app::Args rest(argv + 2, argv + argc);
  try {
    return dispatch(argv[1], rest);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "fmpc %s: %s\n", argv[1], e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fmpc %s: internal error: %s\n", argv[1], e.what());
    return 1;
  }
}
