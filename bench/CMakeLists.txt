# Google Benchmark programs (speed targets live here, never in unit tests). Each program is
# built only when the components it measures exist. Names contain "bench".
# Run them from build/<preset>/bench/, for example ./fmpc_bench_qp --benchmark_repetitions=5
if(NOT FMPC_BUILD_BENCHMARKS)
  return()
endif()

add_executable(fmpc_bench_qp bench_qp.cpp)
target_link_libraries(fmpc_bench_qp PRIVATE fmpc::qp benchmark::benchmark fmpc_warnings)

if(TARGET fmpc_dyn)
  add_executable(fmpc_bench_dynamics bench_dynamics.cpp)
  target_link_libraries(fmpc_bench_dynamics PRIVATE fmpc::dyn benchmark::benchmark fmpc_warnings)
  if(TARGET fmpc_sim)  # the rigid-body swarm with its MPC controllers (real-time capacity)
    target_link_libraries(fmpc_bench_dynamics PRIVATE fmpc::sim)
    target_compile_definitions(fmpc_bench_dynamics PRIVATE FMPC_BENCH_WITH_SIM=1)
  endif()
endif()

if(TARGET fmpc_mpc)
  add_executable(bench_controller bench_controller.cpp)
  target_link_libraries(bench_controller PRIVATE fmpc::mpc benchmark::benchmark fmpc_warnings)
endif()
