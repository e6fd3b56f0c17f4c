// glTF 2.0 import: the only translation unit that includes tinygltf.
//
// The file is read and its container (GLB chunks) and JSON are checked here first, so that
// tinygltf never sees an out-of-range buffer view or a URI that leaves the file's folder; tinygltf
// then parses the document and decodes the buffers, and everything the runtime reads from them is
// bounds-checked again before use. The document keeps its own JSON (nlohmann, key order kept) for
// export (gltf_export.cpp).
#include "ikg/runtime/gltf.h"

// tinygltf's code is compiled here, the second way its Debian README gives, instead of linked from
// libtinygltf.so: one library (and libstb with it) fewer for the loader to map and relocate at
// every ikgraph start. Images are kept as bytes (keep_image_bytes), never decoded or encoded, so
// stb is not needed. nlohmann comes first: tinygltf would include it with hidden visibility,
// unlike every other file that uses it.
#include <nlohmann/json.hpp>
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#include <tiny_gltf.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "gltf_common.h"
#include "ikg/runtime/json_limits.h"

namespace ikg {
namespace {

using namespace gltf_detail;

static_assert(TINYGLTF_COMPONENT_TYPE_FLOAT == kComponentFloat);

// ---------------------------------------------------------------------------------------------
// Files

std::optional<Bytes> read_bytes(const fs::path& path, std::string* why) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    *why = "file not found";
    return std::nullopt;
  }
  if (!fs::is_regular_file(path, ec)) {
    *why = "not a regular file";
    return std::nullopt;
  }
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) {
    *why = std::string("cannot open: ") + std::strerror(errno);
    return std::nullopt;
  }
  // Sized once and read in one call: filled through a stream iterator, the buffer grew a byte at a
  // time, and reading was a fifth of loading a file.
  const std::streamoff size = in.tellg();
  if (size < 0 || !in.seekg(0)) {
    *why = "read error";
    return std::nullopt;
  }
  Bytes bytes(static_cast<std::size_t>(size));
  if (!in.read(reinterpret_cast<char*>(bytes.data()), size)) {
    *why = "read error";
    return std::nullopt;
  }
  if (in.peek() != std::ifstream::traits_type::eof()) {
    *why = "read error: the file grew while it was read";
    return std::nullopt;
  }
  return bytes;
}

// True when `path` resolves (symbolic links followed) to something inside `root`, which must be
// canonical.
bool inside_folder(const fs::path& root, const fs::path& path) {
  std::error_code ec;
  const fs::path absolute = fs::absolute(path, ec);
  if (ec) return false;
  const fs::path resolved = fs::weakly_canonical(absolute, ec);
  if (ec) return false;
  const fs::path relative = resolved.lexically_relative(root);
  if (relative.empty() || relative == ".") return false;
  return *relative.begin() != "..";
}

// tinygltf's file access, confined to the input's folder: even if a check below missed a URI,
// nothing outside the folder is opened.
struct Confinement {
  fs::path root;  // canonical folder of the input file
};

bool confined_exists(const std::string& path, void* user) {
  const auto* confinement = static_cast<const Confinement*>(user);
  std::error_code ec;
  return inside_folder(confinement->root, path) && fs::is_regular_file(path, ec);
}

std::string confined_expand(const std::string& path, void*) {
  return path;
}

bool confined_read(std::vector<unsigned char>* out, std::string* err, const std::string& path,
                   void* user) {
  const auto* confinement = static_cast<const Confinement*>(user);
  if (!inside_folder(confinement->root, path)) {
    if (err) *err += "refused: outside the file's folder";
    return false;
  }
  std::string why;
  auto bytes = read_bytes(path, &why);
  if (!bytes) {
    if (err) *err += why;
    return false;
  }
  *out = std::move(*bytes);
  return true;
}

bool refuse_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "writing is not allowed while loading";
  return false;
}

