#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <cstdint>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ikg/runtime/large_buffer.h"
#include "ikg/runtime/transform.h"

namespace {

using namespace ikg;

constexpr std::uintptr_t huge_page = std::uintptr_t{2} << 20;

struct alignas(64) Wide {
  float v[16];
};

// The VmFlags of the mapping holding `p` (/proc/self/smaps), or "" when it cannot be read.
std::string vm_flags(const void* p) {
  std::ifstream smaps("/proc/self/smaps");
  const auto at = reinterpret_cast<std::uintptr_t>(p);
  std::string line;
  bool inside = false;
  while (std::getline(smaps, line)) {
    std::uintptr_t lo = 0, hi = 0;
    char dash = 0;
    std::istringstream range(line);
    if (range >> std::hex >> lo >> dash >> hi && dash == '-') {
      inside = lo <= at && at < hi;
      continue;
    }
    if (inside && line.rfind("VmFlags:", 0) == 0) return line;
  }
  return "";
}

bool thp_supported() {
  return std::ifstream("/sys/kernel/mm/transparent_hugepage/enabled").good();
}

}  // namespace

TEST_CASE("large buffers: big ones are mapped 2 MiB-aligned, small ones are not", "[runtime]") {
  CHECK_FALSE(large_buffer_mapped(large_buffer_threshold - 1));
  CHECK_FALSE(large_buffer_mapped(0));
#if defined(__linux__)
  CHECK(large_buffer_mapped(large_buffer_threshold));
  LargeVector<Transform> frames(481 * 65);  // one baked clip of the benchmark humanoid
  CHECK(reinterpret_cast<std::uintptr_t>(frames.data()) % huge_page == 0);
  if (!thp_supported())
    WARN("no transparent huge pages in this kernel: MADV_HUGEPAGE not checked");
  else
    CHECK(vm_flags(frames.data()).find(" hg") != std::string::npos);
#endif
}

TEST_CASE("large buffers: contents survive growth, copies and moves at every size", "[runtime]") {
  std::mt19937 rng(20261215);
  std::uniform_int_distribution<std::size_t> size(0, 3 * large_buffer_threshold / sizeof(float));
  for (int round = 0; round < 40; ++round) {
    const std::size_t n = round < 4 ? std::size_t(round) : size(rng);
    LargeVector<float> v;
    for (std::size_t i = 0; i < n; ++i) v.push_back(static_cast<float>(i % 1000003));
    REQUIRE(v.size() == n);
    const LargeVector<float> copy = v;
    LargeVector<float> moved = std::move(v);
    bool same = copy.size() == n && moved.size() == n;
    for (std::size_t i = 0; same && i < n; ++i)
      same = copy[i] == static_cast<float>(i % 1000003) && moved[i] == copy[i];
    CHECK(same);
    moved.resize(n / 2);
    moved.shrink_to_fit();
    for (std::size_t i = 0; same && i < n / 2; ++i) same = moved[i] == copy[i];
    CHECK(same);
  }
}

TEST_CASE("large buffers: over-aligned elements keep their alignment", "[runtime]") {
  for (const std::size_t n : {std::size_t{1}, std::size_t{3}, large_buffer_threshold / sizeof(Wide),
                              3 * large_buffer_threshold / sizeof(Wide) + 1}) {
    LargeVector<Wide> v(n, Wide{{1.0f}});
    CHECK(reinterpret_cast<std::uintptr_t>(v.data()) % alignof(Wide) == 0);
    CHECK(v.back().v[0] == 1.0f);
  }
}

#if defined(__linux__)
TEST_CASE("large buffers: a freed mapping serves the next buffer of at least half its size",
          "[runtime]") {
  constexpr std::size_t mib = std::size_t{1} << 20;
  release_large_buffer_cache();
  REQUIRE(cached_large_buffer_bytes() == 0);
  const void* first = nullptr;
  {
    LargeVector<char> a(5 * mib);  // a 6 MiB mapping
    first = a.data();
  }
  CHECK(cached_large_buffer_bytes() == 6 * mib);
  {
    LargeVector<char> b(3 * mib + mib / 2);  // needs 4 MiB: the kept 6 MiB serves it
    CHECK(b.data() == first);
    CHECK(cached_large_buffer_bytes() == 0);
    b.assign(b.size(), 'x');             // all of it is usable
    LargeVector<char> c(mib + mib / 2);  // needs 2 MiB: nothing kept, a mapping of its own
    CHECK(c.data() != first);
  }
  CHECK(cached_large_buffer_bytes() == 8 * mib);  // b's 6 and c's 2
  {
    LargeVector<char> d(mib + mib / 2);  // 2 MiB: the 6 MiB would waste more than half
    CHECK(d.data() != first);
  }
  release_large_buffer_cache();
  CHECK(cached_large_buffer_bytes() == 0);
}

