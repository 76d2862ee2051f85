#pragma once
// Heap allocations of the whole test executable, for the "nothing allocates in steady state"
// tests of every component (STYLE.md 1; issue 4 section 4).
//
// Linking fmpc::heap_count interposes the C allocator (malloc, calloc, realloc, aligned_alloc,
// posix_memalign, memalign, valloc, pvalloc) in the executable, so every heap allocation is
// seen, whoever asks and from whichever thread: C++ operator new (libstdc++ implements it with
// malloc), Eigen's dynamic matrices (Eigen calls std::malloc directly, which a replaced operator
// new would miss), MuJoCo, the standard library. Counting is always on; take differences around
// the code under test.

namespace fmpc::testing {

/// Number of heap allocations made since the program started, by any thread.
long heap_allocations();

/// Called on every allocation, on the allocating thread, with the address of the code that asked
/// (the caller of malloc): for tests that attribute allocations by thread or by library
/// (net/tests/alloc_hooks.c). nullptr (the default) for none. The observer must not allocate.
using HeapObserver = void (*)(const void* caller);
void set_heap_observer(HeapObserver observer);

/// False where the allocator cannot be interposed (AddressSanitizer builds, which bring their
/// own): tests then skip instead of passing vacuously. (A thread or memory sanitizer preset
/// would need the same exclusion; none exists.)
bool heap_allocations_counted();

}  // namespace fmpc::testing
