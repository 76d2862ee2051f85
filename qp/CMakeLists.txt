# fmpc::qp: the dense QP solver (Eigen only). fmpc::qp_io: the JSON-lines QP exchange format.
add_library(fmpc_qp src/solver.cpp src/dual.cpp src/working_set.cpp src/kkt.cpp src/cholesky.cpp)
add_library(fmpc::qp ALIAS fmpc_qp)
# The dense kernels' clones (plain and AVX2) must round alike: no fused multiply-add in either.
set_source_files_properties(src/cholesky.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
target_include_directories(fmpc_qp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(fmpc_qp PUBLIC Eigen3::Eigen PRIVATE fmpc_warnings)

find_package(nlohmann_json 3 REQUIRED)
add_library(fmpc_qp_io src/qp_io.cpp)
add_library(fmpc::qp_io ALIAS fmpc_qp_io)
target_link_libraries(fmpc_qp_io PUBLIC fmpc::qp PRIVATE nlohmann_json::nlohmann_json fmpc_warnings)

if(FMPC_BUILD_TESTS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/CMakeLists.txt)
  add_subdirectory(tests)
endif()
