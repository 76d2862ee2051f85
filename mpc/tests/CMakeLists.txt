fmpc_add_gtest(test_mpc_terms SOURCES test_terms.cpp LIBS fmpc::mpc)
fmpc_add_gtest(test_mpc_controller SOURCES test_controller.cpp LIBS fmpc::mpc)
fmpc_add_gtest(test_mpc_closed_loop SOURCES test_closed_loop.cpp LIBS fmpc::mpc)
fmpc_add_gtest(test_mpc_allocations SOURCES test_allocations.cpp LIBS fmpc::mpc)