// Images are not decoded (the runtime has no use for pixels); the bytes of external image files
// are kept so that export can embed them.
bool keep_image_bytes(tinygltf::Image* image, const int index, std::string*, std::string*, int, int,
                      const unsigned char* bytes, int size, void* user) {
  auto* images = static_cast<std::vector<Bytes>*>(user);
  if (index < 0 || static_cast<std::size_t>(index) >= images->size()) return true;
  if (!image->uri.empty() && image->bufferView < 0 && bytes != nullptr && size > 0) {
    (*images)[static_cast<std::size_t>(index)].assign(bytes, bytes + size);
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// URIs

bool is_hex(char c) {
  return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F');
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return c - 'A' + 10;
}

// The path tinygltf will open for a URI: it percent-decodes and, like HTML forms, reads '+' as a
// space. Decoding the same way here means the file checked is the file read.
std::optional<std::string> decode_uri_path(const std::string& uri) {
  std::string out;
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '+') {
      out += ' ';
    } else if (uri[i] == '%') {
      if (i + 2 >= uri.size() || !is_hex(uri[i + 1]) || !is_hex(uri[i + 2])) {
        return std::nullopt;
      }
      out += static_cast<char>(hex_value(uri[i + 1]) * 16 + hex_value(uri[i + 2]));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

bool has_scheme(const std::string& s) {
  const auto colon = s.find(':');
  if (colon == std::string::npos || colon == 0) return false;
  for (std::size_t i = 0; i < colon; ++i) {
    const char c = s[i];
    const bool ok = std::isalpha(static_cast<unsigned char>(c)) ||
                    (i > 0 && (std::isdigit(static_cast<unsigned char>(c)) || c == '+' ||
                               c == '-' || c == '.'));
    if (!ok) return false;
  }
  return true;
}

// Checks that an external URI names a file inside `folder` and returns its path.
fs::path resolve_uri(const Reporter& report, const std::string& element, const std::string& uri,
                     const fs::path& folder) {
  if (uri.empty()) report.fail(element, "empty URI");
  const auto decoded = decode_uri_path(uri);
  if (!decoded) report.fail(element, in_quotes(uri) + ": malformed percent-escape");
  if (decoded->find('\0') != std::string::npos)
    report.fail(element, in_quotes(uri) + ": NUL in URI");
  if (decoded->front() == '/' || decoded->front() == '\\' || has_scheme(*decoded)) {
    report.fail(element, in_quotes(uri) +
                             ": absolute URIs are refused (only paths inside the "
                             "file's folder may be referenced)");
  }
  int depth = 0;
  std::string segment;
  const std::string path = *decoded + "/";
  for (char c : path) {
    if (c != '/' && c != '\\') {
      segment += c;
      continue;
    }
    if (segment == "..") {
      if (--depth < 0)
        report.fail(element, in_quotes(uri) + ": leaves the file's folder (refused)");
    } else if (!segment.empty() && segment != ".") {
      ++depth;
    }
    segment.clear();
  }
  const fs::path file = folder / fs::path(*decoded);
  std::error_code ec;
  if (fs::exists(file, ec) && !inside_folder(folder, file)) {
    report.fail(element, in_quotes(uri) +
                             ": leaves the file's folder through a symbolic link "
                             "(refused)");
  }
  return file;
}

// ---------------------------------------------------------------------------------------------
// GLB container

std::uint32_t read_u32(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

struct GlbLayout {
  std::size_t length = 0;  // the header's total length
  std::size_t json_offset = 0, json_length = 0;
  bool has_bin = false;
  std::size_t bin_offset = 0, bin_length = 0;
};

GlbLayout parse_glb(const Reporter& report, const Bytes& bytes) {
  const std::size_t size = bytes.size();
  if (size < 12) {
    report.fail("", "truncated GLB: " + std::to_string(size) + " bytes, the header alone is 12");
  }
  if (read_u32(bytes.data()) != kGlbMagic) report.fail("", "not a GLB file (bad magic)");
  const std::uint32_t version = read_u32(bytes.data() + 4);
  if (version != 2) report.fail("", "GLB version " + std::to_string(version) + " (expected 2)");
  GlbLayout layout;
  layout.length = read_u32(bytes.data() + 8);
  if (layout.length > size) {
    report.fail("", "truncated GLB: the header says " + std::to_string(layout.length) +
                        " bytes, the file has " + std::to_string(size));
  }
  if (layout.length < size) {
    report.fail("", "GLB length " + std::to_string(layout.length) +
                        " does not match the file size " + std::to_string(size));
  }
  std::size_t offset = 12;
  int chunk = 0;
  while (offset < layout.length) {
    const std::string element = "GLB chunk " + std::to_string(chunk);
    if (layout.length - offset < 8) {
      report.fail(element, "truncated GLB: chunk header at byte " + std::to_string(offset) +
                               " runs past the end");
    }
    const std::size_t length = read_u32(bytes.data() + offset);
    const std::uint32_t type = read_u32(bytes.data() + offset + 4);
    const std::size_t data = offset + 8;
    if (length > layout.length - data) {
      report.fail(element, "truncated GLB: " + std::to_string(length) + " bytes at byte " +
                               std::to_string(data) + " run past the end (" +
                               std::to_string(layout.length) + " bytes)");
    }
    if (length % 4 != 0) {
      report.fail(element, "length " + std::to_string(length) + " is not a multiple of 4");
    }
    if (chunk == 0) {
      if (type != kChunkJson) report.fail(element, "the first chunk must be JSON");
      layout.json_offset = data;
      layout.json_length = length;
    } else if (chunk == 1 && type == kChunkBin) {
      layout.has_bin = true;
      layout.bin_offset = data;
      layout.bin_length = length;
    } else if (type == kChunkJson || type == kChunkBin) {
      report.fail(element, "unexpected JSON or BIN chunk (only one of each, JSON first)");
    }
    offset = data + length;
    ++chunk;
  }
  if (chunk == 0) report.fail("", "truncated GLB: no JSON chunk");
  return layout;
}

// ---------------------------------------------------------------------------------------------
// JSON checks made before tinygltf parses the document: everything tinygltf would read blindly.

const Json* array_member(const Reporter& report, const Json& root, const char* name) {
  const auto it = root.find(name);
  if (it == root.end()) return nullptr;
  if (!it->is_array()) report.fail(name, "not an array");
  return &*it;
}

std::uint64_t unsigned_member(const Reporter& report, const Json& object,
                              const std::string& element, const char* name,
                              std::optional<std::uint64_t> fallback) {
  const auto it = object.find(name);
  if (it == object.end()) {
    if (!fallback) report.fail(element, std::string("`") + name + "` is missing");
    return *fallback;
  }
  if (!it->is_number_integer() ||
      (it->is_number_integer() && !it->is_number_unsigned() && it->get<std::int64_t>() < 0)) {
    report.fail(element + "." + name, "not a non-negative integer");
  }
  return it->get<std::uint64_t>();
}

// Bytes a base64 payload decodes to (tinygltf needs byteLength to match it exactly).
std::size_t base64_size(const std::string& payload) {
  std::size_t digits = 0;
  for (char c : payload) {
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '+' || c == '/') ++digits;
  }
  return digits * 3 / 4;
}

struct BufferPlan {
  std::uint64_t byte_length = 0;
  bool glb_bin = false;
  std::optional<fs::path> file;  // external file
};

std::vector<BufferPlan> check_buffers(const Reporter& report, const Json& root,
                                      const fs::path& folder, const GlbLayout* glb) {
  std::vector<BufferPlan> plans;
  const Json* buffers = array_member(report, root, "buffers");
  if (!buffers) return plans;
  for (std::size_t i = 0; i < buffers->size(); ++i) {
    const std::string element = indexed("buffers", i);
    const Json& buffer = (*buffers)[i];
    if (!buffer.is_object()) report.fail(element, "not an object");
    BufferPlan plan;
    plan.byte_length = unsigned_member(report, buffer, element, "byteLength", std::nullopt);
    if (plan.byte_length == 0) report.fail(element + ".byteLength", "must be at least 1");
    const auto uri = buffer.find("uri");
    if (uri == buffer.end()) {
      if (!glb) report.fail(element, "`uri` is missing");
      if (i != 0)
        report.fail(element, "`uri` is missing (only buffers[0] can be the GLB BIN chunk)");
      if (!glb->has_bin) report.fail(element, "refers to the GLB BIN chunk, but the file has none");
      if (plan.byte_length > glb->bin_length) {
        report.fail(element + ".byteLength", std::to_string(plan.byte_length) +
                                                 " exceeds the GLB BIN chunk (" +
                                                 std::to_string(glb->bin_length) + " bytes)");
      }
      plan.glb_bin = true;
    } else {
      if (!uri->is_string()) report.fail(element + ".uri", "not a string");
      const std::string text = uri->get<std::string>();
      if (text.rfind("data:", 0) == 0) {
        if (!tinygltf::IsDataURI(text)) {
          report.fail(element + ".uri",
                      "unsupported data URI (expected base64 "
                      "application/octet-stream or application/gltf-buffer)");
        }
        const std::size_t decoded = base64_size(text.substr(text.find(',') + 1));
        if (decoded != plan.byte_length) {
          report.fail(element, "byteLength is " + std::to_string(plan.byte_length) +
                                   " but its data URI holds " + std::to_string(decoded) + " bytes");
        }
      } else {
        const fs::path file = resolve_uri(report, element + ".uri", text, folder);
        std::error_code ec;
        if (!fs::is_regular_file(file, ec)) {
          report.fail(element + ".uri", in_quotes(text) + ": file not found");
        }
        const auto size = fs::file_size(file, ec);
        if (ec) report.fail(element + ".uri", in_quotes(text) + ": cannot read");
        if (size != plan.byte_length) {
          report.fail(element, "byteLength is " + std::to_string(plan.byte_length) + " but " +
                                   in_quotes(text) + " has " + std::to_string(size) + " bytes");
        }
        plan.file = file;
      }
    }
    plans.push_back(plan);
  }
  return plans;
}

void check_buffer_views(const Reporter& report, const Json& root,
                        const std::vector<BufferPlan>& buffers) {
  const Json* views = array_member(report, root, "bufferViews");
  if (!views) return;
  for (std::size_t i = 0; i < views->size(); ++i) {
    const std::string element = indexed("bufferViews", i);
    const Json& view = (*views)[i];
    if (!view.is_object()) report.fail(element, "not an object");
    const std::uint64_t buffer = unsigned_member(report, view, element, "buffer", std::nullopt);
    if (buffer >= buffers.size()) {
      report.fail(element + ".buffer", std::to_string(buffer) + " out of range (" +
                                           std::to_string(buffers.size()) + " buffers)");
    }
    const std::uint64_t offset = unsigned_member(report, view, element, "byteOffset", 0);
    const std::uint64_t length = unsigned_member(report, view, element, "byteLength", std::nullopt);
    if (length == 0) report.fail(element + ".byteLength", "must be at least 1");
    const std::uint64_t available = buffers[buffer].byte_length;
    if (offset > available || length > available - offset) {
      report.fail(element, "bytes " + std::to_string(offset) + ".." +
                               std::to_string(offset + length) + " out of range of buffers[" +
                               std::to_string(buffer) + "] (byteLength " +
                               std::to_string(available) + ")");
    }
    if (view.contains("byteStride")) {
      const std::uint64_t stride = unsigned_member(report, view, element, "byteStride", 0);
      if (stride < 4 || stride > 252 || stride % 4 != 0) {
        report.fail(element + ".byteStride",
                    std::to_string(stride) + " (must be a multiple of 4 in 4..252)");
      }
    }
  }
}

void check_images(const Reporter& report, const Json& root, const fs::path& folder,
                  std::vector<fs::path>* files, std::vector<std::string>* warnings) {
  const Json* images = array_member(report, root, "images");
  if (!images) return;
  for (std::size_t i = 0; i < images->size(); ++i) {
    const std::string element = indexed("images", i);
    const Json& image = (*images)[i];
    if (!image.is_object()) report.fail(element, "not an object");
    const auto uri = image.find("uri");
    if (uri == image.end()) continue;
    if (!uri->is_string()) report.fail(element + ".uri", "not a string");
    const std::string text = uri->get<std::string>();
    if (text.rfind("data:", 0) == 0) continue;  // kept as written; never a path
    const fs::path file = resolve_uri(report, element + ".uri", text, folder);
    std::error_code ec;
    if (fs::is_regular_file(file, ec)) {
      files->push_back(file);
    } else {
      warnings->push_back(element + ".uri: " + in_quotes(text) + " not found");
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Accessors

int component_size(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;  // INT and DOUBLE are not glTF 2.0 accessor component types
  }
}

const char* type_name(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return "SCALAR";
    case TINYGLTF_TYPE_VEC2:
      return "VEC2";
    case TINYGLTF_TYPE_VEC3:
      return "VEC3";
    case TINYGLTF_TYPE_VEC4:
      return "VEC4";
    case TINYGLTF_TYPE_MAT2:
      return "MAT2";
    case TINYGLTF_TYPE_MAT3:
      return "MAT3";
    case TINYGLTF_TYPE_MAT4:
      return "MAT4";
    default:
      return "?";
  }
}

const char* component_name(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
      return "BYTE";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return "UNSIGNED_BYTE";
    case TINYGLTF_COMPONENT_TYPE_SHORT:
      return "SHORT";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return "UNSIGNED_SHORT";
    case TINYGLTF_COMPONENT_TYPE_INT:
      return "INT";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      return "UNSIGNED_INT";
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return "FLOAT";
    default:
      return "DOUBLE";
  }
}

// Rows and columns of an element: matrices are column-major, other types one column.
std::pair<int, int> shape(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return {1, 1};
    case TINYGLTF_TYPE_VEC2:
      return {2, 1};
    case TINYGLTF_TYPE_VEC3:
      return {3, 1};
    case TINYGLTF_TYPE_VEC4:
      return {4, 1};
    case TINYGLTF_TYPE_MAT2:
      return {2, 2};
    case TINYGLTF_TYPE_MAT3:
      return {3, 3};
    case TINYGLTF_TYPE_MAT4:
      return {4, 4};
    default:
      return {0, 0};
  }
}

// Byte layout of one element. Matrix columns of 1- and 2-byte components start on 4-byte
// boundaries (glTF 2.0, "Data Alignment").
struct ElementLayout {
  int rows = 0, columns = 0, component = 0;
  std::size_t column_stride = 0, size = 0;
};

ElementLayout element_layout(const tinygltf::Accessor& accessor) {
  ElementLayout layout;
  std::tie(layout.rows, layout.columns) = shape(accessor.type);
  layout.component = component_size(accessor.componentType);
  layout.column_stride = static_cast<std::size_t>(layout.rows * layout.component);
  if (layout.columns > 1 && layout.component < 4) {
    layout.column_stride = (layout.column_stride + 3) / 4 * 4;
  }
  layout.size = layout.column_stride * static_cast<std::size_t>(layout.columns);
  return layout;
}

// Zero-filled accessors (no bufferView) are allocated, so their size is bounded.
constexpr std::size_t kMaxZeroFilledComponents = std::size_t{1} << 26;

// Checks that every byte an accessor (and its sparse part) reads lies inside its buffer view.
void check_accessor(const Reporter& report, const tinygltf::Model& model, std::size_t index) {
  const tinygltf::Accessor& accessor = model.accessors[index];
  const std::string element = indexed("accessors", index);
  if (shape(accessor.type).first == 0) report.fail(element + ".type", "not a glTF type");
  if (component_size(accessor.componentType) == 0) {
    report.fail(element + ".componentType",
                std::string(component_name(accessor.componentType)) + " is not allowed");
  }
  if (accessor.normalized && (accessor.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ||
                              accessor.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)) {
    report.fail(element + ".normalized",
                "not allowed with " + std::string(component_name(accessor.componentType)));
  }
  if (accessor.count == 0) report.fail(element + ".count", "must be at least 1");
  const ElementLayout layout = element_layout(accessor);
  const std::size_t count = accessor.count;

  if (accessor.bufferView >= 0) {
    if (static_cast<std::size_t>(accessor.bufferView) >= model.bufferViews.size()) {
      report.fail(element + ".bufferView", std::to_string(accessor.bufferView) + " out of range (" +
                                               std::to_string(model.bufferViews.size()) +
                                               " bufferViews)");
    }
    const tinygltf::BufferView& view =
        model.bufferViews[static_cast<std::size_t>(accessor.bufferView)];
    const std::size_t stride = view.byteStride != 0 ? view.byteStride : layout.size;
    if (stride < layout.size) {
      report.fail(element, "bufferViews[" + std::to_string(accessor.bufferView) + "].byteStride " +
                               std::to_string(stride) + " is smaller than an element (" +
                               std::to_string(layout.size) + " bytes)");
    }
    if (accessor.byteOffset % static_cast<std::size_t>(layout.component) != 0 ||
        view.byteOffset % static_cast<std::size_t>(layout.component) != 0) {
      report.fail(element + ".byteOffset", "not aligned to its component size");
    }
    const std::size_t length = view.byteLength;
    const bool fits = accessor.byteOffset <= length && count <= length &&
                      stride * (count - 1) + layout.size <= length - accessor.byteOffset;
    if (!fits) {
      report.fail(element, std::to_string(count) + " elements of " + std::to_string(layout.size) +
                               " bytes (stride " + std::to_string(stride) + ") from byte " +
                               std::to_string(accessor.byteOffset) +
                               " out of range of bufferViews[" +
                               std::to_string(accessor.bufferView) + "] (byteLength " +
                               std::to_string(length) + ")");
    }
  } else if (count > kMaxZeroFilledComponents / 16) {
    report.fail(element + ".count", std::to_string(count) + " is too large without a bufferView");
  }

  if (!accessor.sparse.isSparse) return;
  const auto& sparse = accessor.sparse;
  const std::string sparse_element = element + ".sparse";
  if (sparse.count < 1 || static_cast<std::size_t>(sparse.count) > count) {
    report.fail(sparse_element + ".count",
                std::to_string(sparse.count) + " (must be 1.." + std::to_string(count) + ")");
  }
  const auto check_range = [&](const std::string& part, int view_index, int offset,
                               std::size_t bytes) {
    if (view_index < 0 || static_cast<std::size_t>(view_index) >= model.bufferViews.size()) {
      report.fail(part + ".bufferView", std::to_string(view_index) + " out of range");
    }
    const auto& view = model.bufferViews[static_cast<std::size_t>(view_index)];
    if (offset < 0 || static_cast<std::size_t>(offset) > view.byteLength ||
        bytes > view.byteLength - static_cast<std::size_t>(offset)) {
      report.fail(part, std::to_string(bytes) + " bytes from byte " + std::to_string(offset) +
                            " out of range of bufferViews[" + std::to_string(view_index) +
                            "] (byteLength " + std::to_string(view.byteLength) + ")");
    }
  };
  const int index_type = sparse.indices.componentType;
  if (index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
      index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
      index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
    report.fail(sparse_element + ".indices.componentType", "must be an unsigned integer type");
  }
  const auto sparse_count = static_cast<std::size_t>(sparse.count);
  check_range(sparse_element + ".indices", sparse.indices.bufferView, sparse.indices.byteOffset,
              sparse_count * static_cast<std::size_t>(component_size(index_type)));
  check_range(sparse_element + ".values", sparse.values.bufferView, sparse.values.byteOffset,
              sparse_count * layout.size);
}

const unsigned char* view_data(const tinygltf::Model& model, int view_index, std::size_t offset) {
  const auto& view = model.bufferViews[static_cast<std::size_t>(view_index)];
  const auto& buffer = model.buffers[static_cast<std::size_t>(view.buffer)];
  return buffer.data.data() + view.byteOffset + offset;
}

float read_component(const unsigned char* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      const std::uint32_t bits = read_u32(p);
      float f;
      std::memcpy(&f, &bits, sizeof f);
      return f;
    }
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const auto c = static_cast<std::int8_t>(p[0]);
      return normalized ? std::max(static_cast<float>(c) / 127.0f, -1.0f) : static_cast<float>(c);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? static_cast<float>(p[0]) / 255.0f : static_cast<float>(p[0]);
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      const auto c = static_cast<std::int16_t>(static_cast<std::uint16_t>(p[0] | (p[1] << 8)));
      return normalized ? std::max(static_cast<float>(c) / 32767.0f, -1.0f) : static_cast<float>(c);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      const auto c = static_cast<std::uint16_t>(p[0] | (p[1] << 8));
      return normalized ? static_cast<float>(c) / 65535.0f : static_cast<float>(c);
    }
    default:
      return static_cast<float>(read_u32(p));
  }
}

