// glTF 2.0 import and export: skeletons and clips from .gltf/.glb, baked clips back into a copy.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "ikg/runtime/clip.h"
#include "ikg/runtime/large_buffer.h"
#include "ikg/runtime/result.h"
#include "ikg/runtime/skeleton.h"

namespace ikg {

struct GltfSource;  // the parsed file, kept for export (opaque: tinygltf stays in one .cpp)

// A loaded glTF file: one skeleton per skin (or one node-animation hierarchy when the file has
// animations but no skins), and every animation as a node-targeted clip.
struct GltfDocument {
  std::filesystem::path path;
  std::vector<Skeleton> skeletons;
  std::vector<Clip> clips;            // Track::node set, Track::joint = -1; see bind()
  std::vector<std::string> warnings;  // e.g. "animations[1].channels[0]: weights channel skipped"
  std::shared_ptr<const GltfSource> source;

  // Selection by name or index, as the command line takes it ("Walk", "2"). The error lists the
  // available ones.
  Result<int> find_skeleton(const std::string& name_or_index) const;
  Result<int> find_clip(const std::string& name_or_index) const;
  // The skeleton a command works on: find_skeleton(name_or_index), or the first when it is empty;
  // "<file>: no skins and no animated nodes" when the document has none.
  Result<int> choose_skeleton(const std::string& name_or_index) const;
};

// Reads and checks a .gltf (external .bin, data: URIs) or .glb file. Every inconsistency is an
// Error naming the file and the element. External URIs may not leave the file's folder.
Result<GltfDocument> load_gltf(const std::filesystem::path& path);

// A clip baked at fixed frames for one skeleton of the document.
struct BakedClip {
  std::string name;
  int replaces = -1;  // glTF animation index this clip replaces; -1 appends a new animation
  int skeleton = 0;   // index into GltfDocument::skeletons
  std::vector<float> times;    // frame times, strictly increasing (frame_times())
  // times.size() × joint_count, frame-major. Huge pages when large: these are most of a bake's
  // output, and faulting them in 4 KiB at a time cost more than baking them.
  LargeVector<Transform> frames;
  // glTF channels written per joint and path: those the source clip animated (when given), plus
  // any whose baked value differs from the rest pose. Keys are LINEAR.
  const Clip* source_clip = nullptr;
  // The frames written as keys per joint and path, at [joint * 3 + path] (TrackPath order), each
  // increasing from the first frame to the last: a reduced clip (key_reduction.h). Empty: every
  // frame is a key.
  std::vector<std::vector<int>> kept_keys;
};

// A baked clip as the glTF animation write_gltf writes for it: its keys as little-endian floats and
// the accessors, samplers and channels that read them. Encoding is most of writing a clip, and it
// needs only the clip: a bake encodes each clip on the thread that baked it (and can free its
// frames), so that writing a file of many clips is only assembling their bytes.
struct EncodedClip {
  struct Accessor {
    std::size_t byte_offset = 0;  // in `bytes`
    std::size_t count = 0;        // elements
    std::uint8_t width = 1;       // floats per element: 1 (key times), 3 or 4
    bool has_range = false;       // key times: min and max, as glTF requires of sampler inputs
    float min = 0.0f, max = 0.0f;
  };
  struct Channel {
    int input = 0, output = 0;  // indices into `accessors`
    int node = -1;              // glTF node
    TrackPath path = TrackPath::rotation;
  };
  std::string name;
  int replaces = -1;  // as BakedClip::replaces
  std::vector<Accessor> accessors;
  std::vector<Channel> channels;  // LINEAR samplers, one per channel, in this order
  LargeVector<unsigned char> bytes;  // a multiple of 4 bytes
};

// Encodes `baked` as write_gltf writes it. Errors name `output`, the file it is for, and the clip
// as clips[index] (a clip whose frames, times, kept keys or skeleton do not fit the document).
Result<EncodedClip> encode_clip(const GltfDocument& document, const BakedClip& baked,
                                const std::filesystem::path& output, std::size_t index);

// The channels write_gltf writes for `baked` (on `skeleton`, the document's skeleton it names), at
// [joint * 3 + path]: 1 when written. Empty when frames does not hold times × joints transforms.
std::vector<std::uint8_t> written_channels(const Skeleton& skeleton, const BakedClip& baked);

// The number of keys write_gltf writes for `baked`: over its written channels, the kept frames, or
// every frame when kept_keys is empty.
std::size_t written_key_count(const Skeleton& skeleton, const BakedClip& baked);

// Writes a copy of the document with the baked clips added or replaced, preserving everything
// else (meshes, skins, materials, images, extensions, extras). .glb or .gltf (+ .bin beside it)
// by the output's extension. Writes to a temporary file renamed into place.
Status write_gltf(const GltfDocument& document, std::span<const BakedClip> clips,
                  const std::filesystem::path& output);
// write_gltf from clips encoded before (encode_clip, with this `output`): the same bytes.
Status write_encoded_gltf(const GltfDocument& document, std::span<const EncodedClip> clips,
                  const std::filesystem::path& output);

}  // namespace ikg
