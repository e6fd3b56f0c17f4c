// The terrain sample's heightfield: a 10° slope, a plateau and 5 cm steps along +Z as documented in
// samples/README.md, the same bytes on every run of the generator.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>

#include "ikg/runtime/exr.h"
#include "ikg/runtime/ground.h"
#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;

fs::path terrain_file() {
  return fs::path(IKG_SAMPLE_DIR) / "terrain.exr";
}

ikg::Ground terrain() {
  auto field = ikg::read_heightfield(terrain_file());
  INFO((field.ok() ? std::string() : field.error().message));
  REQUIRE(field.ok());
  auto ground = ikg::Ground::heightfield(std::move(*field));
  REQUIRE(ground.ok());
  return std::move(*ground);
}

}  // namespace

TEST_CASE("terrain.exr: 1 cm texels over x in [-0.6, 0.6], z in [-1, 6]", "[samples][terrain]") {
  const ikg::Ground g = terrain();
  const ikg::Heightfield& f = *g.grid();
  CHECK(f.width == 121);
  CHECK(f.height == 701);
  CHECK(f.origin == ikg::Vec2(-0.6f, -1.0f));
  CHECK(f.spacing().x() == Approx(0.01f));
  CHECK(f.spacing().y() == Approx(0.01f));
  CHECK(f.scale == 1.0f);
  CHECK(f.offset == 0.0f);
}

TEST_CASE("terrain.exr: flat run-up, 10 degree slope, plateau, five 5 cm steps",
          "[samples][terrain]") {
  const ikg::Ground g = terrain();
  const double slope = std::tan(10.0 * std::numbers::pi / 180.0);
  const float top = static_cast<float>(2.0 * slope);
  for (float x : {-0.3f, 0.0f, 0.09f, 0.3f}) {
    // Run-up: flat at 0.
    CHECK(g.height_at(x, -0.5f) == 0.0f);
    CHECK(g.normal_at(x, -0.5f) == ikg::Vec3::UnitY());
    // Slope: rises 10 degrees along +Z, the normal leans back towards -Z by 10 degrees.
    for (float z : {0.25f, 0.8f, 1.55f}) {
      CHECK(g.height_at(x, z) == Approx(slope * z).margin(1e-6));
      const ikg::Vec3 n = g.normal_at(x, z);
      CHECK(std::acos(n.y()) * 180.0 / std::numbers::pi == Approx(10.0).margin(1e-3));
      CHECK(n.x() == 0.0f);
      CHECK(n.z() < 0.0f);
    }
    // Plateau from z = 2 to 3.
    CHECK(g.height_at(x, 2.5f) == Approx(top).margin(1e-6));
    CHECK(g.normal_at(x, 2.5f) == ikg::Vec3::UnitY());
    // Steps: risers at z = 3.0, 3.6, ... 5.4, each a 1 cm ramp ending at the riser's z; treads
    // flat.
    for (int k = 0; k < 5; ++k) {
      const float riser = 3.0f + 0.6f * k;
      CHECK(g.height_at(x, riser - 0.02f) == Approx(top + 0.05f * k).margin(1e-6));
      CHECK(g.height_at(x, riser + 0.3f) == Approx(top + 0.05f * (k + 1)).margin(1e-6));
      CHECK(g.normal_at(x, riser + 0.3f) == ikg::Vec3::UnitY());
      CHECK(g.height_at(x, riser - 0.005f) == Approx(top + 0.05f * k + 0.025f).margin(1e-5));
    }
    // Beyond the far end: the last row continues.
    CHECK(g.height_at(x, 9.0f) == Approx(top + 0.25f).margin(1e-6));
  }
}

TEST_CASE("the terrain generator writes the same bytes every run", "[samples][terrain]") {
  ikg::test::TempDir dir("ikg-terrain");
  for (int run = 0; run < 2; ++run) {
    const fs::path out = dir / ("terrain" + std::to_string(run) + ".exr");
    const std::string command =
        std::string("'") + IKG_MAKE_TERRAIN_EXE + "' '" + out.string() + "' >/dev/null 2>&1";
    REQUIRE(std::system(command.c_str()) == 0);
    CHECK(ikg::test::read_file(out) == ikg::test::read_file(terrain_file()));
  }
}