std::size_t read_index(const unsigned char* p, int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return p[0];
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return static_cast<std::size_t>(p[0] | (p[1] << 8));
    default:
      return read_u32(p);
  }
}

// All components of a checked accessor as floats (normalized integers decoded per the spec),
// element-major, with sparse substitution applied.
std::vector<float> read_accessor(const Reporter& report, const tinygltf::Model& model,
                                 std::size_t index) {
  const tinygltf::Accessor& accessor = model.accessors[index];
  const ElementLayout layout = element_layout(accessor);
  const std::size_t width = static_cast<std::size_t>(layout.rows * layout.columns);
  std::vector<float> values(accessor.count * width, 0.0f);
  const auto read_element = [&](const unsigned char* p, float* out) {
    for (int c = 0; c < layout.columns; ++c) {
      for (int r = 0; r < layout.rows; ++r) {
        *out++ = read_component(p + static_cast<std::size_t>(c) * layout.column_stride +
                                    static_cast<std::size_t>(r * layout.component),
                                accessor.componentType, accessor.normalized);
      }
    }
  };
  if (accessor.bufferView >= 0) {
    const auto& view = model.bufferViews[static_cast<std::size_t>(accessor.bufferView)];
    const std::size_t stride = view.byteStride != 0 ? view.byteStride : layout.size;
    const unsigned char* base = view_data(model, accessor.bufferView, accessor.byteOffset);
    for (std::size_t i = 0; i < accessor.count; ++i)
      read_element(base + i * stride, &values[i * width]);
  }
  if (accessor.sparse.isSparse) {
    const auto& sparse = accessor.sparse;
    const int index_type = sparse.indices.componentType;
    const auto index_size = static_cast<std::size_t>(component_size(index_type));
    const unsigned char* indices = view_data(model, sparse.indices.bufferView,
                                             static_cast<std::size_t>(sparse.indices.byteOffset));
    const unsigned char* substitutes = view_data(
        model, sparse.values.bufferView, static_cast<std::size_t>(sparse.values.byteOffset));
    std::size_t previous = 0;
    for (std::size_t k = 0; k < static_cast<std::size_t>(sparse.count); ++k) {
      const std::size_t target = read_index(indices + k * index_size, index_type);
      if (target >= accessor.count || (k > 0 && target <= previous)) {
        report.fail(indexed("accessors", index) + ".sparse.indices",
                    "index " + std::to_string(target) + " at " + std::to_string(k) +
                        " is out of range or not increasing");
      }
      previous = target;
      read_element(substitutes + k * layout.size, &values[target * width]);
    }
  }
  return values;
}

