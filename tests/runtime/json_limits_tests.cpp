// JSON limits shared by every loader: nesting counted outside strings, quoted values cut short.
#include <algorithm>
#include <catch2/catch.hpp>
#include <random>
#include <string>

#include "ikg/runtime/json_limits.h"

namespace {

// Random JSON-like text of known nesting: brackets, and strings holding brackets, quotes and
// backslashes that must not count.
std::string nested_text(std::mt19937& rng, int depth) {
  static const char* const noise[] = {"1", "\"[[{\"", "\"\\\"{\"", "\"\\\\\"", "true", "\"}]\""};
  std::uniform_int_distribution<int> pick(0, 5);
  std::string open, close;
  for (int d = 0; d < depth; ++d) {
    const bool object = rng() % 2;
    open += object ? "{\"k\": " : "[";
    if (!object && rng() % 2) open += std::string(noise[pick(rng)]) + ", ";
    close.insert(close.begin(), object ? '}' : ']');
  }
  return open + noise[pick(rng)] + close;
}

}  // namespace

TEST_CASE("json nesting depth counts brackets outside strings only", "[runtime][json]") {
  std::mt19937 rng(20261222);
  for (int trial = 0; trial < 200; ++trial) {
    const int depth = std::uniform_int_distribution<int>(0, 300)(rng);
    const std::string text = nested_text(rng, depth);
    INFO(text.substr(0, 80));
    // Counting stops one level past the limit: the rest of the text cannot change the answer.
    CHECK(ikg::json_nesting_depth(text) == std::min(depth, ikg::max_json_depth + 1));
    CHECK(ikg::json_depth_problem(text).has_value() == (depth > ikg::max_json_depth));
  }
}

TEST_CASE("json nested 100000 deep is refused with the one message", "[runtime][json]") {
  const std::string deep(100000, '[');
  CHECK(ikg::json_nesting_depth(deep) == ikg::max_json_depth + 1);  // counting stops there
  CHECK(ikg::json_depth_problem(deep) == "invalid JSON: nested deeper than 256 levels");
  CHECK_FALSE(ikg::json_depth_problem(std::string(256, '{')).has_value());
}

TEST_CASE("a JSON value quoted in a message is at most 40 characters", "[runtime][json]") {
  CHECK(ikg::shortened("[1, 2]") == "[1, 2]");
  const std::string forty(40, 'x');
  CHECK(ikg::shortened(forty) == forty);
  const std::string huge = "[" + std::string(1 << 20, '1') + "]";
  CHECK(ikg::shortened(huge) == huge.substr(0, 37) + "...");
}

TEST_CASE("the JSON library's message loses its id and is cut to 200 characters",
          "[runtime][json]") {
  CHECK(ikg::json_error_text("[json.exception.parse_error.101] parse error at line 1") ==
        "parse error at line 1");
  CHECK(ikg::json_error_text("no prefix here") == "no prefix here");
  // It quotes the token last read: a number of a million digits was a megabyte-long line.
  const std::string what = "[json.exception.out_of_range.406] number overflow parsing '" +
                           std::string(1 << 20, '1') + "'";
  const std::string text = ikg::json_error_text(what);
  CHECK(text.size() == 200);
  CHECK(text.starts_with("number overflow parsing '111"));
  CHECK(text.ends_with("..."));
}
