# dyn: MuJoCo rigid-body quadcopters and their low-level controller. Uses Eigen and MuJoCo only
# (not mpc/ nor sim/: sim uses dyn). Built when FMPC_WITH_MUJOCO is on.
if(NOT FMPC_WITH_MUJOCO)
  return()
endif()
find_package(mujoco REQUIRED)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)

add_library(fmpc_dyn src/params.cpp src/mujoco_error.cpp src/model.cpp src/low_level_controller.cpp
                     src/rigid_body_swarm.cpp src/renderer.cpp)
add_library(fmpc::dyn ALIAS fmpc_dyn)
target_include_directories(fmpc_dyn PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(fmpc_dyn PUBLIC Eigen3::Eigen PRIVATE mujoco::mujoco OpenGL::EGL OpenGL::OpenGL fmpc_warnings)

if(FMPC_BUILD_TESTS)
  add_subdirectory(tests)
endif()
