// Ground: plane and bilinear heightfield queries.
#include "ikg/runtime/ground.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <string>

namespace ikg {

namespace {

constexpr float kMaxFloat = std::numeric_limits<float>::max();
constexpr float kMinNormalY = 1e-3f;

// Heights are computed in double and brought back into float's finite range: a steep plane far
// from the origin would otherwise overflow, and inf - inf is NaN.
float to_finite_float(double v) {
  if (!(v == v)) return 0.0f;  // only reachable from NaN input
  return static_cast<float>(
      std::clamp(v, -static_cast<double>(kMaxFloat), static_cast<double>(kMaxFloat)));
}

// A texel coordinate clamped to [0, last]; NaN maps to 0 so that the index cast stays defined.
double clamp_coordinate(double u, int last) {
  if (!(u > 0.0)) return 0.0;
  return u < last ? u : static_cast<double>(last);
}

std::string text(float v) {
  std::string s = std::to_string(v);
  while (s.size() > 1 && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

// The bilinear cell of a coordinate: its first texel and the fraction into it.
struct Cell {
  int index = 0;
  double fraction = 0.0;
  bool clamped = false;  // beyond the extent (or an axis one texel wide): flat along this axis
};

Cell cell_of(float world, float origin, float inverse_spacing, int count) {
  Cell c;
  if (count <= 1) {
    c.clamped = true;
    return c;
  }
  const double u_raw = (static_cast<double>(world) - origin) * inverse_spacing;
  const int last = count - 1;
  c.clamped = !(u_raw >= 0.0 && u_raw <= last);
  const double u = clamp_coordinate(u_raw, last);
  c.index = std::min(static_cast<int>(u), last - 1);
  c.fraction = u - c.index;
  return c;
}

}  // namespace

Vec2 Heightfield::spacing() const {
  return Vec2(width > 1 ? size.x() / static_cast<float>(width - 1) : 0.0f,
              height > 1 ? size.y() / static_cast<float>(height - 1) : 0.0f);
}

Status Heightfield::validate() const {
  if (width < 1 || height < 1)
    return Error{"heightfield: " + std::to_string(width) + "x" + std::to_string(height) +
                 " texels (it needs at least one)"};
  if (heights.size() != static_cast<std::size_t>(width) * height)
    return Error{"heightfield.heights: " + std::to_string(heights.size()) + " values for " +
                 std::to_string(width) + "x" + std::to_string(height) + " texels"};
  if (!origin.allFinite()) return Error{"heightfield.origin: not finite"};
  if (!std::isfinite(scale)) return Error{"heightfield.scale: not finite"};
  if (!std::isfinite(offset)) return Error{"heightfield.offset: not finite"};
  const int counts[2] = {width, height};
  const char* axes[2] = {"x", "z"};
  for (int a = 0; a < 2; ++a) {
    if (counts[a] > 1 && !(std::isfinite(size[a]) && size[a] > 0.0f))
      return Error{std::string("heightfield.size: ") + axes[a] + " extent " + text(size[a]) +
                   " is not a positive length"};
  }
  const Vec2 step = spacing();
  for (std::size_t i = 0; i < heights.size(); ++i) {
    const double h = static_cast<double>(scale) * heights[i] + offset;
    if (!std::isfinite(heights[i]) || !(std::abs(h) <= kMaxFloat))
      return Error{"heightfield.heights: texel (" + std::to_string(i % width) + ", " +
                   std::to_string(i / width) + ") is not a finite height"};
  }
  // The steepest slope must be finite too, or a normal would come out as inf / inf.
  for (int a = 0; a < 2; ++a) {
    if (counts[a] > 1 && !(step[a] > 0.0f && std::isfinite(1.0f / step[a])))
      return Error{std::string("heightfield.size: texel spacing along ") + axes[a] + " " +
                   text(step[a]) + " m is too small"};
  }
  return Ok{};
}

Ground Ground::plane(float height, const Vec3& normal) {
  const bool usable = check_plane_normal(normal).ok() && std::isfinite(height);
  assert(usable && "Ground::plane: normal must point up and height be finite");
  Ground g;
  if (usable) {
    g.normal_ = normal.normalized();
    g.height_ = height;
  }
  return g;
}

Status Ground::check_plane_normal(const Vec3& normal) {
  if (!normal.allFinite()) return Error{"the normal is not finite"};
  const float length = normal.norm();
  if (!(length > 0.0f) || !std::isfinite(length)) return Error{"the normal has no direction"};
  if (!(normal.y() / length > kMinNormalY))
    return Error{"the normal must point up (its y > 0; a plane at most 89.9 degrees steep)"};
  return Ok{};
}

Result<Ground> Ground::heightfield(Heightfield field) {
  if (Status s = field.validate(); !s) return s.error();
  Ground g;
  g.kind_ = Kind::heightfield;
  const Vec2 step = field.spacing();
  g.inverse_spacing_ =
      Vec2(field.width > 1 ? 1.0f / step.x() : 0.0f, field.height > 1 ? 1.0f / step.y() : 0.0f);
  g.field_ = std::move(field);
  return g;
}

float Ground::height_at(float x, float z) const noexcept {
  if (kind_ == Kind::plane) {
    const double h = (static_cast<double>(height_) - static_cast<double>(normal_.x()) * x -
                      static_cast<double>(normal_.z()) * z) /
                     normal_.y();
    return to_finite_float(h);
  }
  const Heightfield& f = field_;
  const Cell cx = cell_of(x, f.origin.x(), inverse_spacing_.x(), f.width);
  const Cell cz = cell_of(z, f.origin.y(), inverse_spacing_.y(), f.height);
  const int x1 = std::min(cx.index + 1, f.width - 1), z1 = std::min(cz.index + 1, f.height - 1);
  const float* row0 = f.heights.data() + static_cast<std::size_t>(cz.index) * f.width;
  const float* row1 = f.heights.data() + static_cast<std::size_t>(z1) * f.width;
  const double h0 = row0[cx.index] + (static_cast<double>(row0[x1]) - row0[cx.index]) * cx.fraction;
  const double h1 = row1[cx.index] + (static_cast<double>(row1[x1]) - row1[cx.index]) * cx.fraction;
  const double h = h0 + (h1 - h0) * cz.fraction;
  return to_finite_float(static_cast<double>(f.scale) * h + f.offset);
}

Vec3 Ground::normal_at(float x, float z) const noexcept {
  if (kind_ == Kind::plane) return normal_;
  const Heightfield& f = field_;
  const Cell cx = cell_of(x, f.origin.x(), inverse_spacing_.x(), f.width);
  const Cell cz = cell_of(z, f.origin.y(), inverse_spacing_.y(), f.height);
  const int x1 = std::min(cx.index + 1, f.width - 1), z1 = std::min(cz.index + 1, f.height - 1);
  const float* row0 = f.heights.data() + static_cast<std::size_t>(cz.index) * f.width;
  const float* row1 = f.heights.data() + static_cast<std::size_t>(z1) * f.width;
  // Derivatives of the bilinear patch, in height per metre; zero along a clamped axis, where
  // height_at does not change.
  double dx = 0.0, dz = 0.0;
  if (!cx.clamped) {
    const double d0 = static_cast<double>(row0[x1]) - row0[cx.index];
    const double d1 = static_cast<double>(row1[x1]) - row1[cx.index];
    dx = (d0 + (d1 - d0) * cz.fraction) * f.scale * inverse_spacing_.x();
  }
  if (!cz.clamped) {
    const double d0 = static_cast<double>(row1[cx.index]) - row0[cx.index];
    const double d1 = static_cast<double>(row1[x1]) - row0[x1];
    dz = (d0 + (d1 - d0) * cx.fraction) * f.scale * inverse_spacing_.y();
  }
  const double length = std::sqrt(dx * dx + 1.0 + dz * dz);
  return Vec3(static_cast<float>(-dx / length), static_cast<float>(1.0 / length),
              static_cast<float>(-dz / length));
}

float Ground::height_above(const Vec3& p) const noexcept {
  return to_finite_float(static_cast<double>(p.y()) - height_at(p.x(), p.z()));
}

Vec3 Ground::project(const Vec3& p) const noexcept {
  return Vec3(p.x(), height_at(p.x(), p.z()), p.z());
}

}  // namespace ikg
