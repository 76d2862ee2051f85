fmpc_add_gtest(fmpc_dyn_tests
  SOURCES test_params.cpp test_model.cpp test_controller.cpp test_swarm.cpp test_allocation.cpp test_render.cpp
  LIBS fmpc::dyn mujoco::mujoco fmpc::heap_count
  LABELS dyn)
# `fmpc run --render` end to end (a 1 s run; skips when no EGL context can be made).
# The fmpc target is defined later (apps/); the generator expression resolves at generation.
add_test(NAME fmpc_render_cli COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_render_cli.py $<TARGET_FILE:fmpc>)
set_tests_properties(fmpc_render_cli PROPERTIES LABELS dyn TIMEOUT 300 SKIP_REGULAR_EXPRESSION "skipped '")
