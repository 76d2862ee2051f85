# view/ tests. The encoder, the run-folder reader and the page's assembly (gtest), then the page
# itself in Debian's Chromium (viewer/tests, node's test runner with playwright-core) on run
# folders a fixture flies with `fmpc run --view`. Label `browser`: ctest --preset ci -L browser.
fmpc_add_gtest(fmpc_view_tests SOURCES test_view.cpp LIBS fmpc::view LABELS view)
target_include_directories(fmpc_view_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../src)
target_compile_definitions(fmpc_view_tests PRIVATE FMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(fmpc_view_tests PRIVATE nlohmann_json::nlohmann_json)

set(runs ${CMAKE_CURRENT_BINARY_DIR}/runs)
set(artefacts ${CMAKE_CURRENT_BINARY_DIR}/artefacts)
set(tests ${PROJECT_SOURCE_DIR}/viewer/tests)
set(replay_runs column)
add_test(NAME viewer_fixture_column
         COMMAND $<TARGET_FILE:fmpc> run ${PROJECT_SOURCE_DIR}/scenarios/gazebo_column.yaml --out ${runs}/column --view)
set(fixtures viewer_fixture_column)
if(TARGET fmpc_dyn)
  list(APPEND replay_runs mujoco)
  add_test(NAME viewer_fixture_mujoco
           COMMAND $<TARGET_FILE:fmpc> run ${PROJECT_SOURCE_DIR}/scenarios/gazebo_column_mujoco.yaml --out ${runs}/mujoco --view)
  list(APPEND fixtures viewer_fixture_mujoco)
endif()
if(TARGET fmpc_net)  # one DDS process per quadcopter, on loopback, in a partition of its own
  list(APPEND replay_runs launch)
  add_test(NAME viewer_fixture_launch
           COMMAND /bin/sh -c "rm -rf '${runs}/launch' && '$<TARGET_FILE:fmpc>' launch '${PROJECT_SOURCE_DIR}/scenarios/gazebo_column.yaml' --out '${runs}/launch' --partition fmpc_viewer_fixture && '$<TARGET_FILE:fmpc>' view '${runs}/launch'")
  list(APPEND fixtures viewer_fixture_launch)
endif()
# 1000 quadcopters, 80 steps (8 s of replay), two blocks swapping sides (viewer/tests/swarm_scenario.mjs).
add_test(NAME viewer_fixture_swarm
         COMMAND /bin/sh -c "'${FMPC_NODE}' '${tests}/swarm_scenario.mjs' '${runs}/swarm.yaml' 1000 8 && '$<TARGET_FILE:fmpc>' run '${runs}/swarm.yaml' --out '${runs}/swarm' --threads 2 --view")
foreach(f viewer_fixture_column viewer_fixture_mujoco viewer_fixture_launch viewer_fixture_swarm)
  if(TEST ${f})
    set_tests_properties(${f} PROPERTIES FIXTURES_SETUP ${f} LABELS "view;browser" TIMEOUT 300
                         ENVIRONMENT "FMPC_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  endif()
endforeach()

string(REPLACE ";" " " replay_runs_text "${replay_runs}")
add_test(NAME viewer_browser COMMAND ${FMPC_NODE} --test --test-reporter=spec ${tests}/replay.test.mjs)
set_tests_properties(viewer_browser PROPERTIES LABELS "view;browser" TIMEOUT 180 FIXTURES_REQUIRED "${fixtures}"
                     ENVIRONMENT "FMPC_RUNS=${runs};FMPC_ARTEFACTS=${artefacts};FMPC_REPLAY_RUNS=${replay_runs_text}")
# The frame rate is measured with nothing else of the suite running (RUN_SERIAL).
add_test(NAME viewer_fps COMMAND ${FMPC_NODE} --test --test-reporter=spec ${tests}/fps.test.mjs)
set_tests_properties(viewer_fps PROPERTIES LABELS "view;browser" TIMEOUT 180 RUN_SERIAL TRUE FIXTURES_REQUIRED viewer_fixture_swarm
                     ENVIRONMENT "FMPC_RUNS=${runs};FMPC_ARTEFACTS=${artefacts}")
