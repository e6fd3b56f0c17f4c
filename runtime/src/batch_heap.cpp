#include "ikg/runtime/batch_heap.h"

#include <array>
#include <atomic>
#include <cstdint>
#include <cstdlib>

#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define IKG_SANITIZER_MALLOC 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define IKG_SANITIZER_MALLOC 1
#endif

#if defined(__linux__) && defined(__GLIBC__) && !defined(IKG_SANITIZER_MALLOC)
#define IKG_BATCH_HEAP 1
#include <malloc.h>
#include <sys/mman.h>
#endif

namespace ikg {

#if defined(IKG_BATCH_HEAP)

namespace {

// glibc's largest M_MMAP_THRESHOLD on 64-bit: a reserve must stay below it to come from an arena.
constexpr std::size_t mmap_threshold = std::size_t{32} << 20;
constexpr std::uintptr_t huge_page = std::uintptr_t{2} << 20;

std::atomic<bool> configured{false};

// The blocks that align each reserve to a huge page. They are never touched and never freed;
// holding them here keeps them reachable for leak checkers.
std::array<std::atomic<void*>, 256> spacers{};
std::atomic<std::size_t> spacer_count{0};

bool keep_spacer(void* p) {
  const std::size_t slot = spacer_count.fetch_add(1);
  if (slot >= spacers.size()) return false;
  spacers[slot].store(p);
  return true;
}

}  // namespace

void configure_batch_heap() {
  if (configured.exchange(true)) return;
  mallopt(M_MMAP_THRESHOLD, static_cast<int>(mmap_threshold));
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
}

std::size_t reserve_thread_heap(std::size_t bytes) {
  if (!configured.load() || bytes < 2 * huge_page || bytes >= mmap_threshold) return 0;
  // A block of `bytes`, freed at once, becomes the top of this thread's arena: the next
  // allocations are carved from its start. The arena's first pages are already touched (its own
  // header), so a huge page can only begin at the next 2 MiB boundary: a spacer fills the gap.
  void* probe = std::malloc(bytes);
  if (!probe) return 0;
  const auto start = reinterpret_cast<std::uintptr_t>(probe);
  const std::uintptr_t boundary = (start + huge_page - 1) & ~(huge_page - 1);
  std::free(probe);
  const std::size_t gap = boundary - start;
  if (gap > 2 * sizeof(void*)) {
    // A chunk's size is its request plus one word, rounded up: this request ends it at `boundary`.
    void* spacer = std::malloc(gap - sizeof(std::size_t));
    if (spacer && !keep_spacer(spacer)) {
      std::free(spacer);
      return 0;
    }
  }
  const std::size_t rest_bytes = bytes - gap;
  void* rest = std::malloc(rest_bytes);
  if (!rest) return 0;
  const auto rest_start = reinterpret_cast<std::uintptr_t>(rest);
  const std::uintptr_t from = (rest_start + huge_page - 1) & ~(huge_page - 1);
  const std::uintptr_t to = (rest_start + rest_bytes) & ~(huge_page - 1);
  std::size_t advised = 0;
  if (to > from && madvise(reinterpret_cast<void*>(from), to - from, MADV_HUGEPAGE) == 0)
    advised = to - from;
  std::free(rest);
  return advised;
}

#else

void configure_batch_heap() {}
std::size_t reserve_thread_heap(std::size_t) {
  return 0;
}

#endif

}  // namespace ikg
