// glTF 2.0 export: baked clips encoded as animations and written into a copy of the document.
//
// Export works on the document's own JSON (nlohmann, key order kept), not on tinygltf's writer, so
// that properties tinygltf does not model survive untouched.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "gltf_common.h"
#include "ikg/runtime/atomic_file.h"
#include "ikg/runtime/gltf.h"

namespace ikg {
namespace {

using namespace gltf_detail;

// An encoded clip's keys: megabytes, first touched once.
using OutputBytes = LargeVector<unsigned char>;

void append_floats(OutputBytes* out, const std::vector<float>& values) {
  if constexpr (std::endian::native == std::endian::little) {
    // glTF is little-endian: the floats' bytes as they are, in one copy (a baked clip's keys are
    // most of the file).
    const auto* bytes = reinterpret_cast<const unsigned char*>(values.data());
    out->insert(out->end(), bytes, bytes + 4 * values.size());
  } else {
    const std::size_t at = out->size();
    out->resize(at + 4 * values.size());
    unsigned char* p = out->data() + at;
    for (float v : values) {
      std::uint32_t bits;
      std::memcpy(&bits, &v, sizeof bits);
      for (int b = 0; b < 4; ++b) *p++ = static_cast<unsigned char>(bits >> (8 * b));
    }
  }
}

std::string image_mime_type(const Bytes& bytes, const std::string& uri) {
  const auto starts = [&](std::initializer_list<unsigned char> magic, std::size_t at = 0) {
    if (bytes.size() < at + magic.size()) return false;
    return std::equal(magic.begin(), magic.end(), bytes.begin() + static_cast<std::ptrdiff_t>(at));
  };
  if (starts({0x89, 'P', 'N', 'G'})) return "image/png";
  if (starts({0xFF, 0xD8, 0xFF})) return "image/jpeg";
  if (starts({'R', 'I', 'F', 'F'}) && starts({'W', 'E', 'B', 'P'}, 8)) return "image/webp";
  if (starts({0xAB, 'K', 'T', 'X', ' ', '2', '0'})) return "image/ktx2";
  std::string extension = fs::path(uri).extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (extension == ".png") return "image/png";
  if (extension == ".jpg" || extension == ".jpeg") return "image/jpeg";
  if (extension == ".webp") return "image/webp";
  if (extension == ".ktx2") return "image/ktx2";
  return "";
}

std::string percent_encode(const std::string& name) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : name) {
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  return out;
}

bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  const fs::path ca = fs::weakly_canonical(fs::absolute(a, ec), ec);
  const fs::path cb = fs::weakly_canonical(fs::absolute(b, ec), ec);
  return ca == cb;
}

bool rotation_equal(const Quat& a, const Quat& b) {
  const Vec4 va = a.coeffs(), vb = b.coeffs();
  return std::min((va - vb).cwiseAbs().maxCoeff(), (va + vb).cwiseAbs().maxCoeff()) <= 1e-6f;
}

bool vector_equal(const Vec3& a, const Vec3& b) {
  return ((a - b).cwiseAbs().array() <= 1e-6f * b.cwiseAbs().array().max(1.0f)).all();
}

Json float_array(std::initializer_list<float> values) {
  Json out = Json::array();
  for (float v : values) out.push_back(static_cast<double>(v));
  return out;
}

// How errors name a clip: its index among those written, and its name.
std::string clip_element(std::size_t index, const std::string& name) {
  return "clips[" + std::to_string(index) + "] (" + in_quotes(name) + ")";
}