// ---------------------------------------------------------------------------------------------
// Node hierarchy

struct Hierarchy {
  std::vector<int> parent;  // per node, -1 for a parentless node
  std::vector<int> roots;   // the scene's root nodes
  std::vector<std::uint8_t> in_scene;
  int scene = -1;  // -1 when the file has no scenes
};

Hierarchy check_hierarchy(const Reporter& report, const tinygltf::Model& model) {
  const std::size_t n = model.nodes.size();
  Hierarchy h;
  h.parent.assign(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& children = model.nodes[i].children;
    for (std::size_t c = 0; c < children.size(); ++c) {
      const int child = children[c];
      const std::string element = indexed("nodes", i) + ".children[" + std::to_string(c) + "]";
      if (child < 0 || static_cast<std::size_t>(child) >= n) {
        report.fail(element,
                    std::to_string(child) + " out of range (" + std::to_string(n) + " nodes)");
      }
      if (static_cast<std::size_t>(child) == i) {
        report.fail(element,
                    "cycle in the node hierarchy: node " + std::to_string(i) + " is its own child");
      }
      int& parent = h.parent[static_cast<std::size_t>(child)];
      if (parent != -1) {
        report.fail(
            indexed("nodes", static_cast<std::size_t>(child)),
            "has two parents (nodes " + std::to_string(parent) + " and " + std::to_string(i) + ")");
      }
      parent = static_cast<int>(i);
    }
  }
  // With one parent per node, a cycle is a parent chain that never reaches a parentless node.
  std::vector<std::uint8_t> state(n, 0);  // 0 unvisited, 1 on the current chain, 2 done
  for (std::size_t start = 0; start < n; ++start) {
    std::vector<int> chain;
    int node = static_cast<int>(start);
    while (node != -1 && state[static_cast<std::size_t>(node)] == 0) {
      state[static_cast<std::size_t>(node)] = 1;
      chain.push_back(node);
      node = h.parent[static_cast<std::size_t>(node)];
    }
    if (node != -1 && state[static_cast<std::size_t>(node)] == 1) {
      std::string cycle = std::to_string(node);
      int m = node;
      do {
        m = h.parent[static_cast<std::size_t>(m)];
        cycle += " -> " + std::to_string(m);
      } while (m != node);
      report.fail(indexed("nodes", static_cast<std::size_t>(node)),
                  "cycle in the node hierarchy (child -> parent: " + cycle + ")");
    }
    for (int m : chain) state[static_cast<std::size_t>(m)] = 2;
  }

  if (model.scenes.empty()) {
    if (model.defaultScene >= 0) {
      report.fail("scene", std::to_string(model.defaultScene) + " out of range (no scenes)");
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (h.parent[i] == -1) h.roots.push_back(static_cast<int>(i));
    }
  } else {
    h.scene = model.defaultScene;
    if (h.scene < -1 || h.scene >= static_cast<int>(model.scenes.size())) {
      report.fail("scene", std::to_string(h.scene) + " out of range (" +
                               std::to_string(model.scenes.size()) + " scenes)");
    }
    if (h.scene == -1) h.scene = 0;
    const auto& nodes = model.scenes[static_cast<std::size_t>(h.scene)].nodes;
    std::set<int> seen;
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      const std::string element = indexed("scenes", static_cast<std::size_t>(h.scene)) + ".nodes[" +
                                  std::to_string(k) + "]";
      const int node = nodes[k];
      if (node < 0 || static_cast<std::size_t>(node) >= n) {
        report.fail(element,
                    std::to_string(node) + " out of range (" + std::to_string(n) + " nodes)");
      }
      if (h.parent[static_cast<std::size_t>(node)] != -1) {
        report.fail(element, "node " + std::to_string(node) +
                                 " is not a root (its parent is node " +
                                 std::to_string(h.parent[static_cast<std::size_t>(node)]) + ")");
      }
      if (!seen.insert(node).second)
        report.fail(element, "node " + std::to_string(node) + " listed twice");
      h.roots.push_back(node);
    }
  }
  h.in_scene.assign(n, 0);
  std::vector<int> stack(h.roots.begin(), h.roots.end());
  while (!stack.empty()) {
    const int node = stack.back();
    stack.pop_back();
    h.in_scene[static_cast<std::size_t>(node)] = 1;
    for (int child : model.nodes[static_cast<std::size_t>(node)].children) stack.push_back(child);
  }
  return h;
}

