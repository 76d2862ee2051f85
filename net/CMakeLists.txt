# net: the deployment over Cyclone DDS (issue 6). Uses mpc (the message type and the controller)
# and sim (scenarios, plants, metrics); used by apps. Built only with FMPC_WITH_DDS.
if(NOT FMPC_WITH_DDS)
  return()
endif()
enable_language(C)  # the IDL compiler generates C
find_package(CycloneDDS REQUIRED)

idlc_generate(TARGET fmpc_net_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/idl/fmpc_msgs.idl)

# The generated C, compiled apart from our C++ warning flags.
add_library(fmpc_net_msgs STATIC)
target_link_libraries(fmpc_net_msgs PRIVATE fmpc_net_idl)
target_link_libraries(fmpc_net_msgs PUBLIC CycloneDDS::ddsc)
target_include_directories(fmpc_net_msgs PUBLIC ${CMAKE_CURRENT_BINARY_DIR})

add_library(fmpc_net src/config.cpp src/dds.cpp src/convert.cpp src/validate.cpp src/stats.cpp src/process.cpp
                     src/security.cpp)
add_library(fmpc::net ALIAS fmpc_net)
target_include_directories(fmpc_net PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(fmpc_net PUBLIC fmpc::mpc fmpc_net_msgs CycloneDDS::ddsc PRIVATE fmpc_warnings)

# DDS Security: Cyclone's builtin plugins. Debian's libddsc0debian keeps them in a directory of
# their own (libddsc0debian/), outside the dynamic linker's path, so their full path goes into
# the configuration (security.cpp). Not found: the plain names, for a Cyclone installed elsewhere.
find_library(FMPC_DDS_SECURITY_AUTH NAMES dds_security_auth PATH_SUFFIXES libddsc0debian)
if(FMPC_DDS_SECURITY_AUTH)
  get_filename_component(fmpc_dds_security_libdir "${FMPC_DDS_SECURITY_AUTH}" DIRECTORY)
  set_source_files_properties(src/security.cpp PROPERTIES COMPILE_DEFINITIONS "FMPC_DDS_SECURITY_LIBDIR=\"${fmpc_dds_security_libdir}\"")
  message(STATUS "DDS Security plugins: ${fmpc_dds_security_libdir}")
else()
  message(STATUS "DDS Security plugins: not found next to libddsc; Cyclone will search its library path")
endif()

# The processes (agent, world, launch) need the simulator's scenarios, plants and metrics.
if(TARGET fmpc_sim)
  find_package(nlohmann_json 3 REQUIRED)
  target_sources(fmpc_net PRIVATE src/signals.cpp src/runtime_common.cpp src/mission_command.cpp src/agent.cpp src/world.cpp src/launch.cpp)
  target_link_libraries(fmpc_net PUBLIC fmpc::sim nlohmann_json::nlohmann_json)
  target_compile_definitions(fmpc_net PUBLIC FMPC_NET_RUNTIME=1)
endif()

if(FMPC_BUILD_TESTS)
  add_subdirectory(tests)
endif()