// `baked` encoded for the document (`element` names it in errors): the checks, then each written
// channel's keys. Accessors are added in the order the file lists them: the clip's shared key
// times first (a full clip), then per channel its values and, when first needed, the key times of
// its set of kept frames (a reduced clip).
EncodedClip encode(const Reporter& report, const std::string& element, const GltfDocument& doc,
                   const BakedClip& baked) {
  if (!doc.source) report.fail("", "the document has no glTF source to copy (not from load_gltf)");
  if (baked.skeleton < 0 || baked.skeleton >= static_cast<int>(doc.skeletons.size())) {
    report.fail(element + ".skeleton", std::to_string(baked.skeleton) + " out of range (" +
                                           std::to_string(doc.skeletons.size()) + " skeletons)");
  }
  const Skeleton& skeleton = doc.skeletons[static_cast<std::size_t>(baked.skeleton)];
  const std::size_t joints = static_cast<std::size_t>(skeleton.joint_count());
  const std::size_t frames = baked.times.size();
  if (frames == 0) report.fail(element + ".times", "empty");
  if (joints == 0) report.fail(element + ".skeleton", "has no joints");
  for (std::size_t f = 0; f < frames; ++f) {
    const float t = baked.times[f];
    if (!std::isfinite(t) || t < 0.0f || (f > 0 && !(t > baked.times[f - 1]))) {
      report.fail(element + ".times",
                  "not finite, non-negative and strictly increasing at frame " + std::to_string(f));
    }
  }
  if (baked.frames.size() != frames * joints) {
    report.fail(element + ".frames", std::to_string(baked.frames.size()) + " transforms for " +
                                         std::to_string(frames) + " frames of " +
                                         std::to_string(joints) + " joints");
  }
  for (std::size_t i = 0; i < baked.frames.size(); ++i) {
    const Transform& t = baked.frames[i];
    if (!t.translation.allFinite() || !t.rotation.coeffs().allFinite() || !t.scale.allFinite() ||
        !(t.rotation.norm() > 1e-6f)) {
      report.fail(element + ".frames", "non-finite transform or zero rotation at frame " +
                                           std::to_string(i / joints) + ", joint " +
                                           std::to_string(i % joints));
    }
  }
  const std::size_t node_count =
      doc.source->json.contains("nodes") ? doc.source->json["nodes"].size() : 0;
  if (!baked.kept_keys.empty()) {
    if (baked.kept_keys.size() != joints * 3) {
      report.fail(element + ".kept_keys", std::to_string(baked.kept_keys.size()) +
                                              " channels for " + std::to_string(joints) +
                                              " joints (3 paths each)");
    }
    for (std::size_t c = 0; c < baked.kept_keys.size(); ++c) {
      const std::vector<int>& kept = baked.kept_keys[c];
      bool ok = !kept.empty() && kept.front() == 0 && kept.back() == static_cast<int>(frames) - 1;
      for (std::size_t k = 1; k < kept.size() && ok; ++k) ok = kept[k] > kept[k - 1];
      if (!ok) {
        report.fail(element + ".kept_keys[" + std::to_string(c) + "]",
                    "not increasing from the first frame to the last (" + std::to_string(frames) +
                        " frames)");
      }
    }
  }
  for (std::size_t j = 0; j < joints; ++j) {
    const int node = skeleton.gltf_node[j];
    if (node < 0 || static_cast<std::size_t>(node) >= node_count) {
      report.fail(element, "skeleton joint " + std::to_string(j) + " names node " +
                               std::to_string(node) + ", which the document does not have");
    }
  }

  EncodedClip out;
  out.name = baked.name;
  out.replaces = baked.replaces;
  const std::vector<std::uint8_t> written = written_channels(skeleton, baked);
  std::size_t floats = frames;
  for (std::size_t c = 0; c < written.size(); ++c) {
    if (!written[c]) continue;
    const std::size_t keys = c < baked.kept_keys.size() ? baked.kept_keys[c].size() : frames;
    floats += keys * (static_cast<TrackPath>(c % 3) == TrackPath::rotation ? 4 : 3);
  }
  // Room for every key at once (the reduced clips' extra key times may still grow it). A bake holds
  // every clip's keys until its file is written: from a few hundred kilobytes they are on huge
  // pages, carved or mapped (large_buffer.h), since faulting them in 4 KiB at a time cost more than
  // encoding them.
  out.bytes.reserve(4 * floats);

  const float time_min = baked.times.front(), time_max = baked.times.back();
  const auto add_accessor = [&](const std::vector<float>& values, std::uint8_t width, bool times) {
    EncodedClip::Accessor a;
    a.byte_offset = out.bytes.size();
    a.count = values.size() / width;
    a.width = width;
    a.has_range = times;
    a.min = time_min;
    a.max = time_max;
    append_floats(&out.bytes, values);
    out.accessors.push_back(a);
    return static_cast<int>(out.accessors.size() - 1);
  };
  // A reduced clip has one key-time accessor per distinct set of kept frames, made when a channel
  // first needs it; a full one shares the frame times.
  const int input = baked.kept_keys.empty() ? add_accessor(baked.times, 1, true) : -1;
  std::map<std::vector<int>, int> reduced_inputs;
  std::vector<float> values;  // one channel's, reused: a clip has hundreds
  const auto input_for = [&](const std::vector<int>& kept) {
    const auto found = reduced_inputs.find(kept);
    if (found != reduced_inputs.end()) return found->second;
    values.clear();
    for (int f : kept) values.push_back(baked.times[static_cast<std::size_t>(f)]);
    const int accessor = add_accessor(values, 1, true);
    reduced_inputs.emplace(kept, accessor);
    return accessor;
  };
  for (std::size_t c = 0; c < written.size(); ++c) {
    if (!written[c]) continue;
    const std::size_t j = c / 3;
    const auto path = static_cast<TrackPath>(c % 3);
    const std::vector<int>* kept = baked.kept_keys.empty() ? nullptr : &baked.kept_keys[c];
    const std::size_t keys = kept ? kept->size() : frames;
    values.clear();
    values.reserve(keys * 4);
    Quat previous = Quat::Identity();
    for (std::size_t k = 0; k < keys; ++k) {
      const std::size_t f = kept ? static_cast<std::size_t>((*kept)[k]) : k;
      const Transform& t = baked.frames[f * joints + j];
      if (path == TrackPath::translation) {
        values.insert(values.end(), {t.translation.x(), t.translation.y(), t.translation.z()});
      } else if (path == TrackPath::scale) {
        values.insert(values.end(), {t.scale.x(), t.scale.y(), t.scale.z()});
      } else {
        // Consecutive keys on the same hemisphere: the shortest-arc slerp every player does gives
        // the same result, and players that interpolate components do not flip.
        Quat q = t.rotation.normalized();
        if (k > 0 && q.dot(previous) < 0.0f) q.coeffs() = -q.coeffs();
        previous = q;
        values.insert(values.end(), {q.x(), q.y(), q.z(), q.w()});
      }
    }
    EncodedClip::Channel channel;
    channel.output = add_accessor(values, path == TrackPath::rotation ? 4 : 3, false);
    channel.input = kept ? input_for(*kept) : input;
    channel.node = skeleton.gltf_node[j];
    channel.path = path;
    out.channels.push_back(channel);
  }
  return out;
}

