fmpc_add_gtest(fmpc_qp_tests SOURCES test_solver.cpp LIBS fmpc::qp LABELS qp)
fmpc_add_gtest(fmpc_qp_noalloc_tests SOURCES test_no_alloc.cpp LIBS fmpc::qp LABELS qp)
