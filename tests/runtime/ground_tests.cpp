// Ground: plane and bilinear heightfield heights and normals, clamping, no NaN; heightfield EXR
// round trips and one-line errors for bad files.
#include <openexr.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "ikg/runtime/exr.h"
#include "ikg/runtime/ground.h"
#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;
using ikg::Ground;
using ikg::Heightfield;
using ikg::Vec2;
using ikg::Vec3;

// A w x h grid of heights in [-0.5, 0.5] from a fixed seed, placed off the origin with a scale and
// offset so that every placement term matters.
Heightfield random_field(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  Heightfield f;
  f.width = w;
  f.height = h;
  for (int i = 0; i < w * h; ++i) f.heights.push_back(u(rng));
  f.origin = Vec2(-1.25f, 0.5f);
  f.size = Vec2(0.3f * (w - 1), 0.2f * (h - 1));
  f.scale = 0.8f;
  f.offset = 0.1f;
  return f;
}

// The field's world height at texel (c, r), from the definition.
double texel_height(const Heightfield& f, int c, int r) {
  return static_cast<double>(f.scale) * f.heights[r * f.width + c] + f.offset;
}

bool one_line_naming(const std::string& message, const fs::path& path) {
  return message.find('\n') == std::string::npos && message.rfind(path.string() + ": ", 0) == 0;
}

// Overwrites bytes of a file at the first occurrence of `find` after `after`.
void patch(const fs::path& path, const std::string& after, const std::string& find,
           const std::string& replacement) {
  std::string bytes = ikg::test::read_file(path);
  const std::size_t anchor = bytes.find(after);
  REQUIRE(anchor != std::string::npos);
  const std::size_t at = bytes.find(find, anchor + after.size());
  REQUIRE(at != std::string::npos);
  bytes.replace(at, find.size(), replacement);
  ikg::test::write_file(path, bytes);
}

// A half's value from its bits, by the IEEE definition: an independent reference for the reader's
// conversion.
float half_value(std::uint16_t bits) {
  const int exponent = (bits >> 10) & 31, mantissa = bits & 1023;
  const float magnitude = exponent == 0
                              ? std::ldexp(static_cast<float>(mantissa), -24)
                              : std::ldexp(static_cast<float>(1024 + mantissa), exponent - 25);
  return bits & 0x8000 ? -magnitude : magnitude;
}

