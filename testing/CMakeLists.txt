# Support shared by the components' tests; never linked into a library or into fmpc.
if(FMPC_BUILD_TESTS)
  # heap_allocations(): the malloc family is interposed in the test executable that links this.
  add_library(fmpc_heap_count STATIC src/heap_count.cpp)
  target_include_directories(fmpc_heap_count PUBLIC include)
  target_link_libraries(fmpc_heap_count PRIVATE fmpc_warnings)
  add_library(fmpc::heap_count ALIAS fmpc_heap_count)
endif()