Transform node_rest(const Reporter& report, const tinygltf::Node& node, std::size_t index,
                    std::vector<std::string>* warnings) {
  const std::string element = indexed("nodes", index);
  const auto finite = [&](const std::vector<double>& v, const char* name, std::size_t size) {
    if (v.empty()) return;
    if (v.size() != size) {
      report.fail(element + "." + name, "has " + std::to_string(v.size()) + " numbers (expected " +
                                            std::to_string(size) + ")");
    }
    for (double x : v) {
      if (!std::isfinite(x)) {
        report.fail(element + "." + name, "NaN or Inf");
      } else if (std::abs(x) > static_cast<double>(std::numeric_limits<float>::max())) {
        // Finite in the JSON, infinite once stored: every world matrix below it would be.
        report.fail(element + "." + name, number(x) + " is out of float range");
      }
    }
  };
  finite(node.translation, "translation", 3);
  finite(node.rotation, "rotation", 4);
  finite(node.scale, "scale", 3);
  finite(node.matrix, "matrix", 16);
  Transform t;
  if (!node.matrix.empty()) {
    Mat4 m;
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r)
        m(r, c) = static_cast<float>(node.matrix[static_cast<std::size_t>(c * 4 + r)]);
    }
    float shear = 0.0f;
    t = Transform::from_matrix(m, &shear);
    if (shear > 1e-3f) {
      warnings->push_back(element + ".matrix: has shear (" + number(shear) +
                          "), which a TRS rest pose cannot hold; dropped");
    }
    return t;
  }
  if (!node.translation.empty()) {
    t.translation =
        Vec3(static_cast<float>(node.translation[0]), static_cast<float>(node.translation[1]),
             static_cast<float>(node.translation[2]));
  }
  if (!node.rotation.empty()) {
    Quat q(static_cast<float>(node.rotation[3]), static_cast<float>(node.rotation[0]),
           static_cast<float>(node.rotation[1]), static_cast<float>(node.rotation[2]));
    if (!(q.norm() > 1e-6f)) report.fail(element + ".rotation", "zero-length quaternion");
    t.rotation = q.normalized();
  }
  if (!node.scale.empty()) {
    t.scale = Vec3(static_cast<float>(node.scale[0]), static_cast<float>(node.scale[1]),
                   static_cast<float>(node.scale[2]));
  }
  return t;
}

std::string node_name(const tinygltf::Model& model, int node) {
  const std::string& name = model.nodes[static_cast<std::size_t>(node)].name;
  return name.empty() ? "node " + std::to_string(node) : name;
}

// The skeleton over `members` (closed under parents): depth-first pre-order from the roots in
// order, children in the file's order.
Skeleton build_skeleton(const Reporter& report, const tinygltf::Model& model,
                        const Hierarchy& hierarchy, const std::vector<std::uint8_t>& members,
                        const std::vector<int>& roots, std::vector<std::string>* warnings) {
  Skeleton s;
  std::vector<int> joint_of(model.nodes.size(), -1);
  std::vector<int> stack(roots.rbegin(), roots.rend());
  while (!stack.empty()) {
    const int node = stack.back();
    stack.pop_back();
    const int joint = s.joint_count();
    joint_of[static_cast<std::size_t>(node)] = joint;
    const int parent = hierarchy.parent[static_cast<std::size_t>(node)];
    s.names.push_back(node_name(model, node));
    s.parents.push_back(parent == -1 ? -1 : joint_of[static_cast<std::size_t>(parent)]);
    s.rest.push_back(node_rest(report, model.nodes[static_cast<std::size_t>(node)],
                               static_cast<std::size_t>(node), warnings));
    s.inverse_bind.push_back(Mat4::Identity());
    s.gltf_node.push_back(node);
    s.in_skin.push_back(0);
    const auto& children = model.nodes[static_cast<std::size_t>(node)].children;
    for (auto it = children.rbegin(); it != children.rend(); ++it) {
      if (members[static_cast<std::size_t>(*it)]) stack.push_back(*it);
    }
  }
  const int n = s.joint_count();
  s.subtree_end.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) s.subtree_end[static_cast<std::size_t>(i)] = i + 1;
  for (int i = n - 1; i >= 0; --i) {
    const int p = s.parents[static_cast<std::size_t>(i)];
    if (p >= 0) {
      s.subtree_end[static_cast<std::size_t>(p)] = std::max(
          s.subtree_end[static_cast<std::size_t>(p)], s.subtree_end[static_cast<std::size_t>(i)]);
    }
  }
  return s;
}

// `nodes` plus all their ancestors, and the topmost of those in scene order, then node order.
std::pair<std::vector<std::uint8_t>, std::vector<int>> close_over_ancestors(
    const Hierarchy& hierarchy, const std::vector<int>& nodes) {
  std::vector<std::uint8_t> members(hierarchy.parent.size(), 0);
  std::set<int> tops;
  for (int node : nodes) {
    int m = node;
    while (!members[static_cast<std::size_t>(m)]) {
      members[static_cast<std::size_t>(m)] = 1;
      const int p = hierarchy.parent[static_cast<std::size_t>(m)];
      if (p == -1) {
        tops.insert(m);
        break;
      }
      m = p;
    }
  }
  std::vector<int> roots;
  for (int r : hierarchy.roots) {
    if (tops.erase(r)) roots.push_back(r);
  }
  roots.insert(roots.end(), tops.begin(), tops.end());
  return {members, roots};
}