// A heightfield as another tool may write it: HALF channels (texels[c] for names[c], row-major),
// scanline or tiled (5 x 3 tiles, so that the edge tiles are partial), `compression`, and the
// data window from `min`. Written with OpenEXRCore's C API directly.
void write_half_image(const fs::path& path, const std::vector<std::string>& names,
                      const std::vector<std::vector<std::uint16_t>>& texels, int width, int height,
                      exr_attr_v2i_t min, bool tiled, exr_compression_t compression) {
  exr_context_t ctx = nullptr;
  exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
  REQUIRE(exr_start_write(&ctx, path.string().c_str(), EXR_WRITE_FILE_DIRECTLY, &init) == 0);
  int part = 0;
  REQUIRE(exr_add_part(ctx, nullptr, tiled ? EXR_STORAGE_TILED : EXR_STORAGE_SCANLINE, &part) == 0);
  const exr_attr_box2i_t window{min, {min.x + width - 1, min.y + height - 1}};
  const exr_attr_v2f_t centre{{{0.0f, 0.0f}}};
  REQUIRE(exr_initialize_required_attr(ctx, part, &window, &window, 1.0f, &centre, 1.0f,
                                       EXR_LINEORDER_INCREASING_Y, compression) == 0);
  if (tiled)
    REQUIRE(exr_set_tile_descriptor(ctx, part, 5, 3, EXR_TILE_ONE_LEVEL, EXR_TILE_ROUND_DOWN) == 0);
  for (const std::string& name : names)
    REQUIRE(exr_add_channel(ctx, part, name.c_str(), EXR_PIXEL_HALF, EXR_PERCEPTUALLY_LOGARITHMIC,
                            1, 1) == 0);
  REQUIRE(exr_write_header(ctx) == 0);
  // Each chunk with its place from the data window's min (OpenEXR 3.1 gives a tile's indices as
  // its start).
  std::vector<std::pair<exr_chunk_info_t, exr_attr_v2i_t>> chunks;
  if (tiled) {
    for (int ty = 0; ty < (height + 2) / 3; ++ty)
      for (int tx = 0; tx < (width + 4) / 5; ++tx) {
        auto& [chunk, at] =
            chunks.emplace_back(exr_chunk_info_t{}, exr_attr_v2i_t{{{5 * tx, 3 * ty}}});
        REQUIRE(exr_write_tile_chunk_info(ctx, part, tx, ty, 0, 0, &chunk) == 0);
      }
  } else {
    int32_t lines = 0;
    REQUIRE(exr_get_scanlines_per_chunk(ctx, part, &lines) == 0);
    for (int y = 0; y < height; y += lines) {
      auto& [chunk, at] = chunks.emplace_back(exr_chunk_info_t{}, exr_attr_v2i_t{{{0, y}}});
      REQUIRE(exr_write_scanline_chunk_info(ctx, part, min.y + y, &chunk) == 0);
    }
  }
  exr_encode_pipeline_t encoder = EXR_ENCODE_PIPELINE_INITIALIZER;
  for (std::size_t i = 0; i < chunks.size(); ++i) {
    const auto& [chunk, at] = chunks[i];
    REQUIRE((i == 0 ? exr_encoding_initialize(ctx, part, &chunk, &encoder)
                    : exr_encoding_update(ctx, part, &chunk, &encoder)) == 0);
    REQUIRE((at.x + chunk.width <= width && at.y + chunk.height <= height));
    for (int c = 0; c < encoder.channel_count; ++c) {
      exr_coding_channel_info_t& channel = encoder.channels[c];
      const auto index =
          std::find(names.begin(), names.end(), channel.channel_name) - names.begin();
      channel.user_data_type = EXR_PIXEL_HALF;
      channel.user_bytes_per_element = 2;
      channel.user_pixel_stride = 2;
      channel.user_line_stride = 2 * width;
      channel.encode_from_ptr =
          reinterpret_cast<const uint8_t*>(texels[index].data() + at.y * width + at.x);
    }
    if (i == 0) REQUIRE(exr_encoding_choose_default_routines(ctx, part, &encoder) == 0);
    REQUIRE(exr_encoding_run(ctx, part, &encoder) == 0);
  }
  REQUIRE(exr_encoding_destroy(ctx, &encoder) == 0);
  REQUIRE(exr_finish(&ctx) == 0);
}
}  // namespace

TEST_CASE("a tilted plane holds the points with dot(n, p) = height", "[runtime][ground]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-5.0f, 5.0f);
  for (const Vec3& normal :
       {Vec3(0, 1, 0), Vec3(0.2f, 1, -0.1f), Vec3(-0.5f, 0.4f, 0.3f), Vec3(0, 2, 0)}) {
    const Vec3 n = normal.normalized();
    const Ground g = Ground::plane(0.3f, normal);
    CHECK(g.kind() == Ground::Kind::plane);
    for (int i = 0; i < 50; ++i) {
      const float x = u(rng), z = u(rng);
      const Vec3 p(x, g.height_at(x, z), z);
      CHECK(n.dot(p) == Approx(0.3f).margin(1e-5));
      CHECK((g.normal_at(x, z) - n).norm() < 1e-6f);
      const Vec3 q(x, u(rng), z);
      CHECK(g.height_above(q) == Approx(q.y() - p.y()).margin(1e-5));
      CHECK((g.project(q) - p).norm() < 1e-6f);
    }
  }
  CHECK(Ground().height_at(3, -2) == 0.0f);
  CHECK(Ground::check_plane_normal(Vec3(0, 1, 0)).ok());
  CHECK_FALSE(Ground::check_plane_normal(Vec3(1, 0, 0)).ok());
  CHECK_FALSE(Ground::check_plane_normal(Vec3(0, -1, 0)).ok());
  CHECK_FALSE(Ground::check_plane_normal(Vec3(0, 0, 0)).ok());
  CHECK_FALSE(Ground::check_plane_normal(Vec3(0, std::nanf(""), 0)).ok());
}

