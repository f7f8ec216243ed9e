// Replaces the global operator new/delete with a counting one, to prove that a loop does not
// allocate: include this header in exactly ONE translation unit of a test executable (it
// defines the replacement functions) and compare allocation_count() before and after.
// Thread safety: the counter is atomic.
#pragma once

#include <atomic>
#include <cstdlib>
#include <new>

namespace test_support {
inline std::atomic<long> g_allocations{0};
/// operator new calls since the program started.
inline long allocation_count() {
  return g_allocations.load();
}
}  // namespace test_support

// GCC 12 flags free() of memory from the replaced operator new when it inlines both
// (-Wmismatched-new-delete); here malloc/free are the matching pair by construction.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  test_support::g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
#pragma GCC diagnostic pop