// ---------------------------------------------------------------------------------------------
// Skins and animations

void load_skins(const Reporter& report, const tinygltf::Model& model, const Hierarchy& hierarchy,
                GltfDocument* doc) {
  for (std::size_t k = 0; k < model.skins.size(); ++k) {
    const tinygltf::Skin& skin = model.skins[k];
    const std::string element = indexed("skins", k);
    if (skin.joints.empty()) report.fail(element + ".joints", "empty");
    std::set<int> seen;
    for (std::size_t j = 0; j < skin.joints.size(); ++j) {
      const int node = skin.joints[j];
      const std::string joint_element = element + ".joints[" + std::to_string(j) + "]";
      if (node < 0 || static_cast<std::size_t>(node) >= model.nodes.size()) {
        report.fail(joint_element, std::to_string(node) + " out of range (" +
                                       std::to_string(model.nodes.size()) + " nodes)");
      }
      if (!seen.insert(node).second) {
        report.fail(joint_element, "node " + std::to_string(node) + " listed twice");
      }
      if (!hierarchy.in_scene[static_cast<std::size_t>(node)]) {
        report.fail(joint_element,
                    "node " + std::to_string(node) + " is not in " +
                        (hierarchy.scene >= 0 ? "scene " + std::to_string(hierarchy.scene)
                                              : std::string("the scene")));
      }
    }
    auto [members, roots] = close_over_ancestors(hierarchy, skin.joints);
    Skeleton s = build_skeleton(report, model, hierarchy, members, roots, &doc->warnings);
    s.name = skin.name.empty() ? "skin " + std::to_string(k) : skin.name;
    s.gltf_skin = static_cast<int>(k);

    std::vector<float> matrices;
    if (skin.inverseBindMatrices >= 0) {
      const std::string ibm = element + ".inverseBindMatrices";
      if (static_cast<std::size_t>(skin.inverseBindMatrices) >= model.accessors.size()) {
        report.fail(ibm, std::to_string(skin.inverseBindMatrices) + " out of range (" +
                             std::to_string(model.accessors.size()) + " accessors)");
      }
      const auto& accessor = model.accessors[static_cast<std::size_t>(skin.inverseBindMatrices)];
      if (accessor.type != TINYGLTF_TYPE_MAT4 ||
          accessor.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT) {
        report.fail(ibm, std::string("accessor is ") + type_name(accessor.type) + " " +
                             component_name(accessor.componentType) + " (expected MAT4 FLOAT)");
      }
      if (accessor.count < skin.joints.size()) {
        report.fail(ibm, std::to_string(accessor.count) + " matrices for " +
                             std::to_string(skin.joints.size()) + " joints");
      }
      matrices = read_accessor(report, model, static_cast<std::size_t>(skin.inverseBindMatrices));
      for (std::size_t i = 0; i < skin.joints.size() * 16; ++i) {
        if (!std::isfinite(matrices[i])) {
          report.fail(ibm, "NaN or Inf in matrix " + std::to_string(i / 16));
        }
      }
    }
    for (std::size_t j = 0; j < skin.joints.size(); ++j) {
      const auto joint = static_cast<std::size_t>(s.find_node(skin.joints[j]));
      s.in_skin[joint] = 1;
      if (!matrices.empty()) s.inverse_bind[joint] = Eigen::Map<const Mat4>(&matrices[j * 16]);
    }
    doc->skeletons.push_back(std::move(s));
  }
}

std::optional<Interpolation> parse_interpolation(const std::string& s) {
  if (s == "LINEAR" || s.empty()) return Interpolation::linear;
  if (s == "STEP") return Interpolation::step;
  if (s == "CUBICSPLINE") return Interpolation::cubic_spline;
  return std::nullopt;
}

const std::vector<float>& key_times(const Reporter& report, const tinygltf::Model& model,
                                    const std::string& element, int input,
                                    std::map<int, std::vector<float>>* cache) {
  if (auto it = cache->find(input); it != cache->end()) return it->second;
  if (input < 0 || static_cast<std::size_t>(input) >= model.accessors.size()) {
    report.fail(element, std::to_string(input) + " out of range (" +
                             std::to_string(model.accessors.size()) + " accessors)");
  }
  const auto& accessor = model.accessors[static_cast<std::size_t>(input)];
  if (accessor.type != TINYGLTF_TYPE_SCALAR ||
      accessor.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT) {
    report.fail(element, std::string("accessors[") + std::to_string(input) + "] is " +
                             type_name(accessor.type) + " " +
                             component_name(accessor.componentType) + " (expected SCALAR FLOAT)");
  }
  std::vector<float> times = read_accessor(report, model, static_cast<std::size_t>(input));
  for (std::size_t k = 0; k < times.size(); ++k) {
    if (!std::isfinite(times[k])) {
      report.fail(element, "key time " + std::to_string(k) + " is NaN or Inf");
    }
    if (k == 0 && times[0] < 0.0f) {
      report.fail(element, "negative key time " + number(times[0]) + " at key 0");
    }
    if (k > 0 && !(times[k] > times[k - 1])) {
      report.fail(element, "key times not increasing at key " + std::to_string(k) + " (" +
                               number(times[k]) + " after " + number(times[k - 1]) + ")");
    }
  }
  return cache->emplace(input, std::move(times)).first->second;
}

