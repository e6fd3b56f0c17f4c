// Limits on user JSON: nesting refused before a recursive parser sees it, values cut short in
// messages.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace ikg {

// nlohmann's serializer and tinygltf's conversions recurse once per level of [ or {: a file nested
// 100000 deep overflows the stack. No glTF, graph, spec or descriptor needs more than a dozen.
inline constexpr int max_json_depth = 256;

// The deepest nesting of [ and { in `text` outside strings, counted no further than
// max_json_depth + 1. Linear and allocation-free; `text` need not be valid JSON.
int json_nesting_depth(std::string_view text);

// "invalid JSON: nested deeper than 256 levels" when `text` nests deeper than max_json_depth,
// otherwise nullopt; the caller puts the file's name before it.
std::optional<std::string> json_depth_problem(std::string_view text);

// nlohmann's exception text for a user: without its "[json.exception.parse_error.101] " prefix,
// and cut to 200 characters, since it quotes the token last read, which can be a whole file.
std::string json_error_text(std::string_view what);

// JSON text as the user wrote it, cut to at most 40 characters for a message: a value quoted in an
// error ("got [...]") can be a whole file's worth.
std::string shortened(std::string_view json_text);

}  // namespace ikg
