// OpenEXR animation textures and heightfields, through OpenEXRCore's C API: a plain C library on
// zlib, where OpenEXR's C++ stack (libOpenEXR, Iex, IlmThread, Imath) made every ikgraph start
// resolve twice the symbols (`ikgraph --version`: 4,546 symbol relocations, 2,440 without it).
// The only file that includes OpenEXR headers.
#include "ikg/runtime/exr.h"

#include <openexr.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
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

// OpenEXR's messages may span lines, and names quoted from a damaged header hold any byte; the
// user gets one line.
std::string one_line(std::string text) {
  for (char& c : text)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = ' ';
  while (!text.empty() && (text.back() == ' ' || text.back() == '.')) text.pop_back();
  return text;
}

Error fail(const fs::path& path, const std::string& why) {
  return Error{path.string() + ": " + one_line(why)};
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

// OpenEXRCore's default error handler prints to stderr. This one keeps the last message of this
// thread (bakes write textures on several threads at once) with its code, for the one line.
struct CoreMessage {
  exr_result_t code = EXR_ERR_SUCCESS;
  std::string text;
};
thread_local CoreMessage core_message;

void keep_message(exr_const_context_t, exr_result_t code, const char* text) {
  core_message = {code, text ? text : ""};
}

// What a failed call returned, in words: the message reported with its code (a lookup that
// failed earlier reported another code), else the library's text for the code.
std::string core_failure(exr_result_t code) {
  if (core_message.code == code && !core_message.text.empty()) return one_line(core_message.text);
  return one_line(exr_get_default_error_message(code));
}

exr_context_initializer_t core_initializer() {
  exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
  init.error_handler_fn = keep_message;
  return init;
}

// A context, finished (its file closed, its memory freed) when it goes.
struct CoreContext {
  exr_context_t ctx = nullptr;
  CoreContext() = default;
  CoreContext(const CoreContext&) = delete;
  CoreContext& operator=(const CoreContext&) = delete;
  ~CoreContext() {
    if (ctx) exr_finish(&ctx);
  }
};

// The attribute `name` of part 0 if it has type `type`; null when absent or of another type.
const exr_attribute_t* find_attribute(exr_const_context_t ctx, const char* name,
                                      exr_attribute_type_t type) {
  const exr_attribute_t* attr = nullptr;
  if (exr_get_attribute_by_name(ctx, 0, name, &attr) != EXR_ERR_SUCCESS || !attr) return nullptr;
  return attr->type == type ? attr : nullptr;
}

std::string text_of(const exr_attr_string_t& s) {
  return s.str ? std::string(s.str, static_cast<std::size_t>(std::max(0, s.length))) : "";
}

// A file opened for reading part 0: a scanline or tiled image (not deep), its data window.
struct ExrInput {
  CoreContext file;
  exr_storage_t storage = EXR_STORAGE_SCANLINE;
  exr_attr_box2i_t window{};
  long long width = 0, height = 0;
};

Status open_exr(const fs::path& path, ExrInput& in) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return fail(path, "no such file");
  if (Status claims = check_header_claims(path); !claims) return claims.error();
  const exr_context_initializer_t init = core_initializer();
  exr_result_t rv = exr_start_read(&in.file.ctx, path.string().c_str(), &init);
  if (rv == EXR_ERR_SUCCESS) rv = exr_get_storage(in.file.ctx, 0, &in.storage);
  if (rv == EXR_ERR_SUCCESS) rv = exr_get_data_window(in.file.ctx, 0, &in.window);
  if (rv != EXR_ERR_SUCCESS) return fail(path, "cannot read: " + core_failure(rv));
  if (in.storage != EXR_STORAGE_SCANLINE && in.storage != EXR_STORAGE_TILED)
    return fail(path, "cannot read: deep data, expected a scanline or tiled image");
  in.width = static_cast<long long>(in.window.max.x) - in.window.min.x + 1;
  in.height = static_cast<long long>(in.window.max.y) - in.window.min.y + 1;
  return Ok{};
}