void load_animations(const Reporter& report, const tinygltf::Model& model, GltfDocument* doc) {
  for (std::size_t a = 0; a < model.animations.size(); ++a) {
    const tinygltf::Animation& animation = model.animations[a];
    const std::string element = indexed("animations", a);
    std::map<int, std::vector<float>> times_cache;
    std::vector<Interpolation> interpolations;
    for (std::size_t s = 0; s < animation.samplers.size(); ++s) {
      const auto& sampler = animation.samplers[s];
      const std::string sampler_element = element + ".samplers[" + std::to_string(s) + "]";
      const auto interpolation = parse_interpolation(sampler.interpolation);
      if (!interpolation) {
        report.fail(sampler_element + ".interpolation",
                    "unknown " + in_quotes(sampler.interpolation));
      }
      interpolations.push_back(*interpolation);
      (void)key_times(report, model, sampler_element + ".input", sampler.input, &times_cache);
      if (sampler.output < 0 ||
          static_cast<std::size_t>(sampler.output) >= model.accessors.size()) {
        report.fail(sampler_element + ".output",
                    std::to_string(sampler.output) + " out of range (" +
                        std::to_string(model.accessors.size()) + " accessors)");
      }
    }

    Clip clip;
    clip.name = animation.name.empty() ? "animation " + std::to_string(a) : animation.name;
    clip.gltf_animation = static_cast<int>(a);
    std::map<int, int> timeline_of_input;
    std::map<std::pair<int, int>, std::size_t> target_channel;
    for (std::size_t c = 0; c < animation.channels.size(); ++c) {
      const auto& channel = animation.channels[c];
      const std::string channel_element = element + ".channels[" + std::to_string(c) + "]";
      if (channel.sampler < 0 ||
          static_cast<std::size_t>(channel.sampler) >= animation.samplers.size()) {
        report.fail(channel_element + ".sampler",
                    std::to_string(channel.sampler) + " out of range (" +
                        std::to_string(animation.samplers.size()) + " samplers)");
      }
      const std::string& path = channel.target_path;
      if (path == "weights") {
        doc->warnings.push_back(channel_element + ": weights channel skipped");
        continue;
      }
      TrackPath track_path;
      if (path == "translation") {
        track_path = TrackPath::translation;
      } else if (path == "rotation") {
        track_path = TrackPath::rotation;
      } else if (path == "scale") {
        track_path = TrackPath::scale;
      } else {
        doc->warnings.push_back(channel_element + ": target path " + in_quotes(path) + " skipped");
        continue;
      }
      if (channel.target_node < 0) {
        doc->warnings.push_back(channel_element + ": no target node, skipped");
        continue;
      }
      if (static_cast<std::size_t>(channel.target_node) >= model.nodes.size()) {
        report.fail(channel_element + ".target.node",
                    std::to_string(channel.target_node) + " out of range (" +
                        std::to_string(model.nodes.size()) + " nodes)");
      }
      const auto key = std::make_pair(channel.target_node, static_cast<int>(track_path));
      if (auto [it, inserted] = target_channel.emplace(key, c); !inserted) {
        report.fail(channel_element, "node " + std::to_string(channel.target_node) + " " + path +
                                         " is already animated by channels[" +
                                         std::to_string(it->second) + "]");
      }

      const auto& sampler = animation.samplers[static_cast<std::size_t>(channel.sampler)];
      const std::string sampler_element =
          element + ".samplers[" + std::to_string(channel.sampler) + "]";
      const std::vector<float>& times = times_cache.at(sampler.input);
      Track track;
      track.node = channel.target_node;
      track.path = track_path;
      track.interpolation = interpolations[static_cast<std::size_t>(channel.sampler)];
      const int width = track.width();

      const std::string output_element = sampler_element + ".output";
      const auto& output = model.accessors[static_cast<std::size_t>(sampler.output)];
      const int expected_type = width == 4 ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3;
      const bool float_or_normalized =
          output.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ||
          (output.normalized && output.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
      if (output.type != expected_type || !float_or_normalized) {
        report.fail(output_element,
                    std::string("accessors[") + std::to_string(sampler.output) + "] is " +
                        type_name(output.type) + " " + component_name(output.componentType) +
                        (output.normalized ? " normalized" : "") + " (" + path + " needs " +
                        type_name(expected_type) + " FLOAT or normalized integers)");
      }
      const bool cubic = track.interpolation == Interpolation::cubic_spline;
      const std::size_t per_key = cubic ? 3 : 1;
      if (output.count != times.size() * per_key) {
        report.fail(sampler_element, "output has " + std::to_string(output.count) +
                                         " elements for " + std::to_string(times.size()) +
                                         " input keys (" + to_string(track.interpolation) +
                                         " needs " + std::to_string(per_key) + " per key)");
      }
      if (cubic && times.size() < 2) {
        report.fail(sampler_element, "CUBICSPLINE needs at least 2 keys");
      }
      track.values = read_accessor(report, model, static_cast<std::size_t>(sampler.output));
      const auto w = static_cast<std::size_t>(width);
      for (std::size_t i = 0; i < track.values.size(); ++i) {
        if (!std::isfinite(track.values[i])) {
          report.fail(output_element, "NaN or Inf at key " + std::to_string(i / w / per_key));
        }
      }
      // glTF requires unit quaternions, but exporters write slightly non-unit ones (SimpleSkin);
      // each STEP/LINEAR key is normalised so that sampling returns unit rotations.
      if (track.path == TrackPath::rotation && !cubic) {
        for (std::size_t k = 0; k < times.size(); ++k) {
          Eigen::Map<Vec4> q(&track.values[k * 4]);
          const float norm = q.norm();
          if (!(norm > 1e-6f)) {
            report.fail(output_element, "zero-length quaternion at key " + std::to_string(k));
          }
          q /= norm;
        }
      }
      auto [it, inserted] =
          timeline_of_input.emplace(sampler.input, static_cast<int>(clip.timelines.size()));
      if (inserted) clip.timelines.push_back(times);
      track.timeline = it->second;
      clip.tracks.push_back(std::move(track));
    }
    if (!clip.timelines.empty()) {
      clip.start = std::numeric_limits<float>::max();
      clip.end = std::numeric_limits<float>::lowest();
      for (const auto& timeline : clip.timelines) {
        clip.start = std::min(clip.start, timeline.front());
        clip.end = std::max(clip.end, timeline.back());
      }
    }
    doc->clips.push_back(std::move(clip));
  }
}

std::string condense(const std::string& message) {
  std::string out;
  std::istringstream lines(message);
  std::string line;
  while (std::getline(lines, line)) {
    line = one_line(line);
    if (line.empty()) continue;
    if (!out.empty()) out += "; ";
    out += line;
  }
  return out;
}

// Warnings once each, in the order they were first given (shared ancestors repeat them).
void deduplicate(std::vector<std::string>* warnings) {
  std::set<std::string> seen;
  std::vector<std::string> unique;
  for (auto& w : *warnings) {
    if (seen.insert(w).second) unique.push_back(std::move(w));
  }
  *warnings = std::move(unique);
}

GltfDocument load(const fs::path& path) {
  const Reporter report(path.string());
  std::string why;
  auto bytes = read_bytes(path, &why);
  if (!bytes) report.fail("", why);

  std::error_code ec;
  const fs::path folder = fs::weakly_canonical(fs::absolute(path, ec).parent_path(), ec);
  if (ec) report.fail("", "cannot resolve the file's folder: " + ec.message());

  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const bool starts_as_glb = bytes->size() >= 4 && read_u32(bytes->data()) == kGlbMagic;
  const bool binary = extension == ".glb" || (extension != ".gltf" && starts_as_glb);

  std::optional<GlbLayout> glb;
  const char* json_begin = reinterpret_cast<const char*>(bytes->data());
  std::size_t json_length = bytes->size();
  if (binary) {
    glb = parse_glb(report, *bytes);
    json_begin += glb->json_offset;
    json_length = glb->json_length;
  }

  // tinygltf converts extras and extensions recursively: bound the nesting before it sees them.
  if (auto why = json_depth_problem(std::string_view(json_begin, json_length)))
    report.fail("", *why);
  auto source = std::make_shared<GltfSource>();
  try {
    source->json = Json::parse(json_begin, json_begin + json_length);
  } catch (const Json::exception& e) {  // a syntax error, or a number beyond double (1e400)
    report.fail("", "invalid JSON: " + json_error_text(e.what()));
  }
  const Json& root = source->json;
  if (!root.is_object()) report.fail("", "invalid JSON: the top level is not an object");
  {
    const auto asset = root.find("asset");
    if (asset == root.end() || !asset->is_object()) report.fail("asset", "missing");
    const auto version = asset->find("version");
    if (version == asset->end() || !version->is_string()) report.fail("asset.version", "missing");
    const std::string v = version->get<std::string>();
    if (v.rfind("2.", 0) != 0) report.fail("asset.version", in_quotes(v) + " (expected 2.x)");
  }
  if (const Json* required = array_member(report, root, "extensionsRequired")) {
    for (const auto& name : *required) {
      if (name.is_string() && name.get<std::string>() == "EXT_meshopt_compression") {
        report.fail("extensionsRequired", "EXT_meshopt_compression is not supported");
      }
    }
  }

  GltfDocument doc;
  doc.path = path;
  source->files.push_back(path);
  const std::vector<BufferPlan> buffers =
      check_buffers(report, root, folder, glb ? &*glb : nullptr);
  for (const auto& plan : buffers) {
    if (plan.file) source->files.push_back(*plan.file);
  }
  check_buffer_views(report, root, buffers);
  // tinygltf reports these without saying which accessor.
  if (const Json* accessors = array_member(report, root, "accessors")) {
    for (std::size_t i = 0; i < accessors->size(); ++i) {
      const std::string element = indexed("accessors", i);
      const Json& accessor = (*accessors)[i];
      if (!accessor.is_object()) report.fail(element, "not an object");
      (void)unsigned_member(report, accessor, element, "count", std::nullopt);
      (void)unsigned_member(report, accessor, element, "componentType", std::nullopt);
      if (accessor.contains("bufferView")) {
        (void)unsigned_member(report, accessor, element, "bufferView", std::nullopt);
      }
      if (accessor.contains("byteOffset")) {
        (void)unsigned_member(report, accessor, element, "byteOffset", std::nullopt);
      }
      const auto type = accessor.find("type");
      if (type == accessor.end() || !type->is_string()) {
        report.fail(element + ".type", "missing or not a string");
      }
    }
  }
  // tinygltf silently ignores malformed children and TRS next to a matrix, so these are checked
  // on the JSON.
  if (const Json* nodes = array_member(report, root, "nodes")) {
    for (std::size_t i = 0; i < nodes->size(); ++i) {
      const Json& node = (*nodes)[i];
      if (!node.is_object()) report.fail(indexed("nodes", i), "not an object");
      if (const auto children = node.find("children"); children != node.end()) {
        const std::string element = indexed("nodes", i) + ".children";
        if (!children->is_array()) report.fail(element, "not an array");
        for (const Json& child : *children) {
          if (!child.is_number_integer()) report.fail(element, "holds a non-integer");
        }
      }
      if (node.contains("matrix") &&
          (node.contains("translation") || node.contains("rotation") || node.contains("scale"))) {
        report.fail(indexed("nodes", i), "has both `matrix` and translation/rotation/scale");
      }
    }
  }
  check_images(report, root, folder, &source->files, &doc.warnings);

  tinygltf::Model model;
  {
    tinygltf::TinyGLTF loader;
    Confinement confinement{folder};
    loader.SetFsCallbacks(tinygltf::FsCallbacks{&confined_exists, &confined_expand, &confined_read,
                                                &refuse_write, &confinement});
    const Json* images = root.contains("images") ? &root["images"] : nullptr;
    source->external_images.resize(images ? images->size() : 0);
    loader.SetImageLoader(&keep_image_bytes, &source->external_images);
    std::string err, warn;
    const std::string base_dir = folder.string();
    bool ok;
    if (binary) {
      ok = loader.LoadBinaryFromMemory(&model, &err, &warn, bytes->data(),
                                       static_cast<unsigned int>(glb->length), base_dir);
    } else {
      ok = loader.LoadASCIIFromString(&model, &err, &warn, json_begin,
                                      static_cast<unsigned int>(json_length), base_dir);
    }
    if (!ok)
      report.fail("", "tinygltf: " + (err.empty() ? std::string("cannot parse") : condense(err)));
    // tinygltf reports the optional skin.inverseBindMatrices as missing; that is not a problem.
    const std::string noise = "'inverseBindMatrices' property is missing in Skin.";
    for (auto at = err.find(noise); at != std::string::npos; at = err.find(noise)) {
      err.erase(at, noise.size());
    }
    if (!condense(err).empty()) doc.warnings.push_back("tinygltf: " + condense(err));
    if (!warn.empty()) doc.warnings.push_back("tinygltf: " + condense(warn));
  }
  if (model.buffers.size() != buffers.size())
    report.fail("buffers", "not all buffers could be read");
  for (std::size_t i = 0; i < buffers.size(); ++i) {
    if (model.buffers[i].data.size() < buffers[i].byte_length) {
      report.fail(indexed("buffers", i), "decoded " + std::to_string(model.buffers[i].data.size()) +
                                             " bytes, byteLength is " +
                                             std::to_string(buffers[i].byte_length));
    }
  }
  for (std::size_t i = 0; i < model.bufferViews.size(); ++i) {
    const auto& view = model.bufferViews[i];
    // Already checked against the JSON; this guards the bytes actually decoded.
    if (view.buffer < 0 || static_cast<std::size_t>(view.buffer) >= model.buffers.size() ||
        view.byteOffset + view.byteLength >
            model.buffers[static_cast<std::size_t>(view.buffer)].data.size()) {
      report.fail(indexed("bufferViews", i), "out of range of its buffer");
    }
  }
  for (std::size_t i = 0; i < model.accessors.size(); ++i) check_accessor(report, model, i);

  const Hierarchy hierarchy = check_hierarchy(report, model);
  load_skins(report, model, hierarchy, &doc);
  load_animations(report, model, &doc);

  if (model.skins.empty()) {
    std::vector<int> animated;
    for (const Clip& clip : doc.clips) {
      for (const Track& track : clip.tracks) animated.push_back(track.node);
    }
    if (!animated.empty()) {
      auto [members, roots] = close_over_ancestors(hierarchy, animated);
      Skeleton s = build_skeleton(report, model, hierarchy, members, roots, &doc.warnings);
      s.name = "nodes";
      for (int node : animated) s.in_skin[static_cast<std::size_t>(s.find_node(node))] = 1;
      doc.skeletons.push_back(std::move(s));
    }
  }

  for (std::size_t i = 0; i < buffers.size(); ++i) {
    Bytes& data = model.buffers[i].data;
    data.resize(static_cast<std::size_t>(buffers[i].byte_length));
    source->buffers.push_back(std::move(data));
  }
  doc.source = std::move(source);
  deduplicate(&doc.warnings);
  return doc;
}

// ---------------------------------------------------------------------------------------------
// Selection

Result<int> find_by_name(const GltfDocument& doc, const std::vector<std::string>& names,
                         const std::string& wanted, const char* kind) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == wanted) return static_cast<int>(i);
  }
  if (!wanted.empty() && wanted.size() < 10 &&
      std::all_of(wanted.begin(), wanted.end(), [](unsigned char c) { return std::isdigit(c); })) {
    const int index = std::stoi(wanted);
    if (index < static_cast<int>(names.size())) return index;
  }
  std::string available;
  for (const auto& name : names) available += (available.empty() ? "" : ", ") + in_quotes(name);
  if (names.empty()) {
    available = std::string("none: the file has no ") + kind + "s";
  } else {
    available += ", 0.." + std::to_string(names.size() - 1);
  }
  return Error{one_line(doc.path.string() + ": unknown " + kind + " " + in_quotes(wanted) +
                        " (available: " + available + ")")};
}

}  // namespace

Result<GltfDocument> load_gltf(const fs::path& path) {
  return guarded(path, [&]() -> Result<GltfDocument> { return load(path); });
}

Result<int> GltfDocument::find_skeleton(const std::string& name_or_index) const {
  std::vector<std::string> names;
  for (const auto& s : skeletons) names.push_back(s.name);
  return find_by_name(*this, names, name_or_index, "skin");
}

Result<int> GltfDocument::choose_skeleton(const std::string& name_or_index) const {
  if (skeletons.empty()) return Error{path.string() + ": no skins and no animated nodes"};
  return name_or_index.empty() ? 0 : find_skeleton(name_or_index);
}

Result<int> GltfDocument::find_clip(const std::string& name_or_index) const {
  std::vector<std::string> names;
  for (const auto& c : clips) names.push_back(c.name);
  return find_by_name(*this, names, name_or_index, "clip");
}

}  // namespace ikg