TEST_CASE("a heightfield is exact at texel centres and bilinear between", "[runtime][ground]") {
  const Heightfield f = random_field(7, 5, 11);
  auto ground = Ground::heightfield(f);
  REQUIRE(ground.ok());
  const Vec2 step = f.spacing();
  for (int r = 0; r < f.height; ++r)
    for (int c = 0; c < f.width; ++c)
      CHECK(ground->height_at(f.origin.x() + c * step.x(), f.origin.y() + r * step.y()) ==
            Approx(texel_height(f, c, r)).margin(1e-6));

  std::mt19937 rng(12);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int i = 0; i < 200; ++i) {
    const int c = static_cast<int>(u(rng) * (f.width - 1)),
              r = static_cast<int>(u(rng) * (f.height - 1));
    const double a = u(rng), b = u(rng);
    const float x = f.origin.x() + static_cast<float>((c + a) * step.x());
    const float z = f.origin.y() + static_cast<float>((r + b) * step.y());
    // The bilinear blend of the cell's corners, weighted by (1-a, a) x (1-b, b).
    const double expected =
        (1 - a) * (1 - b) * texel_height(f, c, r) + a * (1 - b) * texel_height(f, c + 1, r) +
        (1 - a) * b * texel_height(f, c, r + 1) + a * b * texel_height(f, c + 1, r + 1);
    CHECK(ground->height_at(x, z) == Approx(expected).margin(2e-5));
  }
}

TEST_CASE("heightfield normals are the finite-difference gradient of height_at",
          "[runtime][ground]") {
  const Heightfield f = random_field(9, 6, 21);
  auto ground = Ground::heightfield(f);
  REQUIRE(ground.ok());
  const Vec2 step = f.spacing();
  std::mt19937 rng(22);
  std::uniform_real_distribution<float> u(0.05f, 0.95f);  // away from cell edges, where slopes jump
  std::uniform_int_distribution<int> cx(0, f.width - 2), cz(0, f.height - 2);
  for (int i = 0; i < 200; ++i) {
    const float x = f.origin.x() + (cx(rng) + u(rng)) * step.x();
    const float z = f.origin.y() + (cz(rng) + u(rng)) * step.y();
    const float e = 1e-3f;
    const double gx = (ground->height_at(x + e, z) - ground->height_at(x - e, z)) / (2.0 * e);
    const double gz = (ground->height_at(x, z + e) - ground->height_at(x, z - e)) / (2.0 * e);
    const Vec3 expected = Vec3(static_cast<float>(-gx), 1.0f, static_cast<float>(-gz)).normalized();
    const Vec3 n = ground->normal_at(x, z);
    CHECK(n.norm() == Approx(1.0f).margin(1e-6));
    CHECK((n - expected).norm() < 2e-3f);
  }
}

TEST_CASE("outside its extent a heightfield continues its border texels flat",
          "[runtime][ground]") {
  const Heightfield f = random_field(5, 4, 31);
  auto ground = Ground::heightfield(f);
  REQUIRE(ground.ok());
  const Vec2 step = f.spacing();
  const float x_last = f.origin.x() + f.size.x();
  for (int r = 0; r < f.height; ++r) {
    const float z = f.origin.y() + r * step.y();
    CHECK(ground->height_at(f.origin.x() - 3.0f, z) == Approx(texel_height(f, 0, r)).margin(1e-6));
    CHECK(ground->height_at(x_last + 10.0f, z) ==
          Approx(texel_height(f, f.width - 1, r)).margin(1e-6));
  }
  CHECK(ground->height_at(-100, -100) == Approx(texel_height(f, 0, 0)).margin(1e-6));
  CHECK(ground->height_at(100, 100) ==
        Approx(texel_height(f, f.width - 1, f.height - 1)).margin(1e-6));
  // Flat along a clamped axis, sloped along the other: the normal follows height_at.
  const float z_mid = f.origin.y() + 1.5f * step.y();
  const Vec3 n = ground->normal_at(x_last + 1.0f, z_mid);
  CHECK(n.x() == 0.0f);
  const double gz = (texel_height(f, f.width - 1, 2) - texel_height(f, f.width - 1, 1)) / step.y();
  CHECK(n.z() == Approx(-gz / std::sqrt(1 + gz * gz)).margin(1e-5));
  CHECK(ground->normal_at(-50, -50) == Vec3::UnitY());
}