// Where the texels of one channel go: 32-bit floats (half ones are converted), `stride` floats
// apart, rows of `width` texels, the data window's min at `first`.
struct ChannelTarget {
  const char* name;
  float* first;
  int stride;
};

// Decodes every chunk of level 0 into `targets`; the file's other channels are skipped.
Status decode_channels(const fs::path& path, const ExrInput& in,
                       std::span<const ChannelTarget> targets) {
  const exr_const_context_t ctx = in.file.ctx;
  // The decoder takes a row's stride in bytes as an int32.
  for (const ChannelTarget& target : targets)
    if (in.width * target.stride * static_cast<long long>(sizeof(float)) > INT32_MAX)
      return fail(path, "dataWindow: rows of " + std::to_string(in.width) +
                            " texels are too wide to decode");
  // Each chunk with its place from the data window's min, worked out here: OpenEXR 3.1 gives a
  // tile's indices as its start.
  struct Placed {
    exr_chunk_info_t chunk;
    long long x0, y0;
  };
  std::vector<Placed> chunks;
  exr_result_t rv = EXR_ERR_SUCCESS;
  if (in.storage == EXR_STORAGE_SCANLINE) {
    int32_t lines = 0;
    rv = exr_get_scanlines_per_chunk(ctx, 0, &lines);
    for (long long y = 0; rv == EXR_ERR_SUCCESS && lines > 0 && y < in.height; y += lines) {
      Placed& placed = chunks.emplace_back(Placed{{}, 0, y});
      rv = exr_read_scanline_chunk_info(ctx, 0, static_cast<int>(in.window.min.y + y),
                                        &placed.chunk);
    }
  } else {
    int32_t level_w = 0, level_h = 0, tile_w = 0, tile_h = 0;
    rv = exr_get_level_sizes(ctx, 0, 0, 0, &level_w, &level_h);
    if (rv == EXR_ERR_SUCCESS) rv = exr_get_tile_sizes(ctx, 0, 0, 0, &tile_w, &tile_h);
    if (rv == EXR_ERR_SUCCESS && (tile_w < 1 || tile_h < 1)) rv = EXR_ERR_INVALID_ATTR;
    for (int ty = 0; rv == EXR_ERR_SUCCESS && ty < (level_h + tile_h - 1) / tile_h; ++ty) {
      for (int tx = 0; rv == EXR_ERR_SUCCESS && tx < (level_w + tile_w - 1) / tile_w; ++tx) {
        Placed& placed = chunks.emplace_back(
            Placed{{}, static_cast<long long>(tx) * tile_w, static_cast<long long>(ty) * tile_h});
        rv = exr_read_tile_chunk_info(ctx, 0, tx, ty, 0, 0, &placed.chunk);
      }
    }
  }
  if (rv != EXR_ERR_SUCCESS) return fail(path, "cannot read: " + core_failure(rv));

  exr_decode_pipeline_t decoder = EXR_DECODE_PIPELINE_INITIALIZER;
  std::vector<float> scratch;
  for (std::size_t i = 0; rv == EXR_ERR_SUCCESS && i < chunks.size(); ++i) {
    const auto& [chunk, x0, y0] = chunks[i];
    // The chunk's size comes from the file: refuse one outside the data window.
    if (chunk.width < 0 || chunk.height < 0 || x0 + chunk.width > in.width ||
        y0 + chunk.height > in.height) {
      exr_decoding_destroy(ctx, &decoder);
      return fail(path, "cannot read: chunk " + std::to_string(chunk.idx) +
                            " lies outside the data window");
    }
    rv = i == 0 ? exr_decoding_initialize(ctx, 0, &chunk, &decoder)
                : exr_decoding_update(ctx, 0, &chunk, &decoder);
    if (rv != EXR_ERR_SUCCESS) break;
    // Channels not wanted are decoded into a scratch chunk: OpenEXR 3.1's decoder can skip a
    // channel (no pointer), but crashed doing so while converting half texels to float.
    scratch.resize(static_cast<std::size_t>(chunk.width) * chunk.height);
    for (int c = 0; c < decoder.channel_count; ++c) {
      exr_coding_channel_info_t& channel = decoder.channels[c];
      const auto target = std::find_if(targets.begin(), targets.end(), [&](const auto& t) {
        return std::strcmp(channel.channel_name, t.name) == 0;
      });
      const bool wanted = target != targets.end();
      channel.user_data_type = EXR_PIXEL_FLOAT;
      channel.user_bytes_per_element = sizeof(float);
      channel.user_pixel_stride =
          (wanted ? target->stride : 1) * static_cast<int32_t>(sizeof(float));
      channel.user_line_stride =
          channel.user_pixel_stride * static_cast<int32_t>(wanted ? in.width : chunk.width);
      channel.decode_to_ptr = reinterpret_cast<uint8_t*>(
          wanted ? target->first + (y0 * in.width + x0) * target->stride : scratch.data());
    }
    if (i == 0) rv = exr_decoding_choose_default_routines(ctx, 0, &decoder);
    if (rv == EXR_ERR_SUCCESS) rv = exr_decoding_run(ctx, 0, &decoder);
  }
  exr_decoding_destroy(ctx, &decoder);
  if (rv != EXR_ERR_SUCCESS) return fail(path, "cannot read: " + core_failure(rv));
  return Ok{};
}

