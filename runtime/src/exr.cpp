// OpenEXR animation textures and heightfields. The only file that includes OpenEXR headers.
#include "ikg/runtime/exr.h"

#include <ImfChannelList.h>
#include <ImfCompression.h>
#include <ImfFloatAttribute.h>
#include <ImfFloatVectorAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfIntAttribute.h>
#include <ImfLineOrder.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>
#include <ImfStringVectorAttribute.h>
#include <ImfVecAttribute.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <fstream>
#include <string>
#include <system_error>

#include "ikg/runtime/atomic_file.h"
#include "ikg/runtime/forward_kinematics.h"

namespace ikg {

namespace fs = std::filesystem;

namespace {

constexpr const char* kLayoutVersion = "ikg.layoutVersion";
constexpr const char* kFps = "ikg.fps";
constexpr const char* kFrameCount = "ikg.frameCount";
constexpr const char* kJointCount = "ikg.jointCount";
constexpr const char* kJointNames = "ikg.jointNames";
constexpr const char* kFrameTimes = "ikg.frameTimes";
constexpr const char* kClip = "ikg.clip";
constexpr const char* kChannels[4] = {"R", "G", "B", "A"};

constexpr const char* kHeightOrigin = "ikg.heightfield.origin";
constexpr const char* kHeightSize = "ikg.heightfield.size";
constexpr const char* kHeightScale = "ikg.heightfield.scale";
constexpr const char* kHeightOffset = "ikg.heightfield.offset";
// With several channels, the first of these present is the height.
constexpr const char* kHeightChannels[3] = {"height", "Y", "R"};
constexpr const char* kHeightWriteChannel = "Y";

// OpenEXR's messages may span lines; the user gets one.
std::string one_line(std::string text) {
  for (char& c : text)
    if (c == '\n' || c == '\r') c = ' ';
  while (!text.empty() && (text.back() == ' ' || text.back() == '.')) text.pop_back();
  return text;
}

Error fail(const fs::path& path, const std::string& why) {
  return Error{path.string() + ": " + why};
}

template <class A>
const A* find_attribute(const Imf::Header& header, const char* name) {
  return header.findTypedAttribute<A>(name);
}

// 2^28 texels (1 GiB of floats) is far beyond any terrain a walk needs or any texture a bake
// writes (check_frame_budget: 3 * 2^26); a larger data window is a damaged header rather than a
// request to allocate it.
constexpr long long kMaxTexels = 1LL << 28;

// The bytes of a file read front to back, never past its end.
class ByteReader {
 public:
  ByteReader(const fs::path& path, std::uint64_t size) : in_(path, std::ios::binary), size_(size) {}
  bool good() const { return static_cast<bool>(in_); }
  std::uint64_t left() const { return size_ - at_; }

  bool read(void* out, std::uint64_t n) {
    if (n > left() || !in_.read(static_cast<char*>(out), static_cast<std::streamsize>(n)))
      return false;
    at_ += n;
    return true;
  }
  bool skip(std::uint64_t n) {
    if (n > left() || !in_.seekg(static_cast<std::streamoff>(n), std::ios::cur)) return false;
    at_ += n;
    return true;
  }
  // Little-endian, as every EXR number is.
  bool read_u32(std::uint32_t& out) {
    unsigned char b[4];
    if (!read(b, 4)) return false;
    out = b[0] | (b[1] << 8) | (b[2] << 16) | (std::uint32_t{b[3]} << 24);
    return true;
  }
  // A name ended by a NUL, at most `longest` bytes before it.
  bool read_name(std::string& out, std::size_t longest) {
    out.clear();
    for (char c; read(&c, 1);) {
      if (c == '\0') return true;
      if (out.size() == longest) return false;
      out += c;
    }
    return false;
  }

