# formation-mpc: distributed model-predictive formation control of quadcopter swarms.
# Components, dependencies pointing one way (a <- b: b uses a):
#   qp (dense QP solver) <- mpc (controller of one quadcopter) <- sim (scenarios, simulator,
#   metrics) <- net (one process per quadcopter over Cyclone DDS) <- apps (the fmpc command)
#   sim <- view (the browser replay of a run folder) <- apps
#   dyn (MuJoCo rigid bodies; Eigen and MuJoCo only, a leaf) <- sim, when FMPC_WITH_MUJOCO
#   bench (Google Benchmark programs) uses qp, mpc, dyn and sim
#   python (the Python module fmpc, pybind11) uses mpc and sim; nothing of ours uses it
# qp_io (qp/: the JSON-lines QP format) is used by sim and apps. testing/ holds support for the
# tests of every component (heap allocation counting).
cmake_minimum_required(VERSION 3.25)
project(formation_mpc VERSION 0.1.0 LANGUAGES CXX)

option(FMPC_BUILD_TESTS "Build the test suite" ON)
option(FMPC_BUILD_BENCHMARKS "Build the benchmark programs" ON)
option(FMPC_WARNINGS_AS_ERRORS "Treat compiler warnings as errors (on in CI)" OFF)
option(FMPC_WITH_DDS "Build the Cyclone DDS runtime (net/)" ON)
option(FMPC_WITH_MUJOCO "Build the MuJoCo rigid-body vehicles (dyn/)" ON)
option(FMPC_WITH_VIEWER "Build the browser replay (view/, fmpc view; needs node and viewer/node_modules)" ON)
option(FMPC_WITH_PYTHON "Build the Python module fmpc (python/; on where pybind11 and python3-dev are found)" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# The Python module (python/) is built for /usr/bin/python3 (Debian's pybind11-dev and python3-dev)
# and links the static libraries of mpc/ and sim/ into one shared object: they are compiled as
# position-independent code, without semantic interposition (so -fPIC changes no inlining).
if(FMPC_WITH_PYTHON)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  if(Python3_FOUND)
    find_package(pybind11 CONFIG)
  endif()
  if(NOT Python3_FOUND OR NOT pybind11_FOUND)
    message(STATUS "FMPC_WITH_PYTHON: pybind11 or the Python headers not found, the Python module is not built")
    set(FMPC_WITH_PYTHON OFF)
  else()
    set(CMAKE_POSITION_INDEPENDENT_CODE ON)
    add_compile_options(-fno-semantic-interposition)
  endif()
endif()

# Warnings for every target of this project, through one interface target.
add_library(fmpc_warnings INTERFACE)
target_compile_options(fmpc_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                               -Wold-style-cast -Wcast-align -Wnull-dereference)
if(FMPC_WARNINGS_AS_ERRORS)
  target_compile_options(fmpc_warnings INTERFACE -Werror)
endif()

if(FMPC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(FMPC_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# fmpc_add_gtest(NAME source... LIBS lib...): one gtest executable, its tests discovered by CTest.
function(fmpc_add_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main fmpc_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

# Components in dependency order; a folder that does not exist yet is skipped.
foreach(component testing qp mpc dyn sim net view apps bench python)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
