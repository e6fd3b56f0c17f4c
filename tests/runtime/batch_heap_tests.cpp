#include <catch2/catch.hpp>
#include <thread>

#include "ikg/runtime/batch_heap.h"

TEST_CASE("reserve_thread_heap advises whole huge pages, almost all it was asked for",
          "[runtime]") {
  ikg::configure_batch_heap();
  ikg::configure_batch_heap();  // idempotent
  for (const std::size_t mib : {31, 24, 16, 8}) {
    CAPTURE(mib);
    const std::size_t bytes = mib << 20;
    std::size_t advised = 0;
    std::thread([&] { advised = ikg::reserve_thread_heap(bytes); }).join();
    if (advised == 0) {
      WARN(
          "no glibc malloc or no transparent huge pages here (or a sanitizer's malloc): nothing "
          "reserved, nothing checked");
      return;
    }
    CHECK(advised % (std::size_t{2} << 20) == 0);
    CHECK(advised <= bytes);
    CHECK(advised + (std::size_t{4} << 20) >= bytes);  // at most the gap and the tail's part page
  }
}

TEST_CASE("reserve_thread_heap refuses sizes it cannot reserve from an arena", "[runtime]") {
  ikg::configure_batch_heap();
  std::size_t small = 1, too_large = 1;
  std::thread([&] {
    small = ikg::reserve_thread_heap(std::size_t{1} << 20);       // below two huge pages
    too_large = ikg::reserve_thread_heap(std::size_t{32} << 20);  // malloc would map it apart
  }).join();
  CHECK(small == 0);
  CHECK(too_large == 0);
}
