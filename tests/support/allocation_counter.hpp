// The counter of tests/support/counting_new.hpp, for further translation units of the same
// test executable (the replacement operator new is defined once, by the one unit that includes
// counting_new.hpp; every unit may read the count through this header).
// Thread safety: the counter is atomic.
#pragma once

#include <atomic>

namespace test_support {
inline std::atomic<long> g_allocations{0};
/// operator new calls since the program started.
inline long allocation_count() {
  return g_allocations.load();
}
}  // namespace test_support
