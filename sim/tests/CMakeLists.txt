fmpc_add_gtest(fmpc_sim_tests SOURCES test_scenario.cpp test_metrics.cpp test_simulator.cpp test_network.cpp test_mission.cpp LIBS fmpc::sim yaml-cpp LABELS sim)
target_compile_definitions(fmpc_sim_tests PRIVATE FMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The fmpc binary end to end (exit codes, messages, outputs, plots): sim/tests/test_cli.py.
add_test(NAME fmpc_cli COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.py $<TARGET_FILE:fmpc> ${PROJECT_SOURCE_DIR})
set_tests_properties(fmpc_cli PROPERTIES LABELS sim TIMEOUT 300)
# Its own executable: fmpc::heap_count interposes the allocator to count allocations.
fmpc_add_gtest(fmpc_sim_alloc_tests SOURCES test_alloc.cpp LIBS fmpc::sim fmpc::heap_count LABELS sim)
# The rigid-body plant (dyn/, MuJoCo) behind the simulator: sim/tests/test_mujoco_plant.cpp.
if(TARGET fmpc_dyn)
  fmpc_add_gtest(fmpc_rigid_body_tests SOURCES test_mujoco_plant.cpp LIBS fmpc::sim LABELS dyn)
  target_compile_definitions(fmpc_rigid_body_tests PRIVATE FMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
