fmpc_add_gtest(net_messages_test SOURCES test_messages.cpp LIBS fmpc::net)

add_executable(net_echo_peer net_echo_peer.cpp)
target_link_libraries(net_echo_peer PRIVATE fmpc::net fmpc_warnings)
fmpc_add_gtest(net_dds_test SOURCES test_dds.cpp LIBS fmpc::net)
target_compile_definitions(net_dds_test PRIVATE FMPC_NET_ECHO_PEER="$<TARGET_FILE:net_echo_peer>")
add_dependencies(net_dds_test net_echo_peer)
