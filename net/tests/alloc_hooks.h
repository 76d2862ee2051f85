/* Heap allocation counters of net_alloc_test (alloc_hooks.c). */
#pragma once

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

enum { FMPC_ALLOC_LOOP_THREAD = 0, FMPC_ALLOC_OTHER_THREADS = 1 };
enum { FMPC_ALLOC_OURS = 0, FMPC_ALLOC_CYCLONE = 1, FMPC_ALLOC_OTHER = 2 };

/* One allocation, asked for by the code at `caller` (fmpc::testing::set_heap_observer). */
void fmpc_alloc_note(const void* caller);
/* Finds the code ranges of the executable and of libddsc; returns 0 if either is missing. */
int fmpc_alloc_init(void);
/* Flags the calling thread as the control loop's (counted while flagged). */
void fmpc_alloc_loop_thread(int on);
int fmpc_alloc_in_loop_thread(void);
/* While on, allocations of every other thread are counted too. */
void fmpc_alloc_window(int on);
/* malloc-family calls so far, by thread (FMPC_ALLOC_*_THREAD*) and caller (FMPC_ALLOC_OURS...). */
long fmpc_alloc_count(int thread, int who);
/* Offsets in the executable (for addr2line -f -i -e) of the first callers counted as ours in
 * the loop thread; returns how many. */
int fmpc_alloc_culprits(unsigned long* out, int max);
/* glibc's allocator, not counted (for the replacement operator new). */
void* fmpc_alloc_raw(size_t n);
void* fmpc_alloc_raw_aligned(size_t alignment, size_t n);

#ifdef __cplusplus
}
#endif
