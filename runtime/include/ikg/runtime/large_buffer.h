// LargeBufferAllocator: a std allocator that maps big buffers on huge pages (Linux THP).
#pragma once

#include <cstddef>
#include <new>
#include <vector>

namespace ikg {

// Buffers of at least this many bytes are mapped 2 MiB-aligned and advised as transparent huge
// pages (madvise MADV_HUGEPAGE), in whole huge pages: filling one then takes a fault per 2 MiB
// instead of one per 4 KiB, which is most of the cost of a fresh buffer on a VM. Half a huge page,
// so that rounding up never wastes more than the buffer itself.
inline constexpr std::size_t large_buffer_threshold = std::size_t{1} << 20;

// Whether a buffer of `bytes` goes to its own huge-page mapping (Linux, >= the threshold).
bool large_buffer_mapped(std::size_t bytes);

// Whether a buffer of `bytes` is carved from a shared huge-page mapping (Linux, from a quarter of
// the threshold up to it): mid-size buffers, such as a bake's encoded clips held until their file
// is written, then take their own bytes of a huge page instead of a whole one each, and still fault
// in 2 MiB at a time. A shared mapping goes back to the kept ones with the last buffer carved from
// it. Every other buffer is plain operator new, as where huge pages are not supported.
bool large_buffer_carved(std::size_t bytes);

// Freed mappings are kept, up to this many bytes, for the next large buffers: a bake frees one
// input's frames as it writes them and allocates the next input's, and a kept mapping is already
// faulted in and needs no mmap (whose lock also stalls the other threads' page faults). A kept
// mapping serves a buffer of at least half its size.
inline constexpr std::size_t large_buffer_cache_limit = std::size_t{64} << 20;

// The bytes of freed mappings kept for reuse now (at most large_buffer_cache_limit).
std::size_t cached_large_buffer_bytes();
// The shared mappings that mid-size buffers are carved from now (the open one included).
std::size_t carved_large_buffer_mappings();
// Unmaps every kept mapping (a long-lived process done with its bakes).
void release_large_buffer_cache();

// Raw storage for LargeBufferAllocator: at least `alignment`-aligned, throws std::bad_alloc like
// operator new when there is no memory. Where the kernel declines huge pages the mapping is kept
// with ordinary pages.
void* allocate_large_buffer(std::size_t bytes, std::size_t alignment);
void deallocate_large_buffer(void* p, std::size_t bytes, std::size_t alignment) noexcept;

template <class T>
struct LargeBufferAllocator {
  using value_type = T;

  LargeBufferAllocator() = default;
  template <class U>
  LargeBufferAllocator(const LargeBufferAllocator<U>&) noexcept {}

  T* allocate(std::size_t n) {
    if (n > std::size_t(-1) / sizeof(T)) throw std::bad_array_new_length();
    return static_cast<T*>(allocate_large_buffer(n * sizeof(T), alignof(T)));
  }
  void deallocate(T* p, std::size_t n) noexcept {
    deallocate_large_buffer(p, n * sizeof(T), alignof(T));
  }

  // Stateless: memory from one is freed by any other.
  template <class U>
  bool operator==(const LargeBufferAllocator<U>&) const noexcept {
    return true;
  }
};

// A vector whose storage, once large, is on huge pages (baked frames: clips × frames × joints).
template <class T>
using LargeVector = std::vector<T, LargeBufferAllocator<T>>;

}  // namespace ikg
