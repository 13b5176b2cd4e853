// Huge-page friendly allocation for large state arrays (see types.hpp).
#include <cstdlib>
#include <new>

#include "hannibal/behavior/types.hpp"

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace hannibal::behavior::detail {

namespace {
constexpr std::size_t kHuge = std::size_t{2} << 20;
}

void* big_allocate(std::size_t bytes) {
  if (bytes == 0) bytes = 1;
  if (bytes < kHuge) {
    if (void* p = std::malloc(bytes)) return p;
    throw std::bad_alloc();
  }
  const std::size_t rounded = (bytes + kHuge - 1) / kHuge * kHuge;
  void* p = std::aligned_alloc(kHuge, rounded);
  if (p == nullptr) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  (void)madvise(p, rounded, MADV_HUGEPAGE);  // advisory: failure only costs speed
#endif
  return p;
}

void big_deallocate(void* p, std::size_t /*bytes*/) noexcept {
  std::free(p);
}

}  // namespace hannibal::behavior::detail
