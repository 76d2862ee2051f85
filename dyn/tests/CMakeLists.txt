fmpc_add_gtest(fmpc_dyn_tests
  SOURCES test_params.cpp test_model.cpp test_controller.cpp test_swarm.cpp test_allocation.cpp test_render.cpp
  LIBS fmpc::dyn mujoco::mujoco
  LABELS dyn)