// The animation JSON of an encoded clip whose accessors are appended to `accessors`, its bytes
// placed `byte_offset` bytes into the buffer view `view`.
Json animation_json(const EncodedClip& clip, int view, std::size_t byte_offset, Json* accessors) {
  const int base = static_cast<int>(accessors->size());
  for (const EncodedClip::Accessor& a : clip.accessors) {
    Json accessor = Json::object();
    accessor["bufferView"] = view;
    if (byte_offset + a.byte_offset > 0) accessor["byteOffset"] = byte_offset + a.byte_offset;
    accessor["componentType"] = kComponentFloat;
    accessor["count"] = a.count;
    accessor["type"] = a.width == 1 ? "SCALAR" : a.width == 3 ? "VEC3" : "VEC4";
    if (a.has_range) {
      accessor["min"] = float_array({a.min});
      accessor["max"] = float_array({a.max});
    }
    accessors->push_back(std::move(accessor));
  }
  Json channels = Json::array();
  Json samplers = Json::array();
  for (const EncodedClip::Channel& c : clip.channels) {
    Json sampler = Json::object();
    sampler["input"] = base + c.input;
    sampler["interpolation"] = "LINEAR";
    sampler["output"] = base + c.output;
    samplers.push_back(std::move(sampler));
    Json channel = Json::object();
    channel["sampler"] = samplers.size() - 1;
    channel["target"] = Json::object({{"node", c.node}, {"path", to_string(c.path)}});
    channels.push_back(std::move(channel));
  }
  Json animation = Json::object();
  if (!clip.name.empty()) animation["name"] = clip.name;
  animation["channels"] = std::move(channels);
  animation["samplers"] = std::move(samplers);
  return animation;
}

