// Heap-allocation counter for "allocates nothing" tests. Include it in exactly one translation
// unit of a test executable: it interposes malloc/calloc/realloc/aligned_alloc/posix_memalign
// (forwarding to glibc's __libc_* entry points), so every allocation of the process, including
// Eigen's and operator new's, is counted while an AllocationScope is alive.
// Under AddressSanitizer/ThreadSanitizer (which interpose malloc themselves) counting is off and
// kAllocCounterAvailable is false; tests then skip the allocation assertion.
#pragma once

#include <stdlib.h>  // NOLINT(modernize-deprecated-headers): glibc's own declarations come first

#include <atomic>
#include <cstddef>

#if defined(__x86_64__) || defined(__i386__)
#include <mm_malloc.h>  // clang's redeclaration of posix_memalign, before our definition
#endif

#include "sanitizer_detect.hpp"

#if PROXGUARD_TEST_MALLOC_INTERPOSED
#define PROXGUARD_ALLOC_COUNTER 0
#else
#define PROXGUARD_ALLOC_COUNTER 1
#endif

namespace proxguard::test {

inline std::atomic<bool> g_alloc_counting{false};
inline std::atomic<long> g_alloc_count{0};
inline constexpr bool kAllocCounterAvailable = PROXGUARD_ALLOC_COUNTER != 0;

/// Counts the allocations made while it is alive.
class AllocationScope {
 public:
  AllocationScope() {
    g_alloc_count = 0;
    g_alloc_counting = true;
  }
  ~AllocationScope() { g_alloc_counting = false; }
  AllocationScope(const AllocationScope&) = delete;
  AllocationScope& operator=(const AllocationScope&) = delete;
  [[nodiscard]] long count() const { return g_alloc_count.load(); }
};

}  // namespace proxguard::test

#if PROXGUARD_ALLOC_COUNTER
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);

void* malloc(std::size_t size) noexcept {
  if (proxguard::test::g_alloc_counting.load(std::memory_order_relaxed)) ++proxguard::test::g_alloc_count;
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) noexcept {
  if (proxguard::test::g_alloc_counting.load(std::memory_order_relaxed)) ++proxguard::test::g_alloc_count;
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  if (proxguard::test::g_alloc_counting.load(std::memory_order_relaxed)) ++proxguard::test::g_alloc_count;
  return __libc_realloc(p, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  if (proxguard::test::g_alloc_counting.load(std::memory_order_relaxed)) ++proxguard::test::g_alloc_count;
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  if (proxguard::test::g_alloc_counting.load(std::memory_order_relaxed)) ++proxguard::test::g_alloc_count;
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}
#endif
