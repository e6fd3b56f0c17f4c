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

#include <cmath>
#include <exception>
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

Error fail(const fs::path& path, const std::string& why) { return Error{path.string() + ": " + why}; }

template <class A>
const A* find_attribute(const Imf::Header& header, const char* name) {
  return header.findTypedAttribute<A>(name);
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
  if (!fs::is_directory(folder, ec)) return fail(path, "cannot write: no folder " + folder.string());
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
    header.insert(kFrameTimes, Imf::FloatVectorAttribute(std::vector<float>(times.begin(), times.end())));
    header.insert(kClip, Imf::StringAttribute(std::string(clip_name)));

    Imf::FrameBuffer buffer;
    const std::size_t x_stride = 4 * sizeof(float), y_stride = x_stride * width;
    for (int c = 0; c < 4; ++c)
      buffer.insert(kChannels[c],
                    Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(texels.data() + c), x_stride, y_stride));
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
  try {
    Imf::InputFile file(path.string().c_str());
    const Imf::Header& header = file.header();
    AnimationTexture texture;
    const auto* version = find_attribute<Imf::IntAttribute>(header, kLayoutVersion);
    if (!version) return fail(path, std::string("not an ikgraph animation texture (no ") + kLayoutVersion + ")");
    texture.layout_version = version->value();
    if (texture.layout_version != animation_texture_layout_version)
      return fail(path, std::string(kLayoutVersion) + ": " + std::to_string(texture.layout_version) +
                            " is not supported (this reader knows " +
                            std::to_string(animation_texture_layout_version) + ")");
    const auto* fps = find_attribute<Imf::FloatAttribute>(header, kFps);
    const auto* frames = find_attribute<Imf::IntAttribute>(header, kFrameCount);
    const auto* joints = find_attribute<Imf::IntAttribute>(header, kJointCount);
    const auto* names = find_attribute<Imf::StringVectorAttribute>(header, kJointNames);
    const auto* times = find_attribute<Imf::FloatVectorAttribute>(header, kFrameTimes);
    const auto* clip = find_attribute<Imf::StringAttribute>(header, kClip);
    for (auto [present, name] : {std::pair{fps != nullptr, kFps}, {frames != nullptr, kFrameCount},
                                 {joints != nullptr, kJointCount}, {names != nullptr, kJointNames},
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
      buffer.insert(kChannels[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), x_stride, y_stride));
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
      return fail(path, "channels: " + std::to_string(names.size()) +
                            " channels (" + (listed.empty() ? std::string("none") : listed) +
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
    // 2^28 texels (1 GiB of floats) is far beyond any terrain a walk needs; a larger window is a
    // damaged header rather than a request to allocate it.
    if (width * height > (1LL << 28))
      return fail(path, "dataWindow: " + std::to_string(width) + "x" + std::to_string(height) +
                            " texels is too large for a heightfield");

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
    const std::size_t x_stride = sizeof(float), y_stride = x_stride * static_cast<std::size_t>(width);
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
  if (!fs::is_directory(folder, ec)) return fail(path, "cannot write: no folder " + folder.string());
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
    buffer.insert(kHeightWriteChannel,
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