 private:
  std::ifstream in_;
  std::uint64_t size_ = 0, at_ = 0;
};

// What a part's header claims about its chunks.
struct PartClaims {
  bool has_window = false;
  std::int32_t window[4] = {};  // min.x, min.y, max.x, max.y
  int compression = -1;
  std::uint32_t tile_x = 0, tile_y = 0;
  bool has_chunk_count = false;
  std::int32_t chunk_count = 0;
  bool tiled = false;
};

// Scan lines per chunk of each compression (OpenEXR's enum order), for the offset table's length.
int lines_per_chunk(int compression) {
  static constexpr int lines[] = {1, 1, 1, 16, 32, 16, 32, 32, 32, 256};
  return compression >= 0 && compression < 10 ? lines[compression] : 256;
}

// The fewest chunks a part can have: level 0 of a tiled part, or every chunk of scan lines.
long long fewest_chunks(const PartClaims& part, long long width, long long height) {
  if (part.has_chunk_count) return part.chunk_count;
  if (part.tiled)
    return part.tile_x && part.tile_y ? ((width + part.tile_x - 1) / part.tile_x) *
                                            ((height + part.tile_y - 1) / part.tile_y)
                                      : 0;
  return (height + lines_per_chunk(part.compression) - 1) / lines_per_chunk(part.compression);
}

// OpenEXR allocates what a header claims before checking the claim against the file: a string
// attribute of a few bytes claiming 2 GB cost 2 GB and 8 s before it failed. The claims are checked
// here first, from the file layout: a magic number and a version word, then per part a list of
// attributes (name NUL, type NUL, int32 size, value) ended by an empty name (multi-part files end
// the list of parts with one more), then the chunk offset tables, 8 bytes per chunk. What is not
// checked here OpenEXR checks itself.
Status check_header_claims(const fs::path& path) {
  std::error_code ec;
  const std::uint64_t size = fs::file_size(path, ec);
  if (ec) return fail(path, "cannot read: " + ec.message());
  ByteReader in(path, size);
  std::uint32_t magic = 0, version = 0;
  if (!in.good()) return fail(path, "cannot read: cannot open the file");
  if (!in.read_u32(magic) || magic != 20000630u || !in.read_u32(version))
    return fail(path, "cannot read: not an OpenEXR file (no magic number)");
  const bool multipart = version & 0x1000;
  const std::size_t longest_name = version & 0x400 ? 255 : 31;
  const auto past_end = [&](const std::string& what) {
    return fail(path, what + ", past the end of the file (" + std::to_string(size) + " bytes)");
  };
  const Error bad_name = fail(path, "header: a name longer than " + std::to_string(longest_name) +
                                        " bytes, or cut off by the end of the file");

  std::vector<PartClaims> parts;
  for (std::string name, type;;) {  // one part's header per pass
    if (!in.read_name(name, longest_name)) return bad_name;
    if (name.empty()) break;  // the end of a multi-part file's headers (or an empty header)
    PartClaims& part = parts.emplace_back();
    part.tiled = !multipart && (version & 0x200);
    while (!name.empty()) {
      std::uint32_t claimed = 0;
      if (!in.read_name(type, longest_name)) return bad_name;
      if (!in.read_u32(claimed)) return past_end(name + ": the attribute's size");
      if (claimed > 0x7fffffffu) return fail(path, name + ": a negative attribute size");
      if (claimed > in.left())
        return past_end(name + ": a " + type + " attribute of " + std::to_string(claimed) +
                        " bytes");
      unsigned char value[16];
      const bool small = claimed <= sizeof value;
      if (small ? !in.read(value, claimed) : !in.skip(claimed)) return past_end(name);
      const auto i32 = [&](int at) {
        return static_cast<std::int32_t>(value[at] | (value[at + 1] << 8) | (value[at + 2] << 16) |
                                         (std::uint32_t{value[at + 3]} << 24));
      };
      if (name == "dataWindow" && type == "box2i" && claimed == 16) {
        part.has_window = true;
        for (int k = 0; k < 4; ++k) part.window[k] = i32(4 * k);
      } else if (name == "compression" && type == "compression" && claimed == 1) {
        part.compression = value[0];
      } else if (name == "tiles" && type == "tiledesc" && claimed == 9) {
        part.tile_x = static_cast<std::uint32_t>(i32(0));
        part.tile_y = static_cast<std::uint32_t>(i32(4));
      } else if (name == "chunkCount" && type == "int" && claimed == 4) {
        part.has_chunk_count = true;
        part.chunk_count = i32(0);
      } else if (name == "type" && type == "string" && small) {
        const std::string kind(reinterpret_cast<const char*>(value), claimed);
        part.tiled = kind == "tiledimage" || kind == "deeptile";
      }
      if (!in.read_name(name, longest_name)) return bad_name;
    }
    if (!multipart) break;
  }

  long long chunks = 0;
  for (const PartClaims& part : parts) {
    if (!part.has_window) continue;
    const long long width = static_cast<long long>(part.window[2]) - part.window[0] + 1;
    const long long height = static_cast<long long>(part.window[3]) - part.window[1] + 1;
    if (width < 1 || height < 1) continue;  // OpenEXR names it
    const std::string texels = std::to_string(width) + "x" + std::to_string(height) + " texels";
    if (width * height > kMaxTexels) return fail(path, "dataWindow: " + texels + " is too large");
    chunks += std::max(0LL, fewest_chunks(part, width, height));
    if (static_cast<std::uint64_t>(chunks) * 8 > in.left())
      return past_end("dataWindow: " + texels + " need an offset table of " +
                      std::to_string(chunks) + " chunks");
  }
  return Ok{};
}

}  // namespace

Eigen::Matrix<float, 3, 4> AnimationTexture::matrix(int frame, int joint) const {
  Eigen::Matrix<float, 3, 4> m;
  const float* row = texels.data() + (static_cast<std::size_t>(frame) * width() + 3 * joint) * 4;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = row[r * 4 + c];
  return m;
}

Status write_animation_texture(const fs::path& path, const Skeleton& skeleton,
                               std::span<const float> times, std::span<const Transform> frames,
                               float fps, std::string_view clip_name) {
  const int joints = skeleton.joint_count();
  const int frame_count = static_cast<int>(times.size());
  if (joints == 0) return fail(path, "the skeleton has no joints");
  if (frame_count == 0) return fail(path, "no frames to write");
  if (frames.size() != static_cast<std::size_t>(frame_count) * joints)
    return fail(path, std::to_string(frames.size()) + " transforms for " +
                          std::to_string(frame_count) + " frames of " + std::to_string(joints) +
                          " joints");
  if (!(fps > 0.0f) || !std::isfinite(fps))
    return fail(path, "fps " + std::to_string(fps) + " is not positive");
  if (skeleton.inverse_bind.size() != static_cast<std::size_t>(joints))
    return fail(path, "the skeleton has no inverse bind matrix per joint");

  const int width = 3 * joints;
  std::vector<float> texels(static_cast<std::size_t>(width) * frame_count * 4);
  std::vector<Mat4> model(joints);
  for (int f = 0; f < frame_count; ++f) {
    local_to_model(skeleton, frames.subspan(static_cast<std::size_t>(f) * joints, joints), model);
    for (int j = 0; j < joints; ++j) {
      const Mat4 skin = model[j] * skeleton.inverse_bind[j];
      float* out = texels.data() + (static_cast<std::size_t>(f) * width + 3 * j) * 4;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) out[r * 4 + c] = skin(r, c);
    }
  }
  for (float v : texels)
    if (!std::isfinite(v)) return fail(path, "a skinning matrix is not finite");