// Writes a scanline image of `channels.size()` FLOAT channels, interleaved in `texels` in that
// order, row-major: ZIP, increasing Y, data window = display window from (0, 0), and the
// attributes `describe` adds; nothing else (no dates), so the same input gives the same bytes.
// Written to a temporary name, renamed into place.
Status write_image(const fs::path& path, int width, int height,
                   std::span<const char* const> channels, const float* texels,
                   const std::function<exr_result_t(exr_context_t)>& describe) {
  std::error_code ec;
  const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  if (!fs::is_directory(folder, ec))
    return fail(path, "cannot write: no folder " + folder.string());
  PendingFile pending(path);
  exr_result_t rv = EXR_ERR_SUCCESS;
  {
    CoreContext file;
    const exr_context_initializer_t init = core_initializer();
    int part = 0;
    const auto ok = [&](exr_result_t result) { return (rv = result) == EXR_ERR_SUCCESS; };
    if (ok(exr_start_write(&file.ctx, pending.temp().string().c_str(), EXR_WRITE_FILE_DIRECTLY,
                           &init)) &&
        ok(exr_add_part(file.ctx, nullptr, EXR_STORAGE_SCANLINE, &part)) &&
        ok(exr_initialize_required_attr_simple(file.ctx, part, width, height,
                                               EXR_COMPRESSION_ZIP)) &&
        ok(exr_set_lineorder(file.ctx, part, EXR_LINEORDER_INCREASING_Y))) {
      for (const char* name : channels)
        if (!ok(exr_add_channel(file.ctx, part, name, EXR_PIXEL_FLOAT, EXR_PERCEPTUALLY_LOGARITHMIC,
                                1, 1)))
          break;
    }
    if (rv == EXR_ERR_SUCCESS && ok(describe(file.ctx)) && ok(exr_write_header(file.ctx))) {
      int32_t lines = 0;
      exr_encode_pipeline_t encoder = EXR_ENCODE_PIPELINE_INITIALIZER;
      if (ok(exr_get_scanlines_per_chunk(file.ctx, part, &lines)) && lines < 1)
        rv = EXR_ERR_INVALID_ATTR;
      const int32_t pixel_stride = static_cast<int32_t>(channels.size() * sizeof(float));
      for (int y = 0, first = 1; rv == EXR_ERR_SUCCESS && y < height; y += lines, first = 0) {
        exr_chunk_info_t chunk{};
        if (!ok(exr_write_scanline_chunk_info(file.ctx, part, y, &chunk)) ||
            !ok(first ? exr_encoding_initialize(file.ctx, part, &chunk, &encoder)
                      : exr_encoding_update(file.ctx, part, &chunk, &encoder)))
          break;
        for (int c = 0; c < encoder.channel_count; ++c) {
          exr_coding_channel_info_t& channel = encoder.channels[c];
          const auto at = std::find_if(channels.begin(), channels.end(), [&](const char* name) {
            return std::strcmp(name, channel.channel_name) == 0;
          });
          channel.user_data_type = EXR_PIXEL_FLOAT;
          channel.user_bytes_per_element = sizeof(float);
          channel.user_pixel_stride = pixel_stride;
          channel.user_line_stride = pixel_stride * width;
          channel.encode_from_ptr = reinterpret_cast<const uint8_t*>(
              texels + (static_cast<std::size_t>(chunk.start_y) * width) * channels.size() +
              (at - channels.begin()));
        }
        if (first && !ok(exr_encoding_choose_default_routines(file.ctx, part, &encoder))) break;
        ok(exr_encoding_run(file.ctx, part, &encoder));
      }
      exr_encoding_destroy(file.ctx, &encoder);
    }
    // Finishing writes the chunk offset table and closes the file.
    const exr_result_t finished = exr_finish(&file.ctx);
    file.ctx = nullptr;
    if (rv == EXR_ERR_SUCCESS) rv = finished;
  }
  if (rv != EXR_ERR_SUCCESS) return pending.failed(core_failure(rv));
  return pending.commit();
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
  // OpenEXRCore takes strings up to their first NUL: one inside a name would cut it short.
  const auto has_nul = [](std::string_view s) { return s.find('\0') != std::string_view::npos; };
  if (has_nul(clip_name))
    return fail(path, std::string(kClip) + ": the clip name holds a NUL byte");
  for (int j = 0; j < joints; ++j)
    if (has_nul(skeleton.names[j]))
      return fail(path, std::string(kJointNames) + ": joint " + std::to_string(j) +
                            "'s name holds a NUL byte");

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

  std::vector<const char*> names;
  for (const std::string& name : skeleton.names) names.push_back(name.c_str());
  const std::string clip(clip_name);
  return write_image(path, width, frame_count, kChannels, texels.data(), [&](exr_context_t ctx) {
    exr_result_t rv = exr_attr_set_int(ctx, 0, kLayoutVersion, animation_texture_layout_version);
    if (rv == EXR_ERR_SUCCESS) rv = exr_attr_set_float(ctx, 0, kFps, fps);
    if (rv == EXR_ERR_SUCCESS) rv = exr_attr_set_int(ctx, 0, kFrameCount, frame_count);
    if (rv == EXR_ERR_SUCCESS) rv = exr_attr_set_int(ctx, 0, kJointCount, joints);
    if (rv == EXR_ERR_SUCCESS)
      rv = exr_attr_set_string_vector(ctx, 0, kJointNames, joints, names.data());
    if (rv == EXR_ERR_SUCCESS)
      rv = exr_attr_set_float_vector(ctx, 0, kFrameTimes, frame_count, times.data());
    if (rv == EXR_ERR_SUCCESS) rv = exr_attr_set_string(ctx, 0, kClip, clip.c_str());
    return rv;
  });
}