TEST_CASE("ground queries never give NaN for finite input", "[runtime][ground]") {
  const float big = std::numeric_limits<float>::max();
  const std::vector<float> coordinates{0.0f, 1e30f, -1e30f, big, -big, 3e38f, -3e38f, 1e-30f};
  auto field = Ground::heightfield(random_field(4, 4, 41));
  REQUIRE(field.ok());
  const std::vector<Ground> grounds{Ground::plane(1e30f, Vec3(0.7f, 0.01f, -0.7f)),
                                    Ground::plane(0.0f, Vec3(0, 1, 0)), *field};
  for (const Ground& g : grounds)
    for (float x : coordinates)
      for (float z : coordinates)
        for (float y : {0.0f, big, -big}) {
          CHECK(std::isfinite(g.height_at(x, z)));
          CHECK(g.normal_at(x, z).allFinite());
          CHECK(std::isfinite(g.height_above(Vec3(x, y, z))));
          CHECK(g.project(Vec3(x, y, z)).allFinite());
        }
}

TEST_CASE("a heightfield one texel wide is constant along that axis", "[runtime][ground]") {
  Heightfield f;
  f.width = 1;
  f.height = 3;
  f.heights = {0.0f, 0.1f, 0.3f};
  f.size = Vec2(0.0f, 2.0f);
  auto g = Ground::heightfield(f);
  REQUIRE(g.ok());
  CHECK(g->height_at(-7, 0.5f) == Approx(0.05f));
  CHECK(g->height_at(9, 1.5f) == Approx(0.2f));
  CHECK(g->normal_at(3, 0.5f).x() == 0.0f);
}

TEST_CASE("heightfields that cannot be sampled are refused", "[runtime][ground]") {
  Heightfield f = random_field(3, 3, 51);
  CHECK(Ground::heightfield(f).ok());
  Heightfield empty;
  CHECK_FALSE(Ground::heightfield(empty).ok());
  Heightfield bad = f;
  bad.heights.pop_back();
  CHECK(Ground::heightfield(bad).error().message.rfind("heightfield.heights:", 0) == 0);
  bad = f;
  bad.heights[4] = std::nanf("");
  CHECK(Ground::heightfield(bad).error().message.find("texel (1, 1)") != std::string::npos);
  bad = f;
  bad.size = Vec2(0.0f, 1.0f);
  CHECK(Ground::heightfield(bad).error().message.rfind("heightfield.size:", 0) == 0);
  bad = f;
  bad.scale = std::numeric_limits<float>::infinity();
  CHECK_FALSE(Ground::heightfield(bad).ok());
}

