// Replaces the global operator new/delete with a counting one, to prove that a loop does not
// allocate: include this header in exactly ONE translation unit of a test executable (it
// defines the replacement functions) and compare allocation_count() before and after.
// Thread safety: the counter is atomic.
#pragma once

#include <cstdlib>
#include <new>

#include "allocation_counter.hpp"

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
