// The subcommands of `fmpc`. Each takes the arguments after its own name and returns the exit
// status: 0 the job ran (whatever its outcome), 2 invalid input (message on stderr, nothing
// written), 1 internal error. Throwing std::invalid_argument also means 2 (main() prints it).
// Exceptions: `fmpc launch` and `bench dds` return 1 also when the run failed (the reasons
// printed), `fmpc agent` and `world` 1 when their peers were not discovered (docs/dds.md,
// "Exit codes").
#pragma once

#include <string>
#include <vector>

namespace fmpc::app {

using Args = std::vector<std::string>;

int cmd_run(const Args& args);         // fmpc run SCENARIO [--out DIR] [--seed N] [--plot] ...   (cmd_sim.cpp)
int cmd_validate(const Args& args);    // fmpc validate SCENARIO                                  (cmd_sim.cpp)
int cmd_schema(const Args& args);      // fmpc schema [SECTION] [--update FILE]                   (cmd_sim.cpp)
int cmd_plot(const Args& args);        // fmpc plot DIR                                           (cmd_sim.cpp)
int cmd_experiment(const Args& args);  // fmpc experiment NAME [--runs N] [--jobs J] [--out DIR]  (cmd_sim.cpp)
int cmd_experiment_swap(const Args& args);  // fmpc experiment swap [--agents 8,16,...] [--shape ...] ... (cmd_swap.cpp)
int cmd_bench_swarm(const Args& args); // fmpc bench swarm --agents 10,100,1000 [--json FILE]     (cmd_sim.cpp)
int cmd_bench_qp(const Args& args);    // fmpc bench qp FILE [--reps R] [--json OUT]              (cmd_bench_qp.cpp)
int cmd_bench_step(const Args& args);  // fmpc bench step [--json FILE]                           (cmd_bench_step.cpp)
int cmd_agent(const Args& args);       // fmpc agent SCENARIO --id I                              (cmd_net.cpp)
int cmd_world(const Args& args);       // fmpc world SCENARIO                                     (cmd_net.cpp)
int cmd_launch(const Args& args);      // fmpc launch SCENARIO [--out DIR] [--mode ...] [faults]  (cmd_net.cpp)
int cmd_bench_dds(const Args& args);   // fmpc bench dds [--agents 16] [--seconds 60] [--secure DIR] (cmd_net.cpp)
int cmd_keys(const Args& args);        // fmpc keys init DIR | keys add DIR --agents N            (cmd_net.cpp)
int cmd_command(const Args& args);     // fmpc command --goal x,y,z | --waypoints F | --formation F (cmd_net.cpp)
int cmd_view(const Args& args);        // fmpc view DIR [--out FILE] [--plans auto|all|none]      (cmd_view.cpp)
//! Writes the replay page of run folder `dir` to `out` and says so (fmpc view, fmpc run --view).
int write_view(const std::string& dir, const std::string& out, const std::string& plans);

}  // namespace fmpc::app