TEST_CASE("a heightfield EXR round-trips, the same bytes every time", "[runtime][ground][exr]") {
  ikg::test::TempDir dir("ikg-ground");
  const Heightfield f = random_field(13, 8, 61);
  const fs::path a = dir / "a.exr", b = dir / "b.exr";
  const ikg::Status written = ikg::write_heightfield(a, f);
  INFO((written.ok() ? std::string() : written.error().message));
  REQUIRE(written.ok());
  auto read = ikg::read_heightfield(a);
  INFO((read.ok() ? std::string() : read.error().message));
  REQUIRE(read.ok());
  CHECK(read->width == f.width);
  CHECK(read->height == f.height);
  CHECK(read->heights == f.heights);
  CHECK(read->origin == f.origin);
  CHECK(read->size == f.size);
  CHECK(read->scale == f.scale);
  CHECK(read->offset == f.offset);
  // Written again from what was read: identical bytes, twice.
  REQUIRE(ikg::write_heightfield(b, *read).ok());
  CHECK(ikg::test::read_file(a) == ikg::test::read_file(b));
  REQUIRE(ikg::write_heightfield(b, f).ok());
  CHECK(ikg::test::read_file(a) == ikg::test::read_file(b));
  std::size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir.path())) files += entry.is_regular_file();
  CHECK(files == 2);  // no temporary left behind
}

TEST_CASE("a heightfield EXR without placement attributes takes the documented defaults",
          "[runtime][ground][exr]") {
  ikg::test::TempDir dir("ikg-ground");
  const fs::path path = dir / "plain.exr";
  Heightfield f = random_field(4, 3, 71);
  REQUIRE(ikg::write_heightfield(path, f).ok());
  // Renaming the attributes hides them from the reader without changing the header's layout.
  for (const char* name : {"ikg.heightfield.origin", "ikg.heightfield.size",
                           "ikg.heightfield.scale", "ikg.heightfield.offset"}) {
    std::string renamed = name;
    renamed[0] = 'x';
    patch(path, "", name, renamed);
  }
  auto read = ikg::read_heightfield(path);
  INFO((read.ok() ? std::string() : read.error().message));
  REQUIRE(read.ok());
  CHECK(read->origin == Vec2(0, 0));
  CHECK(read->size == Vec2(3, 2));
  CHECK(read->scale == 1.0f);
  CHECK(read->offset == 0.0f);
  CHECK(read->heights == f.heights);
}

TEST_CASE("a heightfield EXR from another tool: half texels, tiles, an offset data window",
          "[runtime][ground][exr]") {
  // Half bits from a fixed seed (every finite value, subnormals too), each file read against the
  // IEEE definition: texel (min.x, min.y) is texel (0, 0), and only the height channel is taken.
  std::mt19937 rng(4409);
  ikg::test::TempDir dir("ikg-ground");
  const auto random_half = [&] {
    std::uint16_t bits = 0;
    do bits = static_cast<std::uint16_t>(rng());
    while (((bits >> 10) & 31) == 31);  // not infinite or NaN
    return bits;
  };
  const std::vector<std::vector<std::string>> channel_sets = {
      {"depth"}, {"B", "G", "R"}, {"Y", "height", "z"}, {"A", "Y"}};
  const std::vector<std::string> chosen = {"depth", "R", "height", "Y"};
  int files = 0;
  for (const bool tiled : {false, true}) {
    for (const exr_compression_t compression :
         {EXR_COMPRESSION_NONE, EXR_COMPRESSION_RLE, EXR_COMPRESSION_ZIPS, EXR_COMPRESSION_ZIP,
          EXR_COMPRESSION_PIZ, EXR_COMPRESSION_PXR24}) {
      for (std::size_t set = 0; set < channel_sets.size(); ++set) {
        const int width = std::uniform_int_distribution<int>(1, 23)(rng);
        const int height = std::uniform_int_distribution<int>(1, 41)(rng);
        const exr_attr_v2i_t min{{{std::uniform_int_distribution<int>(-50, 50)(rng),
                                   std::uniform_int_distribution<int>(-50, 50)(rng)}}};
        const std::vector<std::string>& names = channel_sets[set];
        std::vector<std::vector<std::uint16_t>> texels(names.size());
        for (auto& channel : texels)
          for (int i = 0; i < width * height; ++i) channel.push_back(random_half());
        const fs::path path = dir / ("f" + std::to_string(files++) + ".exr");
        INFO(path.filename().string()
             << ": " << width << "x" << height << " from (" << min.x << ", " << min.y << "), tiled "
             << tiled << ", compression " << compression << ", " << chosen[set]);
        write_half_image(path, names, texels, width, height, min, tiled, compression);
        const auto read = ikg::read_heightfield(path);
        INFO((read.ok() ? std::string() : read.error().message));
        REQUIRE(read.ok());
        CHECK(read->width == width);
        CHECK(read->height == height);
        CHECK(read->size == Vec2(width - 1.0f, height - 1.0f));
        const auto& expected =
            texels[std::find(names.begin(), names.end(), chosen[set]) - names.begin()];
        int wrong = 0;
        for (int i = 0; i < width * height; ++i)
          wrong += read->heights[i] != half_value(expected[i]);
        CHECK(wrong == 0);
      }
    }
  }
}

