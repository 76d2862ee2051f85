# Google Benchmark programs (speed targets live here, never in unit tests). Each program is
# built only when the components it measures exist.
if(NOT FMPC_BUILD_BENCHMARKS)
  return()
endif()

if(TARGET fmpc_dyn)
  add_executable(bench_dynamics bench_dynamics.cpp)
  target_link_libraries(bench_dynamics PRIVATE fmpc::dyn benchmark::benchmark fmpc_warnings)
endif()

if(TARGET fmpc_mpc)
  add_executable(bench_controller bench_controller.cpp)
  target_link_libraries(bench_controller PRIVATE fmpc::mpc benchmark::benchmark fmpc_warnings)
endif()
