# Benchmark programs (Google Benchmark), one executable per source; names contain "bench".
# Run them from build/<preset>/bench/, for example ./fmpc_bench_qp --benchmark_repetitions=5
if(NOT FMPC_BUILD_BENCHMARKS)
  return()
endif()

add_executable(fmpc_bench_qp bench_qp.cpp)
target_link_libraries(fmpc_bench_qp PRIVATE fmpc::qp benchmark::benchmark fmpc_warnings)