TEST_CASE("large buffers: at most the cache limit is kept, also when threads free at once",
          "[runtime]") {
  constexpr std::size_t mib = std::size_t{1} << 20;
  release_large_buffer_cache();
  std::vector<LargeVector<char>> many;
  for (int i = 0; i < 40; ++i) many.emplace_back(3 * mib);  // 40 mappings of 4 MiB
  many.clear();
  CHECK(cached_large_buffer_bytes() == large_buffer_cache_limit);

  // Two threads taking and freeing kept and new mappings: every buffer's bytes stay its own.
  std::atomic<int> corrupt{0};
  const auto churn = [&](int seed) {
    std::mt19937 rng(seed);
    for (int round = 0; round < 60; ++round) {
      LargeVector<std::uint32_t> v((1 + rng() % 6) * mib / 4);
      const std::uint32_t tag = rng();
      for (auto& x : v) x = tag;
      for (const auto x : v) corrupt += x != tag;
    }
  };
  std::thread a(churn, 1), b(churn, 2);
  a.join();
  b.join();
  CHECK(corrupt.load() == 0);
  CHECK(cached_large_buffer_bytes() <= large_buffer_cache_limit);
  release_large_buffer_cache();
}
#endif

#if defined(__linux__)
// Mid-size buffers (a bake's encoded clips) share huge pages: sixteen of 300 KB take three 2 MiB
// mappings, not sixteen, and the mappings come back for reuse with the last buffer in each.
TEST_CASE("large buffers: mid-size ones are carved from shared huge pages", "[runtime]") {
  constexpr std::size_t kib = std::size_t{1} << 10;
  CHECK_FALSE(large_buffer_carved(large_buffer_threshold / 4 - 1));
  CHECK(large_buffer_carved(large_buffer_threshold / 4));
  CHECK(large_buffer_carved(large_buffer_threshold - 1));
  CHECK_FALSE(large_buffer_carved(large_buffer_threshold));
  release_large_buffer_cache();
  std::vector<LargeVector<unsigned char>> clips;
  for (int i = 0; i < 16; ++i) {
    clips.emplace_back();
    clips.back().reserve(300 * kib);
    clips.back().assign(300 * kib, static_cast<unsigned char>(i));
  }
  std::vector<std::uintptr_t> pages;
  for (const auto& c : clips) {
    CHECK(reinterpret_cast<std::uintptr_t>(c.data()) % 64 == 0);
    const auto page = reinterpret_cast<std::uintptr_t>(c.data()) / huge_page;
    if (std::find(pages.begin(), pages.end(), page) == pages.end()) pages.push_back(page);
  }
  CHECK(pages.size() <= 3);  // 16 x 300 KB = 4.7 MiB
  if (thp_supported()) CHECK(vm_flags(clips.front().data()).find(" hg") != std::string::npos);
  bool intact = true;
  for (std::size_t i = 0; i < clips.size(); ++i)
    for (const unsigned char b : clips[i]) intact = intact && b == static_cast<unsigned char>(i);
  CHECK(intact);
  CHECK(carved_large_buffer_mappings() == pages.size());
  clips.erase(clips.begin(), clips.begin() + 8);
  CHECK(cached_large_buffer_bytes() <= 2 * huge_page);  // only slabs with nothing live left
  clips.clear();
  CHECK(carved_large_buffer_mappings() <= 1);  // the open one, empty, kept for the next
  release_large_buffer_cache();
  CHECK(carved_large_buffer_mappings() == 0);
  CHECK(cached_large_buffer_bytes() == 0);
}

// Threads carving and freeing at once: every buffer's bytes stay its own, and once all are freed
// every slab is back (released with the cache).
TEST_CASE("large buffers: carving from threads at once keeps every buffer its own", "[runtime]") {
  std::atomic<int> corrupt{0};
  const auto churn = [&](int seed) {
    std::mt19937 rng(seed);
    std::vector<LargeVector<std::uint32_t>> held;
    std::vector<std::uint32_t> tags;
    for (int round = 0; round < 200; ++round) {
      const std::size_t n = large_buffer_threshold / 16 + rng() % (large_buffer_threshold / 5);
      held.emplace_back(n);
      tags.push_back(static_cast<std::uint32_t>(rng()));
      for (auto& x : held.back()) x = tags.back();
      if (held.size() > 6 || rng() % 3 == 0) {  // free one at random, checking it first
        const std::size_t k = rng() % held.size();
        for (const auto x : held[k]) corrupt += x != tags[k];
        held.erase(held.begin() + static_cast<std::ptrdiff_t>(k));
        tags.erase(tags.begin() + static_cast<std::ptrdiff_t>(k));
      }
    }
    for (std::size_t k = 0; k < held.size(); ++k)
      for (const auto x : held[k]) corrupt += x != tags[k];
  };
  std::thread a(churn, 1), b(churn, 2);
  churn(3);
  a.join();
  b.join();
  CHECK(corrupt == 0);
  release_large_buffer_cache();
  CHECK(carved_large_buffer_mappings() == 0);  // every slab came back
  CHECK(cached_large_buffer_bytes() == 0);
}
#endif