  std::error_code ec;
  const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  if (!fs::is_directory(folder, ec))
    return fail(path, "cannot write: no folder " + folder.string());
  PendingFile pending(path);
  try {
    Imf::Header header(width, frame_count);
    header.compression() = Imf::ZIP_COMPRESSION;
    header.lineOrder() = Imf::INCREASING_Y;
    for (const char* name : kChannels) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    header.insert(kLayoutVersion, Imf::IntAttribute(animation_texture_layout_version));
    header.insert(kFps, Imf::FloatAttribute(fps));
    header.insert(kFrameCount, Imf::IntAttribute(frame_count));
    header.insert(kJointCount, Imf::IntAttribute(joints));
    header.insert(kJointNames, Imf::StringVectorAttribute(skeleton.names));
    header.insert(kFrameTimes,
                  Imf::FloatVectorAttribute(std::vector<float>(times.begin(), times.end())));
    header.insert(kClip, Imf::StringAttribute(std::string(clip_name)));

    Imf::FrameBuffer buffer;
    const std::size_t x_stride = 4 * sizeof(float), y_stride = x_stride * width;
    for (int c = 0; c < 4; ++c)
      buffer.insert(kChannels[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(texels.data() + c),
                                             x_stride, y_stride));
    Imf::OutputFile file(pending.temp().string().c_str(), header);
    file.setFrameBuffer(buffer);
    file.writePixels(frame_count);
  } catch (const std::exception& e) {
    return pending.failed(one_line(e.what()));
  }
  return pending.commit();
}