Result<AnimationTexture> read_animation_texture(const fs::path& path) {
  ExrInput in;
  if (Status opened = open_exr(path, in); !opened) return opened.error();
  const exr_const_context_t ctx = in.file.ctx;
  AnimationTexture texture;
  const exr_attribute_t* version = find_attribute(ctx, kLayoutVersion, EXR_ATTR_INT);
  if (!version)
    return fail(path, std::string("not an ikgraph animation texture (no ") + kLayoutVersion + ")");
  texture.layout_version = version->i;
  if (texture.layout_version != animation_texture_layout_version)
    return fail(path, std::string(kLayoutVersion) + ": " + std::to_string(texture.layout_version) +
                          " is not supported (this reader knows " +
                          std::to_string(animation_texture_layout_version) + ")");
  const exr_attribute_t* fps = find_attribute(ctx, kFps, EXR_ATTR_FLOAT);
  const exr_attribute_t* frames = find_attribute(ctx, kFrameCount, EXR_ATTR_INT);
  const exr_attribute_t* joints = find_attribute(ctx, kJointCount, EXR_ATTR_INT);
  const exr_attribute_t* names = find_attribute(ctx, kJointNames, EXR_ATTR_STRING_VECTOR);
  const exr_attribute_t* times = find_attribute(ctx, kFrameTimes, EXR_ATTR_FLOAT_VECTOR);
  const exr_attribute_t* clip = find_attribute(ctx, kClip, EXR_ATTR_STRING);
  for (auto [present, name] : {std::pair{fps != nullptr, kFps},
                               {frames != nullptr, kFrameCount},
                               {joints != nullptr, kJointCount},
                               {names != nullptr, kJointNames},
                               {times != nullptr, kFrameTimes}})
    if (!present) return fail(path, std::string(name) + ": missing");
  texture.fps = fps->f;
  for (int i = 0; i < names->stringvector->n_strings; ++i)
    texture.joint_names.push_back(text_of(names->stringvector->strings[i]));
  const exr_attr_float_vector_t& stored_times = *times->floatvector;
  texture.times.assign(stored_times.arr, stored_times.arr + std::max(0, stored_times.length));
  if (clip) texture.clip = text_of(*clip->string);
  if (joints->i != texture.joint_count())
    return fail(path, std::string(kJointNames) + ": " + std::to_string(texture.joint_count()) +
                          " names for " + kJointCount + " " + std::to_string(joints->i));
  if (frames->i != texture.frame_count())
    return fail(path, std::string(kFrameTimes) + ": " + std::to_string(texture.frame_count()) +
                          " times for " + kFrameCount + " " + std::to_string(frames->i));
  if (texture.joint_count() == 0 || in.width != texture.width() || in.height != texture.height())
    return fail(path, "dataWindow: " + std::to_string(in.width) + "x" + std::to_string(in.height) +
                          " texels, expected " + std::to_string(texture.width()) + "x" +
                          std::to_string(texture.height()) + " (3 per joint, one row per frame)");
  const exr_attr_chlist_t* channels = nullptr;
  if (exr_result_t rv = exr_get_channels(ctx, 0, &channels); rv != EXR_ERR_SUCCESS)
    return fail(path, "cannot read: " + core_failure(rv));
  for (const char* name : kChannels) {
    const auto* entry =
        std::find_if(channels->entries, channels->entries + channels->num_channels,
                     [&](const exr_attr_chlist_entry_t& e) { return text_of(e.name) == name; });
    if (entry == channels->entries + channels->num_channels ||
        entry->pixel_type != EXR_PIXEL_FLOAT || entry->x_sampling != 1 || entry->y_sampling != 1)
      return fail(path,
                  std::string("channels.") + name + ": missing, not 32-bit float, or subsampled");
  }
  texture.texels.assign(static_cast<std::size_t>(in.width * in.height) * 4, 0.0f);
  ChannelTarget targets[4];
  for (int c = 0; c < 4; ++c) targets[c] = {kChannels[c], texture.texels.data() + c, 4};
  if (Status decoded = decode_channels(path, in, targets); !decoded) return decoded.error();
  return texture;
}