TEST_CASE("bad heightfield files: one line naming the file", "[runtime][ground][exr]") {
  ikg::test::TempDir dir("ikg-ground");
  auto expect_error = [](const fs::path& path, const std::string& part) {
    auto r = ikg::read_heightfield(path);
    REQUIRE_FALSE(r.ok());
    CAPTURE(r.error().message);
    CHECK(one_line_naming(r.error().message, path));
    CHECK(r.error().message.find(part) != std::string::npos);
  };
  expect_error(dir / "missing.exr", "no such file");

  ikg::test::write_file(dir / "text.exr", "this is not an OpenEXR file\n");
  expect_error(dir / "text.exr", "cannot read");

  // An unsigned-integer channel: the chlist's pixel type of "Y" (FLOAT = 2) patched to UINT (0).
  const fs::path uint_file = dir / "uint.exr";
  REQUIRE(ikg::write_heightfield(uint_file, random_field(3, 3, 81)).ok());
  patch(uint_file, std::string("chlist\0", 7), std::string("Y\0\x02", 3),
        std::string("Y\0\x00", 3));
  expect_error(uint_file, "channels.Y: unsigned integer");

  // Several channels, none of them a height: an animation texture's RGBA with R renamed S (the
  // channel list stays sorted).
  ikg::Skeleton skeleton;
  skeleton.names = {"root"};
  skeleton.parents = {-1};
  skeleton.subtree_end = {1};
  skeleton.rest = {ikg::Transform{}};
  skeleton.inverse_bind = {ikg::Mat4::Identity()};
  skeleton.gltf_node = {0};
  skeleton.in_skin = {1};
  const std::vector<float> times{0.0f, 0.5f};
  const std::vector<ikg::Transform> frames(2);
  const fs::path rgba = dir / "rgba.exr";
  const ikg::Status texture = ikg::write_animation_texture(rgba, skeleton, times, frames, 2.0f);
  INFO((texture.ok() ? std::string() : texture.error().message));
  REQUIRE(texture.ok());
  REQUIRE(ikg::read_heightfield(rgba).ok());  // R is taken as the height
  patch(rgba, std::string("chlist\0", 7), std::string("R\0", 2), std::string("S\0", 2));
  expect_error(rgba, "channels: 4 channels (A, B, G, S) and none named height, Y or R");

  // A zero-size data window (max.x = min.x - 1).
  const fs::path empty = dir / "empty.exr";
  REQUIRE(ikg::write_heightfield(empty, random_field(3, 3, 91)).ok());
  {
    std::string bytes = ikg::test::read_file(empty);
    const std::string key("dataWindow\0box2i\0", 17);
    const std::size_t at = bytes.find(key);
    REQUIRE(at != std::string::npos);
    const std::int32_t max_x = -1;  // min.x is 0
    std::memcpy(bytes.data() + at + key.size() + 4 + 8, &max_x, 4);
    ikg::test::write_file(empty, bytes);
  }
  expect_error(empty, "");

  // Nothing to write: one line naming the file, and no file.
  const fs::path none = dir / "none.exr";
  const ikg::Status refused = ikg::write_heightfield(none, Heightfield{});
  REQUIRE_FALSE(refused.ok());
  CHECK(one_line_naming(refused.error().message, none));
  CHECK_FALSE(fs::exists(none));
}
