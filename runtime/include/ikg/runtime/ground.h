// Ground: the surface feet stand on, a plane or a bilinear heightfield, with heights and normals.
// Layout, placement and sampling rules: docs/ground.md.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "ikg/runtime/math.h"
#include "ikg/runtime/result.h"

namespace ikg {

using Vec2 = Eigen::Vector2f;

// A grid of heights over the ground plane (x, z); +Y up, metres, glTF conventions.
//
// Texel (column c, row r) is a sample at the point
//   x = origin.x + c * size.x / (width - 1),  z = origin.z + r * size.y / (height - 1)
// so `origin` is the centre of texel (0, 0) and `size` the distance from it to the centre of the
// last texel: the heights are exact at texel centres and bilinear between them. Columns run along
// +X, rows along +Z (image row 0 is the lowest z). A grid one texel wide along an axis is constant
// along it (size is then ignored on that axis). World height = scale * texel + offset.
struct Heightfield {
  int width = 0;               // texels along +X (columns)
  int height = 0;              // texels along +Z (rows)
  std::vector<float> heights;  // width * height texels, row-major: heights[r * width + c]
  Vec2 origin = Vec2::Zero();  // (x, z) of texel (0, 0)'s centre, metres
  Vec2 size = Vec2::Zero();    // (x, z) from the first to the last texel centre, metres
  float scale = 1.0f;          // world height per texel unit
  float offset = 0.0f;         // world height of a texel holding 0, metres

  // Texel spacing along x and z (0 on an axis one texel wide).
  Vec2 spacing() const;
  // What is wrong, as "heightfield.FIELD: reason"; ok when the grid is usable.
  Status validate() const;
};

// A plane or a heightfield; queries are noexcept, allocate nothing and never return NaN for
// finite input (heights beyond float's range are clamped to ±FLT_MAX).
class Ground {
 public:
  enum class Kind { plane, heightfield };

  // The flat ground y = 0.
  Ground() = default;

  // The points p with dot(n̂, p) = height, n̂ = normal / |normal|. n̂.y must be > 0 (the plane is a
  // function of x and z); callers check it (check_plane_normal), plane() asserts it and falls back
  // to +Y in release builds rather than dividing by zero.
  static Ground plane(float height, const Vec3& normal);
  // Why `normal` cannot make a plane (zero, not finite, or n̂.y <= 1e-3: steeper than ~89.9°).
  static Status check_plane_normal(const Vec3& normal);

  // A heightfield, checked with Heightfield::validate().
  static Result<Ground> heightfield(Heightfield field);

  Kind kind() const { return kind_; }
  // The grid, or nullptr for a plane.
  const Heightfield* grid() const { return kind_ == Kind::heightfield ? &field_ : nullptr; }

  // The ground's height below (or above) the point (x, z). A heightfield is bilinear between texel
  // centres; outside [origin, origin + size] the coordinates are clamped to it, so the border
  // texels extend outwards as flat ground.
  float height_at(float x, float z) const noexcept;
  // The unit upward normal of the surface height_at describes: the plane's n̂; on a heightfield
  // the normal of the bilinear patch at (x, z), (-dh/dx, 1, -dh/dz) normalised, and +Y-tilted only
  // along the axes that are not clamped (outside the extent the ground is flat along that axis). On
  // a line between two patches the normal is the one of the patch that starts there (the last
  // patch on the far border): heights are continuous there, slopes are not.
  Vec3 normal_at(float x, float z) const noexcept;
  // p.y - height_at(p.x, p.z): positive above the ground, negative below.
  float height_above(const Vec3& p) const noexcept;
  // The point straight below or above p on the surface: (p.x, height_at(p.x, p.z), p.z).
  Vec3 project(const Vec3& p) const noexcept;

 private:
  Kind kind_ = Kind::plane;
  Vec3 normal_ = Vec3::UnitY();
  float height_ = 0.0f;
  Heightfield field_;
  Vec2 inverse_spacing_ = Vec2::Zero();  // 1 / spacing, 0 on an axis one texel wide
};

}  // namespace ikg
