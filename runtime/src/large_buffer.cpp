#include "ikg/runtime/large_buffer.h"

#include <algorithm>
#include <cstdint>
#include <map>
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
  // Mappings carved into mid-size buffers, by start address. One at a time is open for carving;
  // a closed one goes back to `kept` when its last buffer is freed.
  struct Slab {
    std::size_t length = 0;  // of the mapping
    std::size_t used = 0;    // bytes carved so far
    std::size_t live = 0;    // buffers not yet freed
  };
  std::map<std::uintptr_t, Slab> slabs;
  std::uintptr_t open_slab = 0;
};

MappingCache& cache() {
  static MappingCache* instance = new MappingCache;
  return *instance;
}

// A kept mapping of `length` to `2 * length` bytes (the shortest), or null; c.mutex held.
void* take_kept_locked(MappingCache& c, std::size_t length) {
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

void* take_kept(MappingCache& c, std::size_t length) {
  std::lock_guard lock(c.mutex);
  return take_kept_locked(c, length);
}

// Keeps a freed mapping for reuse, or unmaps it beyond the cache limit; c.mutex held.
void keep_or_unmap_locked(MappingCache& c, void* p, std::size_t length) noexcept {
  if (c.kept_bytes + length <= large_buffer_cache_limit) {
    try {
      c.kept.emplace_back(p, length);
      c.kept_bytes += length;
      return;
    } catch (...) {  // no memory for the entry: unmapped instead
    }
  }
  munmap(p, length);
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

constexpr std::size_t slab_alignment = 64;

// The slab holding `p`, or end().
std::map<std::uintptr_t, MappingCache::Slab>::iterator slab_of(MappingCache& c, const void* p) {
  const auto at = reinterpret_cast<std::uintptr_t>(p);
  auto it = c.slabs.upper_bound(at);
  if (it == c.slabs.begin()) return c.slabs.end();
  --it;
  return at < it->first + it->second.length ? it : c.slabs.end();
}

// `bytes` carved from the open slab, a new one opened when it has no room.
void* carve(MappingCache& c, std::size_t bytes, std::size_t alignment) {
  const std::size_t align = std::max(alignment, slab_alignment);
  std::lock_guard lock(c.mutex);
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (c.open_slab != 0) {
      MappingCache::Slab& slab = c.slabs.at(c.open_slab);
      const std::uintptr_t start = (c.open_slab + slab.used + align - 1) / align * align;
      if (start + bytes <= c.open_slab + slab.length) {
        slab.used = start + bytes - c.open_slab;
        ++slab.live;
        return reinterpret_cast<void*>(start);
      }
      // Full: closed, and back to the kept mappings at once if nothing in it is live.
      if (slab.live == 0) {
        keep_or_unmap_locked(c, reinterpret_cast<void*>(c.open_slab), slab.length);
        c.slabs.erase(c.open_slab);
      }
      c.open_slab = 0;
    }
    // A kept mapping (up to twice a huge page, all of it carved) or a new one.
    std::size_t length = huge_page;
    void* p = take_kept_locked(c, huge_page);
    if (p) {
      const auto live = c.live.find(p);  // a slab, not a buffer of its own
      length = live->second;
      c.live.erase(live);
    } else {
      p = map_new(huge_page);
    }
    c.open_slab = reinterpret_cast<std::uintptr_t>(p);
    c.slabs[c.open_slab] = MappingCache::Slab{length, 0, 0};
  }
  throw std::bad_alloc();  // not reached: a fresh slab always has room for a mid-size buffer
}

// Frees a carved buffer; its slab goes back to the kept mappings with the last of them. False
// when `p` is not in a slab.
bool uncarve(MappingCache& c, void* p) noexcept {
  std::lock_guard lock(c.mutex);
  const auto it = slab_of(c, p);
  if (it == c.slabs.end()) return false;
  MappingCache::Slab& slab = it->second;
  --slab.live;
  if (slab.live == 0) {
    if (it->first == c.open_slab) {
      slab.used = 0;  // carved again from the start
    } else {
      keep_or_unmap_locked(c, reinterpret_cast<void*>(it->first), slab.length);
      c.slabs.erase(it);
    }
  }
  return true;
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

std::size_t carved_large_buffer_mappings() {
#if defined(__linux__)
  std::lock_guard lock(cache().mutex);
  return cache().slabs.size();
#else
  return 0;
#endif
}

void release_large_buffer_cache() {
#if defined(__linux__)
  std::vector<std::pair<void*, std::size_t>> kept;
  {
    MappingCache& c = cache();
    std::lock_guard lock(c.mutex);
    kept.swap(c.kept);
    c.kept_bytes = 0;
    // The open slab too, when nothing carved from it is live.
    if (const auto open = c.slabs.find(c.open_slab);
        open != c.slabs.end() && open->second.live == 0) {
      kept.emplace_back(reinterpret_cast<void*>(open->first), open->second.length);
      c.slabs.erase(open);
      c.open_slab = 0;
    }
  }
  for (const auto& [p, length] : kept) munmap(p, length);
#endif
}

bool large_buffer_carved(std::size_t bytes) {
#if defined(__linux__)
  return bytes >= large_buffer_threshold / 4 && bytes < large_buffer_threshold;
#else
  (void)bytes;
  return false;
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
  if (large_buffer_carved(bytes) && alignment <= slab_alignment)
    return carve(cache(), bytes, alignment);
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
  if (large_buffer_carved(bytes) && alignment <= slab_alignment && uncarve(cache(), p)) return;
  if (large_buffer_mapped(bytes) && alignment <= huge_page) {
    MappingCache& c = cache();
    std::size_t length = mapped_length(bytes);
    {
      std::lock_guard lock(c.mutex);
      if (const auto it = c.live.find(p); it != c.live.end()) {
        length = it->second;
        c.live.erase(it);
      }
      keep_or_unmap_locked(c, p, length);
    }
    return;
  }
#endif
  deallocate_plain(p, bytes, alignment);
}

}  // namespace ikg
