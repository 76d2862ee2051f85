/* Heap allocation counters for net_alloc_test (test_alloc.cpp). The malloc family is interposed
 * by fmpc::heap_count (testing/: a definition in the executable wins over glibc's for every shared
 * library, libddsc included), which hands each call's caller to fmpc_alloc_note. Each call is
 * classified by the thread (the agent's control loop, flagged by the test, or any other
 * thread, Cyclone's receive and event threads among them) and by its caller's code: Cyclone
 * (libddsc), our executable (our code, Eigen and the other inlined templates) or anything else
 * (libc, libstdc++). C++ operator new is counted apart (test_alloc.cpp; Cyclone is C). */
#define _GNU_SOURCE
#include "alloc_hooks.h"

#include <errno.h>
#include <link.h>
#include <stddef.h>
#include <string.h>

extern void* __libc_malloc(size_t);
extern void* __libc_memalign(size_t, size_t);

static __thread int g_loop_thread;
static volatile int g_window;
static long g_counts[2][3];
static struct {
  unsigned long lo, hi;
} g_ddsc[8], g_exe[8];
static int g_n_ddsc, g_n_exe;
static unsigned long g_exe_base;
static unsigned long g_culprits[16];
static int g_n_culprits;

static int in_ranges(unsigned long a, const void* ranges, int n) {
  const struct {
    unsigned long lo, hi;
  }* r = ranges;
  for (int i = 0; i < n; ++i)
    if (a >= r[i].lo && a < r[i].hi) return 1;
  return 0;
}

void fmpc_alloc_note(const void* caller) {
  if (!g_window && !g_loop_thread) return;
  const unsigned long a = (unsigned long)caller;
  const int who = in_ranges(a, g_ddsc, g_n_ddsc) ? FMPC_ALLOC_CYCLONE : in_ranges(a, g_exe, g_n_exe) ? FMPC_ALLOC_OURS : FMPC_ALLOC_OTHER;
  const int thread = g_loop_thread ? FMPC_ALLOC_LOOP_THREAD : FMPC_ALLOC_OTHER_THREADS;
  if (thread == FMPC_ALLOC_OTHER_THREADS && !g_window) return;
  __atomic_fetch_add(&g_counts[thread][who], 1, __ATOMIC_RELAXED);
  if (thread == FMPC_ALLOC_LOOP_THREAD && who == FMPC_ALLOC_OURS) {
    const int n = __atomic_fetch_add(&g_n_culprits, 1, __ATOMIC_RELAXED);
    if (n < 16) g_culprits[n] = a - g_exe_base;
  }
}

void* fmpc_alloc_raw(size_t n) { return __libc_malloc(n); }
void* fmpc_alloc_raw_aligned(size_t a, size_t n) { return __libc_memalign(a, n); }

static int collect(struct dl_phdr_info* info, size_t size, void* data) {
  (void)size;
  (void)data;
  const char* name = info->dlpi_name;
  const int exe = name == NULL || name[0] == '\0';
  const int ddsc = name != NULL && strstr(name, "libddsc") != NULL;
  if (!exe && !ddsc) return 0;
  for (int i = 0; i < info->dlpi_phnum; ++i) {
    const ElfW(Phdr)* ph = &info->dlpi_phdr[i];
    if (ph->p_type != PT_LOAD || !(ph->p_flags & PF_X)) continue;
    const unsigned long lo = info->dlpi_addr + ph->p_vaddr, hi = lo + ph->p_memsz;
    if (exe) g_exe_base = info->dlpi_addr;
    if (exe && g_n_exe < 8) {
      g_exe[g_n_exe].lo = lo;
      g_exe[g_n_exe++].hi = hi;
    } else if (ddsc && g_n_ddsc < 8) {
      g_ddsc[g_n_ddsc].lo = lo;
      g_ddsc[g_n_ddsc++].hi = hi;
    }
  }
  return 0;
}

int fmpc_alloc_init(void) {
  g_n_ddsc = g_n_exe = 0;
  dl_iterate_phdr(collect, NULL);
  return g_n_ddsc > 0 && g_n_exe > 0;
}

void fmpc_alloc_loop_thread(int on) { g_loop_thread = on; }
void fmpc_alloc_window(int on) { g_window = on; }
long fmpc_alloc_count(int thread, int who) { return __atomic_load_n(&g_counts[thread][who], __ATOMIC_RELAXED); }
int fmpc_alloc_in_loop_thread(void) { return g_loop_thread; }

int fmpc_alloc_culprits(unsigned long* out, int max) {
  int n = __atomic_load_n(&g_n_culprits, __ATOMIC_RELAXED);
  if (n > 16) n = 16;
  if (n > max) n = max;
  for (int i = 0; i < n; ++i) out[i] = g_culprits[i];
  return n;
}