void put_u32(std::string* out, std::uint32_t v) {
  for (int b = 0; b < 4; ++b) out->push_back(static_cast<char>((v >> (8 * b)) & 0xFF));
}

void write(const GltfDocument& doc, std::span<const EncodedClip> clips, const fs::path& output) {
  const Reporter report(output.string());
  if (!doc.source) report.fail("", "the document has no glTF source to copy (not from load_gltf)");
  const GltfSource& source = *doc.source;

  std::string extension = output.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (extension != ".glb" && extension != ".gltf") {
    report.fail("", "unknown extension " + in_quotes(extension) + " (use .glb or .gltf)");
  }
  const bool binary = extension == ".glb";
  const fs::path folder = output.parent_path().empty() ? fs::path(".") : output.parent_path();
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    report.fail("", "cannot write: folder " + in_quotes(folder.string()) + " does not exist");
  }
  const fs::path bin_path = binary ? fs::path() : folder / (output.stem().string() + ".bin");
  for (const fs::path& input : source.files) {
    if (same_file(output, input) || (!binary && same_file(bin_path, input))) {
      report.fail("", "would overwrite the input file " + in_quotes(input.string()));
    }
  }

  Json json = source.json;
  // One buffer: every input buffer is concatenated, so the copy is self-contained wherever it
  // is written (external .bin files and images of a .gltf input need not be next to it). Its
  // pieces are written from where they are, each padded to 4 bytes, not copied together first.
  std::vector<std::string_view> parts;
  std::size_t data_size = 0;
  const auto append_part = [&](const void* bytes, std::size_t size) {
    static constexpr char zeros[4] = {};
    parts.emplace_back(static_cast<const char*>(bytes), size);
    const std::size_t padding = (4 - size % 4) % 4;
    if (padding != 0) parts.emplace_back(zeros, padding);
    data_size += size + padding;
  };
  std::vector<std::size_t> base;
  for (const Bytes& buffer : source.buffers) {
    base.push_back(data_size);
    append_part(buffer.data(), buffer.size());
  }
  if (json.contains("bufferViews")) {
    for (Json& view : json["bufferViews"]) {
      const auto b = view["buffer"].get<std::size_t>();
      const std::size_t offset = view.value("byteOffset", std::size_t{0}) + base[b];
      view["buffer"] = 0;
      if (offset != 0 || view.contains("byteOffset")) view["byteOffset"] = offset;
    }
  }
  // Every key this function adds is added before it holds references into the ordered map: an
  // insertion may reallocate it, and `views` dangled when a file without animations got its
  // "animations" key (a heap-use-after-free under ASan).
  if (!json.contains("bufferViews") || !json["bufferViews"].is_array())
    json["bufferViews"] = Json::array();
  if (!json.contains("accessors") || !json["accessors"].is_array())
    json["accessors"] = Json::array();
  if (!json.contains("animations") || !json["animations"].is_array())
    json["animations"] = Json::array();
  Json& views = json["bufferViews"];
  if (json.contains("images")) {
    Json& images = json["images"];
    for (std::size_t i = 0; i < images.size() && i < source.external_images.size(); ++i) {
      const Bytes& bytes = source.external_images[i];
      Json& image = images[i];
      if (bytes.empty() || !image.contains("uri")) continue;
      const std::string uri = image["uri"].get<std::string>();
      std::string mime = image.value("mimeType", std::string());
      if (mime.empty()) mime = image_mime_type(bytes, uri);
      if (mime.empty()) {
        report.fail(indexed("images", i),
                    "cannot embed " + in_quotes(uri) + ": unknown image type");
      }
      Json view =
          Json::object({{"buffer", 0}, {"byteOffset", data_size}, {"byteLength", bytes.size()}});
      append_part(bytes.data(), bytes.size());
      views.push_back(std::move(view));
      image.erase("uri");
      image["bufferView"] = views.size() - 1;
      image["mimeType"] = mime;
    }
  }

  Json& animations = json["animations"];
  const std::size_t original_animations = animations.size();
  const int view = static_cast<int>(views.size());
  // The clips' keys follow the source's buffers and images (each padded to 4 bytes, so the view is
  // aligned), in one view, each written from the clip's own bytes.
  const std::size_t view_start = data_size;
  std::size_t baked_bytes = 0;
  std::set<int> replaced;
  std::set<int> animated_nodes;
  for (std::size_t c = 0; c < clips.size(); ++c) {
    const EncodedClip& clip = clips[c];
    const std::string element = clip_element(c, clip.name);
    if (clip.replaces < -1 || clip.replaces >= static_cast<int>(original_animations)) {
      report.fail(element + ".replaces", std::to_string(clip.replaces) + " out of range (" +
                                             std::to_string(original_animations) + " animations)");
    }
    if (clip.replaces >= 0 && !replaced.insert(clip.replaces).second) {
      report.fail(element + ".replaces",
                  "animation " + std::to_string(clip.replaces) + " is replaced twice");
    }
    if (clip.bytes.size() % 4 != 0) report.fail(element, "keys not a whole number of floats");
    Json animation = animation_json(clip, view, baked_bytes, &json["accessors"]);
    baked_bytes += clip.bytes.size();
    for (const EncodedClip::Channel& channel : clip.channels) animated_nodes.insert(channel.node);
    if (clip.replaces >= 0) {
      animations[static_cast<std::size_t>(clip.replaces)] = std::move(animation);
    } else {
      animations.push_back(std::move(animation));
    }
  }
  if (baked_bytes > 0) {
    views.push_back(
        Json::object({{"buffer", 0}, {"byteOffset", view_start}, {"byteLength", baked_bytes}}));
  }
  for (const EncodedClip& clip : clips) append_part(clip.bytes.data(), clip.bytes.size());
  // Erasing shifts the keys after the erased one: `views` and `animations` are not used after.
  const bool no_animations = animations.empty(), no_views = views.empty();
  if (no_animations) json.erase("animations");
  if (no_views) json.erase("bufferViews");
  if (json["accessors"].empty()) json.erase("accessors");

  // The spec forbids animating a node that has a matrix: such nodes get their decomposed TRS.
  for (int node : animated_nodes) {
    Json& object = json["nodes"][static_cast<std::size_t>(node)];
    if (!object.contains("matrix")) continue;
    Mat4 m;
    const Json& matrix = object["matrix"];
    for (int k = 0; k < 16; ++k) m(k % 4, k / 4) = matrix[static_cast<std::size_t>(k)].get<float>();
    const Transform t = Transform::from_matrix(m);
    object.erase("matrix");
    object["translation"] = float_array({t.translation.x(), t.translation.y(), t.translation.z()});
    object["rotation"] =
        float_array({t.rotation.x(), t.rotation.y(), t.rotation.z(), t.rotation.w()});
    object["scale"] = float_array({t.scale.x(), t.scale.y(), t.scale.z()});
  }

  if (data_size > 0) {
    Json buffer =
        json.contains("buffers") && !json["buffers"].empty() ? json["buffers"][0] : Json::object();
    buffer.erase("uri");
    buffer["byteLength"] = data_size;
    if (!binary) buffer["uri"] = percent_encode(bin_path.filename().string());
    json["buffers"] = Json::array({std::move(buffer)});
  } else {
    json.erase("buffers");
  }

  std::string text;
  try {
    text = binary ? json.dump() : json.dump(2) + "\n";
  } catch (const Json::exception& e) {
    report.fail("", std::string("cannot serialise the JSON: ") + e.what());
  }

  if (binary) {
    while (text.size() % 4 != 0) text += ' ';
    std::string head, bin_head;
    const std::size_t total = 12 + 8 + text.size() + (data_size == 0 ? 0 : 8 + data_size);
    if (total > std::numeric_limits<std::uint32_t>::max())
      report.fail("", "GLB would exceed 4 GiB");
    put_u32(&head, kGlbMagic);
    put_u32(&head, 2);
    put_u32(&head, static_cast<std::uint32_t>(total));
    put_u32(&head, static_cast<std::uint32_t>(text.size()));
    put_u32(&head, kChunkJson);
    if (data_size > 0) {
      put_u32(&bin_head, static_cast<std::uint32_t>(data_size));
      put_u32(&bin_head, kChunkBin);
    }
    parts.insert(parts.begin(), {head, text, bin_head});
    if (Status written = write_file_atomically(output, parts); !written)
      throw Failure{written.error().message};
    return;
  }

  // The .bin goes into place first, so that the .gltf never names a buffer that is not there.
  const bool has_bin = data_size > 0;
  PendingFile bin(bin_path, "the buffer of " + output.filename().string());
  PendingFile gltf(output);
  if (has_bin) {
    if (Status written = bin.write(parts); !written) throw Failure{written.error().message};
  }
  if (Status written = gltf.write({text}); !written) throw Failure{written.error().message};
  if (has_bin)
    if (Status moved = bin.commit(); !moved) throw Failure{moved.error().message};
  if (Status moved = gltf.commit(); !moved) {
    if (has_bin) fs::remove(bin_path, ec);
    throw Failure{moved.error().message};
  }
}

}  // namespace

