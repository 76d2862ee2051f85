add_library(fmpc_mpc src/fields.cpp src/settings.cpp src/obstacle.cpp src/terms.cpp src/polygon.cpp 
            src/controller/model.cpp src/controller/step.cpp src/controller/neighbours.cpp src/controller/rows.cpp
            src/controller/step_rows.cpp src/controller/separation.cpp src/controller/obstacle.cpp
            src/controller/workspace.cpp src/controller/connectivity.cpp src/controller/averaged.cpp
            src/controller/rate.cpp src/controller/soft.cpp src/controller/solve.cpp src/controller/certificates.cpp
            src/controller/memory.cpp src/controller/cells.cpp src/workload.cpp)
add_library(fmpc::mpc ALIAS fmpc_mpc)
target_include_directories(fmpc_mpc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(fmpc_mpc PUBLIC fmpc::qp Eigen3::Eigen PRIVATE fmpc_warnings)
if(FMPC_BUILD_TESTS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/CMakeLists.txt)
  add_subdirectory(tests)
endif()
