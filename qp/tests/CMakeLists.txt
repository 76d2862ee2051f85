fmpc_add_gtest(fmpc_qp_tests SOURCES test_solver.cpp test_cholesky.cpp test_kkt.cpp LIBS fmpc::qp LABELS qp)
fmpc_add_gtest(fmpc_qp_noalloc_tests SOURCES test_no_alloc.cpp LIBS fmpc::qp fmpc::heap_count LABELS qp)
fmpc_add_gtest(fmpc_qp_io_tests SOURCES test_qp_io.cpp LIBS fmpc::qp_io LABELS qp)
# The `fmpc bench qp` command, run as a program (the fmpc target is defined later, in apps/).
fmpc_add_gtest(fmpc_qp_bench_cli_tests SOURCES test_bench_qp_cli.cpp LIBS fmpc::qp_io nlohmann_json::nlohmann_json
               LABELS qp)
target_compile_definitions(fmpc_qp_bench_cli_tests PRIVATE FMPC_EXE="$<TARGET_FILE:fmpc>")
add_dependencies(fmpc_qp_bench_cli_tests fmpc)
fmpc_add_gtest(fmpc_qp_hard_tests SOURCES test_hard.cpp LIBS fmpc::qp LABELS qp)