namespace {

// The attribute `name` if present; an error when it is of another type than `type`.
Status typed_attribute(const fs::path& path, exr_const_context_t ctx, const char* name,
                       exr_attribute_type_t type, const char* type_name,
                       const exr_attribute_t*& out) {
  out = nullptr;
  const exr_attribute_t* attr = nullptr;
  if (exr_get_attribute_by_name(ctx, 0, name, &attr) != EXR_ERR_SUCCESS || !attr) return Ok{};
  if (attr->type != type)
    return fail(path,
                std::string(name) + ": a " + attr->type_name + " attribute, expected " + type_name);
  out = attr;
  return Ok{};
}

}  // namespace

Result<Heightfield> read_heightfield(const fs::path& path) {
  ExrInput in;
  if (Status opened = open_exr(path, in); !opened) return opened.error();
  const exr_const_context_t ctx = in.file.ctx;
  const exr_attr_chlist_t* channels = nullptr;
  if (exr_result_t rv = exr_get_channels(ctx, 0, &channels); rv != EXR_ERR_SUCCESS)
    return fail(path, "cannot read: " + core_failure(rv));
  std::vector<std::string> names;
  for (int c = 0; c < channels->num_channels; ++c)
    names.push_back(text_of(channels->entries[c].name));
  int chosen = names.size() == 1 ? 0 : -1;
  for (const char* candidate : kHeightChannels) {
    if (chosen >= 0) break;
    const auto at = std::find(names.begin(), names.end(), candidate);
    if (at != names.end()) chosen = static_cast<int>(at - names.begin());
  }
  if (chosen < 0) {
    std::string listed;
    for (const std::string& n : names) listed += (listed.empty() ? "" : ", ") + n;
    return fail(path, "channels: " + std::to_string(names.size()) + " channels (" +
                          (listed.empty() ? std::string("none") : listed) +
                          ") and none named height, Y or R: a heightfield has one float channel");
  }
  const exr_attr_chlist_entry_t& channel = channels->entries[chosen];
  const std::string& name = names[chosen];
  if (channel.pixel_type != EXR_PIXEL_FLOAT && channel.pixel_type != EXR_PIXEL_HALF)
    return fail(path, "channels." + name + ": unsigned integer texels, expected float or half");
  if (channel.x_sampling != 1 || channel.y_sampling != 1)
    return fail(path, "channels." + name + ": subsampled, expected one value per texel");
  if (in.width < 1 || in.height < 1)
    return fail(path, "dataWindow: " + std::to_string(in.width) + "x" + std::to_string(in.height) +
                          " texels (a heightfield needs at least one)");

  Heightfield field;
  field.width = static_cast<int>(in.width);
  field.height = static_cast<int>(in.height);
  field.size = Vec2(static_cast<float>(in.width - 1), static_cast<float>(in.height - 1));
  const exr_attribute_t* origin = nullptr;
  const exr_attribute_t* size = nullptr;
  const exr_attribute_t* scale = nullptr;
  const exr_attribute_t* offset = nullptr;
  for (Status s : {typed_attribute(path, ctx, kHeightOrigin, EXR_ATTR_V2F, "v2f", origin),
                   typed_attribute(path, ctx, kHeightSize, EXR_ATTR_V2F, "v2f", size),
                   typed_attribute(path, ctx, kHeightScale, EXR_ATTR_FLOAT, "float", scale),
                   typed_attribute(path, ctx, kHeightOffset, EXR_ATTR_FLOAT, "float", offset)})
    if (!s) return s.error();
  if (origin) field.origin = Vec2(origin->v2f->x, origin->v2f->y);
  if (size) field.size = Vec2(size->v2f->x, size->v2f->y);
  if (scale) field.scale = scale->f;
  if (offset) field.offset = offset->f;

  field.heights.assign(static_cast<std::size_t>(in.width * in.height), 0.0f);
  const ChannelTarget target{name.c_str(), field.heights.data(), 1};
  if (Status decoded = decode_channels(path, in, std::span(&target, 1)); !decoded)
    return decoded.error();
  if (Status s = field.validate(); !s) return fail(path, s.error().message);
  return field;
}

Status write_heightfield(const fs::path& path, const Heightfield& field) {
  if (Status s = field.validate(); !s) return fail(path, s.error().message);
  const char* const channel[1] = {kHeightWriteChannel};
  return write_image(path, field.width, field.height, channel, field.heights.data(),
                     [&](exr_context_t ctx) {
                       const exr_attr_v2f_t origin{{{field.origin.x(), field.origin.y()}}};
                       const exr_attr_v2f_t size{{{field.size.x(), field.size.y()}}};
                       exr_result_t rv = exr_attr_set_v2f(ctx, 0, kHeightOrigin, &origin);
                       if (rv == EXR_ERR_SUCCESS) rv = exr_attr_set_v2f(ctx, 0, kHeightSize, &size);
                       if (rv == EXR_ERR_SUCCESS)
                         rv = exr_attr_set_float(ctx, 0, kHeightScale, field.scale);
                       if (rv == EXR_ERR_SUCCESS)
                         rv = exr_attr_set_float(ctx, 0, kHeightOffset, field.offset);
                       return rv;
                     });
}

}  // namespace ikg