std::vector<std::uint8_t> written_channels(const Skeleton& skeleton, const BakedClip& baked) {
  const std::size_t joints = static_cast<std::size_t>(skeleton.joint_count());
  const std::size_t frames = baked.times.size();
  if (joints == 0 || frames == 0 || baked.frames.size() != frames * joints) return {};
  std::vector<std::uint8_t> written(joints * 3, 0);
  bool any = false;
  for (std::size_t j = 0; j < joints; ++j) {
    const int node = skeleton.gltf_node[j];
    for (TrackPath path : {TrackPath::translation, TrackPath::rotation, TrackPath::scale}) {
      bool write = false;
      if (baked.source_clip) {
        for (const Track& track : baked.source_clip->tracks) {
          if (track.node == node && track.path == path) write = true;
        }
      }
      const Transform& rest = skeleton.rest[j];
      for (std::size_t f = 0; f < frames && !write; ++f) {
        const Transform& t = baked.frames[f * joints + j];
        if (path == TrackPath::translation) write = !vector_equal(t.translation, rest.translation);
        if (path == TrackPath::rotation) write = !rotation_equal(t.rotation, rest.rotation);
        if (path == TrackPath::scale) write = !vector_equal(t.scale, rest.scale);
      }
      written[j * 3 + static_cast<std::size_t>(path)] = write ? 1 : 0;
      any = any || write;
    }
  }
  // glTF requires at least one channel; a clip that holds the rest pose keeps the root still.
  if (!any) written[1] = 1;
  return written;
}