Result<AnimationTexture> read_animation_texture(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return fail(path, "no such file");
  if (Status claims = check_header_claims(path); !claims) return claims.error();
  try {
    Imf::InputFile file(path.string().c_str());
    const Imf::Header& header = file.header();
    AnimationTexture texture;
    const auto* version = find_attribute<Imf::IntAttribute>(header, kLayoutVersion);
    if (!version)
      return fail(path,
                  std::string("not an ikgraph animation texture (no ") + kLayoutVersion + ")");
    texture.layout_version = version->value();
    if (texture.layout_version != animation_texture_layout_version)
      return fail(path, std::string(kLayoutVersion) + ": " +
                            std::to_string(texture.layout_version) +
                            " is not supported (this reader knows " +
                            std::to_string(animation_texture_layout_version) + ")");
    const auto* fps = find_attribute<Imf::FloatAttribute>(header, kFps);
    const auto* frames = find_attribute<Imf::IntAttribute>(header, kFrameCount);
    const auto* joints = find_attribute<Imf::IntAttribute>(header, kJointCount);
    const auto* names = find_attribute<Imf::StringVectorAttribute>(header, kJointNames);
    const auto* times = find_attribute<Imf::FloatVectorAttribute>(header, kFrameTimes);
    const auto* clip = find_attribute<Imf::StringAttribute>(header, kClip);
    for (auto [present, name] : {std::pair{fps != nullptr, kFps},
                                 {frames != nullptr, kFrameCount},
                                 {joints != nullptr, kJointCount},
                                 {names != nullptr, kJointNames},
                                 {times != nullptr, kFrameTimes}})
      if (!present) return fail(path, std::string(name) + ": missing");
    texture.fps = fps->value();
    texture.joint_names = names->value();
    texture.times = times->value();
    if (clip) texture.clip = clip->value();
    if (joints->value() != texture.joint_count())
      return fail(path, std::string(kJointNames) + ": " + std::to_string(texture.joint_count()) +
                            " names for " + kJointCount + " " + std::to_string(joints->value()));
    if (frames->value() != texture.frame_count())
      return fail(path, std::string(kFrameTimes) + ": " + std::to_string(texture.frame_count()) +
                            " times for " + kFrameCount + " " + std::to_string(frames->value()));
    const Imath::Box2i window = header.dataWindow();
    const int width = window.max.x - window.min.x + 1, height = window.max.y - window.min.y + 1;
    if (texture.joint_count() == 0 || width != texture.width() || height != texture.height())
      return fail(path, "dataWindow: " + std::to_string(width) + "x" + std::to_string(height) +
                            " texels, expected " + std::to_string(texture.width()) + "x" +
                            std::to_string(texture.height()) + " (3 per joint, one row per frame)");
    for (const char* name : kChannels) {
      const Imf::Channel* channel = header.channels().findChannel(name);
      if (!channel || channel->type != Imf::FLOAT)
        return fail(path, std::string("channels.") + name + ": missing or not 32-bit float");
    }
    texture.texels.assign(static_cast<std::size_t>(width) * height * 4, 0.0f);
    Imf::FrameBuffer buffer;
    const std::size_t x_stride = 4 * sizeof(float), y_stride = x_stride * width;
    // Slices are addressed from the data window's origin.
    char* base = reinterpret_cast<char*>(texture.texels.data()) -
                 static_cast<std::ptrdiff_t>(window.min.x) * x_stride -
                 static_cast<std::ptrdiff_t>(window.min.y) * y_stride;
    for (int c = 0; c < 4; ++c)
      buffer.insert(kChannels[c],
                    Imf::Slice(Imf::FLOAT, base + c * sizeof(float), x_stride, y_stride));
    file.setFrameBuffer(buffer);
    file.readPixels(window.min.y, window.max.y);
    return texture;
  } catch (const std::exception& e) {
    return fail(path, "cannot read: " + one_line(e.what()));
  }
}

namespace {

// An attribute of the expected type, or an error when one of that name has another type.
template <class A>
Status typed_attribute(const fs::path& path, const Imf::Header& header, const char* name,
                       const char* type_name, const A*& out) {
  out = nullptr;
  const auto it = header.find(name);
  if (it == header.end()) return Ok{};
  out = dynamic_cast<const A*>(&it.attribute());
  if (out == nullptr)
    return fail(path, std::string(name) + ": a " + it.attribute().typeName() +
                          " attribute, expected " + type_name);
  return Ok{};
}

}  // namespace

