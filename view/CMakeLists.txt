# view: the browser replay of a run folder (fmpc view). Uses sim (scenarios, predicted.f32);
# used by apps. The page's script is viewer/ (three.js and our modules), bundled by esbuild from
# viewer/node_modules at build time (scripts/setup.sh runs `npm ci` there) and embedded in the
# library with the HTML template, so `fmpc view` needs neither node nor the source tree.
if(NOT FMPC_WITH_VIEWER)
  return()
endif()
set(viewer_dir ${PROJECT_SOURCE_DIR}/viewer)
find_program(FMPC_NODE node)
if(NOT FMPC_NODE)
  message(FATAL_ERROR "view: node not found (bash scripts/setup.sh installs it), or configure with -DFMPC_WITH_VIEWER=OFF")
endif()
if(NOT EXISTS ${viewer_dir}/node_modules/esbuild/package.json OR NOT EXISTS ${viewer_dir}/node_modules/three/package.json)
  message(FATAL_ERROR "view: ${viewer_dir}/node_modules is missing: run bash scripts/setup.sh (npm ci in viewer/)")
endif()

file(GLOB viewer_sources CONFIGURE_DEPENDS ${viewer_dir}/src/*.js)
set(bundle ${CMAKE_CURRENT_BINARY_DIR}/replay.js)
add_custom_command(
  OUTPUT ${bundle}
  COMMAND ${FMPC_NODE} ${viewer_dir}/build.mjs ${bundle}
  DEPENDS ${viewer_dir}/build.mjs ${viewer_sources} ${viewer_dir}/package-lock.json
  WORKING_DIRECTORY ${viewer_dir}
  COMMENT "Bundling the replay page's script (esbuild: viewer/src + three.js)"
  VERBATIM)
add_custom_target(fmpc_view_bundle DEPENDS ${bundle})

find_package(nlohmann_json 3 REQUIRED)
add_library(fmpc_view src/run_folder.cpp src/encode.cpp src/replay.cpp src/assets.cpp)
add_library(fmpc::view ALIAS fmpc_view)
add_dependencies(fmpc_view fmpc_view_bundle)
target_include_directories(fmpc_view PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(fmpc_view PUBLIC fmpc::sim PRIVATE nlohmann_json::nlohmann_json fmpc_warnings)
target_compile_definitions(fmpc_view PUBLIC FMPC_HAVE_VIEWER=1)
set_source_files_properties(src/assets.cpp PROPERTIES
  COMPILE_DEFINITIONS "FMPC_VIEW_TEMPLATE=\"${viewer_dir}/src/replay.html\";FMPC_VIEW_SCRIPT=\"${bundle}\""
  OBJECT_DEPENDS "${viewer_dir}/src/replay.html;${bundle}")

if(FMPC_BUILD_TESTS)
  add_subdirectory(tests)
endif()
