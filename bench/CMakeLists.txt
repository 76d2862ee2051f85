# Benchmark programs (Google Benchmark), one executable per source, names containing "bench".
if(FMPC_BUILD_BENCHMARKS)
  file(GLOB FMPC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
  foreach(src ${FMPC_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE fmpc::mpc benchmark::benchmark fmpc_warnings)
  endforeach()
endif()
