// LD_PRELOAD=libfmpc_heap_preload.so python3 ...: every heap allocation of the Python process is
// counted (testing/heap_count.hpp interposes the C allocator); ctypes reads the count.
#include <fmpc/testing/heap_count.hpp>

extern "C" __attribute__((visibility("default"))) long fmpc_heap_allocations() { return fmpc::testing::heap_allocations(); }
