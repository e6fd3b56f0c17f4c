// make_terrain: writes the terrain sample's heightfield, terrain.exr — a 10° slope, a plateau and
// 5 cm steps along +Z, the walker's walking direction (layout: samples/README.md).
//
//   ikg_make_terrain OUTPUT.exr
//
// The output is the same bytes on every run.

#include <cmath>
#include <cstdio>
#include <numbers>

#include "ikg/runtime/exr.h"
#include "ikg/runtime/ground.h"

namespace {

// 1 cm texels: a step's edge becomes a ramp one texel (1 cm) wide, narrower than any foot. Every
// position below is a whole number of centimetres, so each texel's region is decided in integers.
constexpr int kTexelCm = 1;
constexpr int kMinXCm = -60, kMaxXCm = 60;    // 1.2 m across the walker's path (feet at x = ±0.09)
constexpr int kMinZCm = -100, kMaxZCm = 600;  // 1 m of run-up behind the start, 6 m ahead
constexpr int kSlopeStartCm = 0, kSlopeEndCm = 200;  // 10° up from the walker's start, 2 m long
constexpr double kSlopeDegrees = 10.0;
constexpr int kStepsStartCm = 300;  // after a 1 m plateau
constexpr int kTreadCm = 60;        // one walker step (0.6 m): each contact on its own tread
constexpr int kStepCount = 5;
constexpr double kRise = 0.05;

double height_at_cm(int z_cm) {
  const double slope = std::tan(kSlopeDegrees * std::numbers::pi / 180.0);
  if (z_cm < kSlopeStartCm) return 0.0;
  if (z_cm < kSlopeEndCm) return slope * (z_cm - kSlopeStartCm) / 100.0;
  double h = slope * (kSlopeEndCm - kSlopeStartCm) / 100.0;
  for (int k = 0; k < kStepCount; ++k)
    if (z_cm >= kStepsStartCm + k * kTreadCm) h += kRise;
  return h;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: ikg_make_terrain OUTPUT.exr\n");
    return 2;
  }
  ikg::Heightfield field;
  field.width = (kMaxXCm - kMinXCm) / kTexelCm + 1;
  field.height = (kMaxZCm - kMinZCm) / kTexelCm + 1;
  field.origin = ikg::Vec2(kMinXCm / 100.0f, kMinZCm / 100.0f);
  field.size = ikg::Vec2((kMaxXCm - kMinXCm) / 100.0f, (kMaxZCm - kMinZCm) / 100.0f);
  field.heights.reserve(static_cast<std::size_t>(field.width) * field.height);
  for (int r = 0; r < field.height; ++r) {
    const float h = static_cast<float>(height_at_cm(kMinZCm + r * kTexelCm));
    for (int c = 0; c < field.width; ++c) field.heights.push_back(h);
  }
  const ikg::Status written = ikg::write_heightfield(argv[1], field);
  if (!written) {
    std::fprintf(stderr, "%s\n", written.error().message.c_str());
    return 2;
  }
  return 0;
}