Result<Heightfield> read_heightfield(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return fail(path, "no such file");
  if (Status claims = check_header_claims(path); !claims) return claims.error();
  try {
    Imf::InputFile file(path.string().c_str());
    const Imf::Header& header = file.header();
    const Imf::ChannelList& channels = header.channels();
    std::vector<std::string> names;
    for (auto it = channels.begin(); it != channels.end(); ++it) names.emplace_back(it.name());
    std::string chosen;
    if (names.size() == 1) {
      chosen = names[0];
    } else {
      for (const char* candidate : kHeightChannels) {
        if (channels.findChannel(candidate) != nullptr) {
          chosen = candidate;
          break;
        }
      }
    }
    if (chosen.empty()) {
      std::string listed;
      for (const std::string& n : names) listed += (listed.empty() ? "" : ", ") + n;
      return fail(path, "channels: " + std::to_string(names.size()) + " channels (" +
                            (listed.empty() ? std::string("none") : listed) +
                            ") and none named height, Y or R: a heightfield has one float channel");
    }
    const Imf::Channel& channel = *channels.findChannel(chosen);
    if (channel.type != Imf::FLOAT && channel.type != Imf::HALF)
      return fail(path, "channels." + chosen + ": unsigned integer texels, expected float or half");
    if (channel.xSampling != 1 || channel.ySampling != 1)
      return fail(path, "channels." + chosen + ": subsampled, expected one value per texel");

    const Imath::Box2i window = header.dataWindow();
    const long long width = static_cast<long long>(window.max.x) - window.min.x + 1;
    const long long height = static_cast<long long>(window.max.y) - window.min.y + 1;
    if (width < 1 || height < 1)
      return fail(path, "dataWindow: " + std::to_string(width) + "x" + std::to_string(height) +
                            " texels (a heightfield needs at least one)");

    Heightfield field;
    field.width = static_cast<int>(width);
    field.height = static_cast<int>(height);
    field.size = Vec2(static_cast<float>(width - 1), static_cast<float>(height - 1));
    const Imf::V2fAttribute* origin = nullptr;
    const Imf::V2fAttribute* size = nullptr;
    const Imf::FloatAttribute* scale = nullptr;
    const Imf::FloatAttribute* offset = nullptr;
    for (Status s : {typed_attribute(path, header, kHeightOrigin, "v2f", origin),
                     typed_attribute(path, header, kHeightSize, "v2f", size),
                     typed_attribute(path, header, kHeightScale, "float", scale),
                     typed_attribute(path, header, kHeightOffset, "float", offset)})
      if (!s) return s.error();
    if (origin) field.origin = Vec2(origin->value().x, origin->value().y);
    if (size) field.size = Vec2(size->value().x, size->value().y);
    if (scale) field.scale = scale->value();
    if (offset) field.offset = offset->value();

    field.heights.assign(static_cast<std::size_t>(width * height), 0.0f);
    Imf::FrameBuffer buffer;
    const std::size_t x_stride = sizeof(float),
                      y_stride = x_stride * static_cast<std::size_t>(width);
    // Slices are addressed from the data window's origin.
    char* base = reinterpret_cast<char*>(field.heights.data()) -
                 static_cast<std::ptrdiff_t>(window.min.x) * static_cast<std::ptrdiff_t>(x_stride) -
                 static_cast<std::ptrdiff_t>(window.min.y) * static_cast<std::ptrdiff_t>(y_stride);
    buffer.insert(chosen.c_str(), Imf::Slice(Imf::FLOAT, base, x_stride, y_stride));
    file.setFrameBuffer(buffer);
    file.readPixels(window.min.y, window.max.y);
    if (Status s = field.validate(); !s) return fail(path, s.error().message);
    return field;
  } catch (const std::exception& e) {
    return fail(path, "cannot read: " + one_line(e.what()));
  }
}

Status write_heightfield(const fs::path& path, const Heightfield& field) {
  if (Status s = field.validate(); !s) return fail(path, s.error().message);
  std::error_code ec;
  const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  if (!fs::is_directory(folder, ec))
    return fail(path, "cannot write: no folder " + folder.string());
  PendingFile pending(path);
  try {
    Imf::Header header(field.width, field.height);
    header.compression() = Imf::ZIP_COMPRESSION;
    header.lineOrder() = Imf::INCREASING_Y;
    header.channels().insert(kHeightWriteChannel, Imf::Channel(Imf::FLOAT));
    header.insert(kHeightOrigin, Imf::V2fAttribute(Imath::V2f(field.origin.x(), field.origin.y())));
    header.insert(kHeightSize, Imf::V2fAttribute(Imath::V2f(field.size.x(), field.size.y())));
    header.insert(kHeightScale, Imf::FloatAttribute(field.scale));
    header.insert(kHeightOffset, Imf::FloatAttribute(field.offset));
    Imf::FrameBuffer buffer;
    const std::size_t x_stride = sizeof(float), y_stride = x_stride * field.width;
    // OpenEXR reads through a non-const pointer but does not write to the slice when writing.
    buffer.insert(
        kHeightWriteChannel,
        Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(field.heights.data())),
                   x_stride, y_stride));
    Imf::OutputFile file(pending.temp().string().c_str(), header);
    file.setFrameBuffer(buffer);
    file.writePixels(field.height);
  } catch (const std::exception& e) {
    return pending.failed(one_line(e.what()));
  }
  return pending.commit();
}

}  // namespace ikg
