# python/: the Python package fmpc (import fmpc): pybind11 bindings of the controller (mpc/), the
# scenarios, the simulator and the experiments (sim/). Uses mpc and sim; nothing of ours uses it.
# The package is assembled in the build tree, ${CMAKE_CURRENT_BINARY_DIR}/fmpc/ (the Python files
# copied, the extension _fmpc built there), so PYTHONPATH=<build>/python imports it; the
# install component `python` puts it into a prefix's site-packages (docs/python.md).
if(NOT FMPC_WITH_PYTHON)
  return()
endif()

pybind11_add_module(fmpc_python MODULE NO_EXTRAS src/module.cpp src/common.cpp src/scenario.cpp src/controller.cpp src/run.cpp
                    src/experiment.cpp)
target_link_libraries(fmpc_python PRIVATE fmpc::sim fmpc::mpc fmpc_warnings)
target_compile_definitions(fmpc_python PRIVATE FMPC_VERSION="${PROJECT_VERSION}")
set(fmpc_package ${CMAKE_CURRENT_BINARY_DIR}/fmpc)
set_target_properties(fmpc_python PROPERTIES OUTPUT_NAME _fmpc LIBRARY_OUTPUT_DIRECTORY ${fmpc_package})

# The pure-Python files and the stubs, copied next to the extension when they change.
set(fmpc_python_files __init__.py __init__.pyi experiment.py experiment.pyi py.typed)
set(fmpc_copied)
foreach(f ${fmpc_python_files})
  add_custom_command(OUTPUT ${fmpc_package}/${f}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/fmpc/${f} ${fmpc_package}/${f}
                     DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fmpc/${f})
  list(APPEND fmpc_copied ${fmpc_package}/${f})
endforeach()
add_custom_target(fmpc_python_files ALL DEPENDS ${fmpc_copied})
add_dependencies(fmpc_python fmpc_python_files)

# cmake --install BUILD --component python --prefix PREFIX: PREFIX/lib/python3.X/site-packages/fmpc
# (a venv's prefix: docs/python.md).
set(FMPC_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages"
    CACHE STRING "Where `cmake --install --component python` puts the package fmpc, below the prefix")
install(TARGETS fmpc_python LIBRARY DESTINATION ${FMPC_PYTHON_INSTALL_DIR}/fmpc COMPONENT python EXCLUDE_FROM_ALL)
list(TRANSFORM fmpc_python_files PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/fmpc/ OUTPUT_VARIABLE fmpc_python_sources)
install(FILES ${fmpc_python_sources} DESTINATION ${FMPC_PYTHON_INSTALL_DIR}/fmpc COMPONENT python EXCLUDE_FROM_ALL)

if(FMPC_BUILD_TESTS)
  # The C allocator counted in a whole Python process (LD_PRELOAD): the no-allocation test.
  add_library(fmpc_heap_preload SHARED tests/heap_preload.cpp)
  target_link_libraries(fmpc_heap_preload PRIVATE fmpc::heap_count fmpc_warnings)
  # Debian's python3-pytest: one CTest test per file, run from the build folder (not the sources).
  file(GLOB fmpc_python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py)
  foreach(t ${fmpc_python_tests})
    get_filename_component(name ${t} NAME_WE)
    add_test(NAME python.${name} COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${t}
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(python.${name} PROPERTIES LABELS python
      ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1;FMPC_BIN=$<TARGET_FILE:fmpc>;FMPC_HEAP_PRELOAD=$<TARGET_FILE:fmpc_heap_preload>;FMPC_SOURCE_DIR=${PROJECT_SOURCE_DIR};FMPC_BUILD_DIR=${PROJECT_BINARY_DIR}")
  endforeach()
endif()