std::size_t written_key_count(const Skeleton& skeleton, const BakedClip& baked) {
  const std::vector<std::uint8_t> written = written_channels(skeleton, baked);
  std::size_t keys = 0;
  for (std::size_t c = 0; c < written.size(); ++c) {
    if (!written[c]) continue;
    keys += c < baked.kept_keys.size() ? baked.kept_keys[c].size() : baked.times.size();
  }
  return keys;
}

Result<EncodedClip> encode_clip(const GltfDocument& document, const BakedClip& baked,
                                const fs::path& output, std::size_t index) {
  return guarded(output, [&]() -> Result<EncodedClip> {
    return encode(Reporter(output.string()), clip_element(index, baked.name), document, baked);
  });
}

Status write_encoded_gltf(const GltfDocument& document, std::span<const EncodedClip> clips,
                          const fs::path& output) {
  return guarded(output, [&]() -> Status {
    write(document, clips, output);
    return Ok{};
  });
}

Status write_gltf(const GltfDocument& document, std::span<const BakedClip> clips,
                  const fs::path& output) {
  return guarded(output, [&]() -> Status {
    std::vector<EncodedClip> encoded;
    encoded.reserve(clips.size());
    const Reporter report(output.string());
    for (std::size_t c = 0; c < clips.size(); ++c)
      encoded.push_back(encode(report, clip_element(c, clips[c].name), document, clips[c]));
    write(document, encoded, output);
    return Ok{};
  });
}

}  // namespace ikg
