// OpenEXR I/O: animation textures for GPU crowds (a baked clip's skinning matrices, one row per
// frame; docs/exr-animation-texture.md) and terrain heightfields (docs/ground.md).
#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "ikg/runtime/gltf.h"
#include "ikg/runtime/ground.h"
#include "ikg/runtime/result.h"
#include "ikg/runtime/skeleton.h"

namespace ikg {

// The layout this code writes and reads (the "ikg.layoutVersion" attribute).
inline constexpr int animation_texture_layout_version = 1;

// A decoded animation texture: width = 3 × joints, height = frames, RGBA 32-bit float. Texel
// (3j + r, f) holds row r of joint j's 3×4 skinning matrix (model × inverse bind) at frame f.
struct AnimationTexture {
  int layout_version = 0;
  float fps = 0.0f;
  std::string clip;                      // "ikg.clip" (may be empty)
  std::vector<std::string> joint_names;  // "ikg.jointNames", skeleton order
  std::vector<float> times;              // "ikg.frameTimes", one per frame
  std::vector<float> texels;             // height × width × 4 floats, row-major, frame 0 first

  int joint_count() const { return static_cast<int>(joint_names.size()); }
  int frame_count() const { return static_cast<int>(times.size()); }
  int width() const { return 3 * joint_count(); }
  int height() const { return frame_count(); }
  // The 3×4 skinning matrix of `joint` at `frame` (rows from the three texels).
  Eigen::Matrix<float, 3, 4> matrix(int frame, int joint) const;
};

// Writes the texture of `frames` (times.size() × joint_count local poses, frame-major) for
// `skeleton`: FK per frame, × skeleton.inverse_bind. ZIP compression, increasing-Y scanlines, no
// timestamps: the same input gives the same bytes. Written to a temporary name, then renamed into
// place; on failure nothing is left at `path`. Errors are one line naming the file.
Status write_animation_texture(const std::filesystem::path& path, const Skeleton& skeleton,
                               std::span<const float> times, std::span<const Transform> frames,
                               float fps, std::string_view clip_name = {});
inline Status write_animation_texture(const std::filesystem::path& path, const Skeleton& skeleton,
                                      const BakedClip& clip, float fps) {
  return write_animation_texture(path, skeleton, clip.times, clip.frames, fps, clip.name);
}

// Reads and checks a texture written by write_animation_texture (layout version 1).
Result<AnimationTexture> read_animation_texture(const std::filesystem::path& path);

// Reads a terrain heightfield: one FLOAT or HALF channel of any name (with several channels, the
// one named "height", else "Y", else "R"); the data window's texel (min.x, min.y) is texel (0, 0),
// scanline y = row (increasing z). Placement from the attributes "ikg.heightfield.origin" (v2f,
// default (0, 0)), "ikg.heightfield.size" (v2f, default (width - 1, height - 1): 1 m texels),
// "ikg.heightfield.scale" (float, default 1) and "ikg.heightfield.offset" (float, default 0).
// Every problem is one line naming the file and what is wrong.
Result<Heightfield> read_heightfield(const std::filesystem::path& path);

// Writes `field` as one FLOAT channel "Y" with the four placement attributes; ZIP, increasing-Y
// scanlines, no other attributes than OpenEXR's own: the same field gives the same bytes. Written to a
// temporary name, then renamed into place.
Status write_heightfield(const std::filesystem::path& path, const Heightfield& field);

}  // namespace ikg
