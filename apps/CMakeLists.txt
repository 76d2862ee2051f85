# The fmpc executable. Each cmd_*.cpp implements the subcommands of one component.
find_package(nlohmann_json 3 REQUIRED)
add_executable(fmpc main.cpp cmd_sim.cpp cmd_swap.cpp cmd_bench_qp.cpp cmd_bench_step.cpp cmd_net.cpp cmd_view.cpp)
target_link_libraries(fmpc PRIVATE fmpc::mpc fmpc::qp_io nlohmann_json::nlohmann_json fmpc_warnings)
# Components add their libraries here as they land:
foreach(lib fmpc_sim fmpc_net fmpc_dyn fmpc_view)
  if(TARGET ${lib})
    target_link_libraries(fmpc PRIVATE ${lib})
  endif()
endforeach()
