// The C allocator interposed for heap_count.hpp: definitions in the executable take precedence
// over glibc's for every shared library (libstdc++, MuJoCo, ...). Each call is counted and
// forwarded to glibc's own entry points (__libc_*), so nothing else changes; free is not
// touched (glibc's free releases what __libc_malloc returned).
#include <fmpc/testing/heap_count.hpp>

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>

namespace {
std::atomic<long> g_count{0};
std::atomic<fmpc::testing::HeapObserver> g_observer{nullptr};
void note(const void* caller) {
  g_count.fetch_add(1, std::memory_order_relaxed);
  if (const auto observer = g_observer.load(std::memory_order_relaxed)) observer(caller);
}
}  // namespace

namespace fmpc::testing {
long heap_allocations() { return g_count.load(std::memory_order_relaxed); }
void set_heap_observer(HeapObserver observer) { g_observer.store(observer, std::memory_order_relaxed); }
#if defined(__SANITIZE_ADDRESS__)
bool heap_allocations_counted() { return false; }
#else
bool heap_allocations_counted() { return true; }
#endif
}  // namespace fmpc::testing

#if !defined(__SANITIZE_ADDRESS__)
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* __libc_valloc(std::size_t);
void* __libc_pvalloc(std::size_t);

void* malloc(std::size_t n) noexcept {
  note(__builtin_return_address(0));
  return __libc_malloc(n);
}
void* calloc(std::size_t count, std::size_t n) noexcept {
  note(__builtin_return_address(0));
  return __libc_calloc(count, n);
}
void* realloc(void* p, std::size_t n) noexcept {
  note(__builtin_return_address(0));
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) noexcept {
  note(__builtin_return_address(0));
  return __libc_memalign(alignment, n);
}
void* memalign(std::size_t alignment, std::size_t n) noexcept {
  note(__builtin_return_address(0));
  return __libc_memalign(alignment, n);
}
void* valloc(std::size_t n) noexcept {
  note(__builtin_return_address(0));
  return __libc_valloc(n);
}
void* pvalloc(std::size_t n) noexcept {
  note(__builtin_return_address(0));
  return __libc_pvalloc(n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) noexcept {
  note(__builtin_return_address(0));
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return EINVAL;
  void* p = __libc_memalign(alignment, n);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}  // extern "C"
#endif
