// What glTF import and export share, private to the runtime: the parsed source a document keeps
// for export, and the build-path errors (thrown inside gltf_import.cpp and gltf_export.cpp only,
// and turned into values at their public functions).
#pragma once

#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "ikg/runtime/gltf.h"

namespace ikg {
namespace gltf_detail {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;  // key order kept: export writes the document back as it was
using Bytes = std::vector<unsigned char>;

// The GLB container (glTF 2.0, "Binary glTF Layout"): the header's magic and the chunk types.
constexpr std::uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr std::uint32_t kChunkJson = 0x4E4F534A;
constexpr std::uint32_t kChunkBin = 0x004E4942;
// An accessor's componentType for 32-bit floats, the only one export writes.
constexpr int kComponentFloat = 5126;

}  // namespace gltf_detail

// The parsed input, kept for export: its JSON as written, the decoded bytes of every buffer, and
// the raw bytes of images that live in external files (so they can be embedded in the copy).
struct GltfSource {
  gltf_detail::Json json;
  std::vector<gltf_detail::Bytes> buffers;
  // Per image; empty unless the image had a file URI.
  std::vector<gltf_detail::Bytes> external_images;
  std::vector<std::filesystem::path> files;  // the file itself and every external file it read
};

namespace gltf_detail {

// Thrown on the build path of import and export only; their public functions (guarded) turn it
// into an Error.
struct Failure {
  std::string message;
};

// Messages are one line whatever the JSON strings they quote contain.
inline std::string one_line(std::string s) {
  for (char& c : s) {
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  }
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    if (c == ' ' && (out.empty() || out.back() == ' ')) continue;
    out += c;
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

inline std::string in_quotes(const std::string& s) {
  return "\"" + s + "\"";
}

inline std::string indexed(const std::string& array, std::size_t i) {
  return array + "[" + std::to_string(i) + "]";
}

inline std::string number(double v) {
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}

class Reporter {
 public:
  explicit Reporter(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& element, const std::string& what) const {
    throw Failure{one_line(file_ + ": " + (element.empty() ? "" : element + ": ") + what)};
  }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

// Runs `body`, a build-path step that throws Failure, and returns its failure as an Error; any
// other exception becomes one line naming `file`.
template <class Body>
auto guarded(const fs::path& file, Body&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const Failure& failure) {
    return Error{failure.message};
  } catch (const std::exception& e) {
    return Error{one_line(file.string() + ": " + e.what())};
  }
}

}  // namespace gltf_detail
}  // namespace ikg
