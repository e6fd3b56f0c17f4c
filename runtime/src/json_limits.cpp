// Limits on user JSON, shared by every loader (glTF, graphs, specs, snapshots, plugin descriptors).
#include "ikg/runtime/json_limits.h"

#include <algorithm>

namespace ikg {

int json_nesting_depth(std::string_view text) {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '{' || c == '[') {
      deepest = std::max(deepest, ++depth);
      if (deepest > max_json_depth) break;  // deep enough to refuse: the rest cannot change that
    } else if (c == '}' || c == ']') {
      --depth;
    }
  }
  return deepest;
}

std::optional<std::string> json_depth_problem(std::string_view text) {
  if (json_nesting_depth(text) <= max_json_depth) return std::nullopt;
  return "invalid JSON: nested deeper than " + std::to_string(max_json_depth) + " levels";
}

namespace {

std::string cut(std::string_view text, std::size_t limit) {
  if (text.size() <= limit) return std::string(text);
  return std::string(text.substr(0, limit - 3)) + "...";
}

}  // namespace

std::string json_error_text(std::string_view what) {
  const auto close = what.find("] ");
  if (what.starts_with("[json.exception.") && close != std::string_view::npos)
    what.remove_prefix(close + 2);
  return cut(what, 200);
}

std::string shortened(std::string_view json_text) {
  return cut(json_text, 40);
}

}  // namespace ikg
