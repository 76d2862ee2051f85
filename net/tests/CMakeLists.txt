fmpc_add_gtest(net_messages_test SOURCES test_messages.cpp LIBS fmpc::net LABELS net)

add_executable(net_echo_peer net_echo_peer.cpp)
target_link_libraries(net_echo_peer PRIVATE fmpc::net fmpc_warnings)
fmpc_add_gtest(net_dds_test SOURCES test_dds.cpp LIBS fmpc::net LABELS net)
target_compile_definitions(net_dds_test PRIVATE FMPC_NET_ECHO_PEER="$<TARGET_FILE:net_echo_peer>")
add_dependencies(net_dds_test net_echo_peer)

# An outsider participant for the security tests (plain, unpermitted or with forged permissions).
add_executable(net_probe net_probe.cpp)
target_link_libraries(net_probe PRIVATE fmpc::net fmpc_warnings)

# Several processes on loopback. Not fmpc_add_gtest: these need a CTest timeout (a backstop; each
# test also kills its process group after its own timeout).
if(TARGET fmpc_sim)
  add_executable(net_launch_test test_launch.cpp)
  target_link_libraries(net_launch_test PRIVATE fmpc::net fmpc::sim GTest::gtest GTest::gtest_main fmpc_warnings)
  target_compile_definitions(net_launch_test PRIVATE FMPC_EXECUTABLE="$<TARGET_FILE:fmpc>"
                                                   FMPC_NET_PROBE="$<TARGET_FILE:net_probe>")
  add_dependencies(net_launch_test fmpc net_probe)
  gtest_discover_tests(net_launch_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 150 LABELS net)
endif()

# More than one host: network namespaces joined by a bridge (root).
if(TARGET fmpc_sim)
  add_executable(net_hosts_test test_hosts.cpp)
  target_link_libraries(net_hosts_test PRIVATE fmpc::net fmpc::sim GTest::gtest GTest::gtest_main fmpc_warnings)
  target_compile_definitions(net_hosts_test PRIVATE FMPC_EXECUTABLE="$<TARGET_FILE:fmpc>")
  add_dependencies(net_hosts_test fmpc)
  gtest_discover_tests(net_hosts_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 150 LABELS net)
endif()

# The agent's steady-state loop allocates nothing: its own executable, where fmpc::heap_count
# interposes the malloc family, alloc_hooks.c (C, without our C++ warning flags) attributes each
# call, and operator new is replaced.
if(TARGET fmpc_sim)
  add_library(fmpc_net_alloc_hooks STATIC alloc_hooks.c)
  add_executable(net_alloc_test test_alloc.cpp)
  target_link_libraries(net_alloc_test PRIVATE fmpc_net_alloc_hooks fmpc::heap_count fmpc::net fmpc::sim GTest::gtest GTest::gtest_main
                                               fmpc_warnings ${CMAKE_DL_LIBS})
  target_compile_definitions(net_alloc_test PRIVATE FMPC_EXECUTABLE="$<TARGET_FILE:fmpc>")
  target_compile_options(net_alloc_test PRIVATE -Wno-mismatched-new-delete)  # operator new over malloc, delete over free
  add_dependencies(net_alloc_test fmpc)
  gtest_discover_tests(net_alloc_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 150 LABELS net)
endif()
