#include "ikg/runtime/large_buffer.h"

#include <algorithm>
#include <cstdint>
#include <mutex>
#include <unordered_map>
#include <utility>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace ikg {
namespace {

constexpr std::size_t huge_page = std::size_t{2} << 20;

// The mapping's length for `bytes`: whole huge pages, since the kernel backs only huge pages that
// lie entirely inside the mapping.
std::size_t mapped_length(std::size_t bytes) {
  return (bytes + huge_page - 1) / huge_page * huge_page;
}

void* allocate_plain(std::size_t bytes, std::size_t alignment) {
  if (alignment > __STDCPP_DEFAULT_NEW_ALIGNMENT__)
    return ::operator new (bytes, std::align_val_t{alignment});
  return ::operator new(bytes);
}

void deallocate_plain(void* p, std::size_t bytes, std::size_t alignment) noexcept {
  if (alignment > __STDCPP_DEFAULT_NEW_ALIGNMENT__)
    ::operator delete (p, bytes, std::align_val_t{alignment});
  else
    ::operator delete(p, bytes);
}

#if defined(__linux__)
// Every live mapping's length (a kept one may be longer than its buffer needs) and the freed ones
// kept for reuse. Never destroyed: buffers in static objects may be freed after it would be.
struct MappingCache {
  std::mutex mutex;
  std::unordered_map<void*, std::size_t> live;
  std::vector<std::pair<void*, std::size_t>> kept;
  std::size_t kept_bytes = 0;
};

MappingCache& cache() {
  static MappingCache* instance = new MappingCache;
  return *instance;
}

// A kept mapping of `length` to `2 * length` bytes (the shortest), or null.
void* take_kept(MappingCache& c, std::size_t length) {
  std::lock_guard lock(c.mutex);
  auto best = c.kept.end();
  for (auto it = c.kept.begin(); it != c.kept.end(); ++it)
    if (it->second >= length && it->second / 2 <= length &&
        (best == c.kept.end() || it->second < best->second))
      best = it;
  if (best == c.kept.end()) return nullptr;
  void* p = best->first;
  c.kept_bytes -= best->second;
  c.live.emplace(p, best->second);
  c.kept.erase(best);
  return p;
}

void* map_new(std::size_t length) {
  constexpr int prot = PROT_READ | PROT_WRITE;
  constexpr int flags = MAP_PRIVATE | MAP_ANONYMOUS;
  // One huge page more than needed, then the unaligned ends given back: mmap itself only
  // promises 4 KiB alignment.
  void* raw = mmap(nullptr, length + huge_page, prot, flags, -1, 0);
  if (raw != MAP_FAILED) {
    const auto base = reinterpret_cast<std::uintptr_t>(raw);
    const std::uintptr_t aligned = (base + huge_page - 1) / huge_page * huge_page;
    if (aligned > base) munmap(raw, aligned - base);
    if (const std::uintptr_t tail = base + huge_page - aligned; tail > 0)
      munmap(reinterpret_cast<void*>(aligned + length), tail);
    void* p = reinterpret_cast<void*>(aligned);
    madvise(p, length, MADV_HUGEPAGE);  // a hint: where THP is off, ordinary pages
    return p;
  }
  // No room for the extra huge page: the exact length, unaligned (ordinary pages mostly).
  void* p = mmap(nullptr, length, prot, flags, -1, 0);
  if (p == MAP_FAILED) throw std::bad_alloc();
  return p;
}
#endif

}  // namespace

std::size_t cached_large_buffer_bytes() {
#if defined(__linux__)
  std::lock_guard lock(cache().mutex);
  return cache().kept_bytes;
#else
  return 0;
#endif
}

void release_large_buffer_cache() {
#if defined(__linux__)
  std::vector<std::pair<void*, std::size_t>> kept;
  {
    std::lock_guard lock(cache().mutex);
    kept.swap(cache().kept);
    cache().kept_bytes = 0;
  }
  for (const auto& [p, length] : kept) munmap(p, length);
#endif
}

bool large_buffer_mapped(std::size_t bytes) {
#if defined(__linux__)
  // The top of the range is left to operator new, so that rounding up cannot overflow.
  return bytes >= large_buffer_threshold && bytes <= std::size_t(-1) / 2;
#else
  (void)bytes;
  return false;
#endif
}

void* allocate_large_buffer(std::size_t bytes, std::size_t alignment) {
#if defined(__linux__)
  if (large_buffer_mapped(bytes) && alignment <= huge_page) {
    const std::size_t length = mapped_length(bytes);
    MappingCache& c = cache();
    if (void* p = take_kept(c, length)) return p;
    void* p = map_new(length);
    try {
      std::lock_guard lock(c.mutex);
      c.live.emplace(p, length);
    } catch (...) {
      munmap(p, length);
      throw;
    }
    return p;
  }
#endif
  return allocate_plain(bytes, alignment);
}

void deallocate_large_buffer(void* p, std::size_t bytes, std::size_t alignment) noexcept {
  if (!p) return;
#if defined(__linux__)
  if (large_buffer_mapped(bytes) && alignment <= huge_page) {
    MappingCache& c = cache();
    std::size_t length = mapped_length(bytes);
    {
      std::lock_guard lock(c.mutex);
      if (const auto it = c.live.find(p); it != c.live.end()) {
        length = it->second;
        c.live.erase(it);
      }
      if (c.kept_bytes + length <= large_buffer_cache_limit) {
        try {
          c.kept.emplace_back(p, length);
          c.kept_bytes += length;
          return;
        } catch (...) {  // no memory for the entry: unmapped instead
        }
      }
    }
    munmap(p, length);
    return;
  }
#endif
  deallocate_plain(p, bytes, alignment);
}

}  // namespace ikg
