// OpenEXR animation textures: round trip against FK × inverse bind, determinism, one-line errors.
#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "ikg/runtime/runtime.h"
#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;

struct Walker {
  ikg::GltfDocument doc;
  ikg::BakedClip clip;
  float fps = 0.0f;
};

// The bundled walker's Walk clip sampled at its key rate, as the baker would hand it over.
Walker walker() {
  auto doc = ikg::load_gltf(ikg::test::sample_character());
  REQUIRE(doc.ok());
  Walker w{std::move(*doc), {}, 0.0f};
  auto index = w.doc.find_clip("Walk");
  REQUIRE(index.ok());
  const ikg::Skeleton& skeleton = w.doc.skeletons[0];
  const ikg::Clip bound = ikg::bind(w.doc.clips[*index], skeleton);
  w.fps = ikg::key_rate(bound);
  w.clip.name = "Walk";
  w.clip.times = ikg::frame_times(bound, w.fps);
  w.clip.frames.resize(w.clip.times.size() * skeleton.joint_count());
  ikg::SamplingCache cache;
  for (std::size_t f = 0; f < w.clip.times.size(); ++f)
    ikg::sample(
        bound, skeleton, w.clip.times[f], cache,
        std::span(w.clip.frames).subspan(f * skeleton.joint_count(), skeleton.joint_count()));
  return w;
}

// Model-space matrices by walking the parents, independently of local_to_model.
std::vector<ikg::Mat4> model_matrices(const ikg::Skeleton& s,
                                      std::span<const ikg::Transform> local) {
  std::vector<ikg::Mat4> model(s.joint_count());
  for (int j = 0; j < s.joint_count(); ++j)
    model[j] = s.parents[j] < 0 ? local[j].matrix() : model[s.parents[j]] * local[j].matrix();
  return model;
}

std::set<std::string> listing(const fs::path& folder) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder))
    names.insert(entry.path().filename().string());
  return names;
}

bool one_line_naming(const std::string& message, const fs::path& path) {
  return message.find('\n') == std::string::npos && message.rfind(path.string() + ": ", 0) == 0;
}

}  // namespace

TEST_CASE("an animation texture round-trips the walker's skinning matrices", "[runtime][exr]") {
  const Walker w = walker();
  const ikg::Skeleton& skeleton = w.doc.skeletons[0];
  const int joints = skeleton.joint_count();
  const int frames = static_cast<int>(w.clip.times.size());
  REQUIRE(frames > 10);
  ikg::test::TempDir dir;
  const fs::path path = dir / "walk.exr";
  const ikg::Status written = ikg::write_animation_texture(path, skeleton, w.clip, w.fps);
  INFO((written.ok() ? std::string() : written.error().message));
  REQUIRE(written.ok());
  CHECK(listing(dir.path()) == std::set<std::string>{"walk.exr"});  // no temporary left behind

  const auto texture = ikg::read_animation_texture(path);
  INFO((texture.ok() ? std::string() : texture.error().message));
  REQUIRE(texture.ok());
  CHECK(texture->layout_version == 1);
  CHECK(texture->fps == w.fps);
  CHECK(texture->clip == "Walk");
  CHECK(texture->joint_names == skeleton.names);
  CHECK(texture->times == w.clip.times);
  CHECK(texture->width() == 3 * joints);
  CHECK(texture->height() == frames);
  REQUIRE(texture->texels.size() == static_cast<std::size_t>(3 * joints * frames * 4));

  float max_error = 0.0f;
  for (int f = 0; f < frames; ++f) {
    const auto model =
        model_matrices(skeleton, std::span(w.clip.frames).subspan(f * joints, joints));
    for (int j = 0; j < joints; ++j) {
      const ikg::Mat4 expected = model[j] * skeleton.inverse_bind[j];
      const Eigen::Matrix<float, 3, 4> got = texture->matrix(f, j);
      const float scale = std::max(1.0f, expected.topRows<3>().cwiseAbs().maxCoeff());
      max_error = std::max(max_error, (got - expected.topRows<3>()).cwiseAbs().maxCoeff() / scale);
      // The texels hold the rows: texel 3j + r is row r.
      const float* texel =
          texture->texels.data() + (static_cast<std::size_t>(f) * 3 * joints + 3 * j + 1) * 4;
      CHECK(texel[3] == got(1, 3));
    }
  }
  CHECK(max_error < 1e-5f);
}

TEST_CASE("the rest pose bakes to identity skinning matrices for the skin's joints",
          "[runtime][exr]") {
  const Walker w = walker();
  const ikg::Skeleton& skeleton = w.doc.skeletons[0];
  ikg::test::TempDir dir;
  REQUIRE(ikg::write_animation_texture(dir / "rest.exr", skeleton, std::vector<float>{0.0f},
                                       skeleton.rest, 30.0f)
              .ok());
  const auto texture = ikg::read_animation_texture(dir / "rest.exr");
  REQUIRE(texture.ok());
  CHECK(texture->clip.empty());
  for (int j = 0; j < skeleton.joint_count(); ++j) {
    if (!skeleton.in_skin[j]) continue;
    INFO(skeleton.names[j]);
    CHECK((texture->matrix(0, j) - Eigen::Matrix<float, 3, 4>::Identity()).cwiseAbs().maxCoeff() <
          1e-4f);
  }
}

TEST_CASE("animation textures are deterministic byte for byte", "[runtime][exr]") {
  const Walker w = walker();
  ikg::test::TempDir dir;
  REQUIRE(ikg::write_animation_texture(dir / "a.exr", w.doc.skeletons[0], w.clip, w.fps).ok());
  REQUIRE(
      ikg::write_animation_texture(dir / "other name.exr", w.doc.skeletons[0], w.clip, w.fps).ok());
  const std::string a = ikg::test::read_file(dir / "a.exr");
  CHECK(a.size() > 1000);
  CHECK(a.compare(0, 4, "\x76\x2f\x31\x01") == 0);  // the EXR magic number
  CHECK(a == ikg::test::read_file(dir / "other name.exr"));
}

TEST_CASE("animation texture errors are one line naming the file, and nothing is left behind",
          "[runtime][exr]") {
  const Walker w = walker();
  const ikg::Skeleton& skeleton = w.doc.skeletons[0];
  ikg::test::TempDir dir;

  SECTION("a folder that does not exist") {
    const fs::path path = dir / "missing" / "walk.exr";
    const auto r = ikg::write_animation_texture(path, skeleton, w.clip, w.fps);
    REQUIRE_FALSE(r.ok());
    CHECK(one_line_naming(r.error().message, path));
    CHECK(listing(dir.path()).empty());
  }
  SECTION("a path that is a folder") {
    fs::create_directory(dir / "taken.exr");
    const auto r = ikg::write_animation_texture(dir / "taken.exr", skeleton, w.clip, w.fps);
    REQUIRE_FALSE(r.ok());
    CHECK(one_line_naming(r.error().message, dir / "taken.exr"));
    CHECK(listing(dir.path()) == std::set<std::string>{"taken.exr"});
    CHECK(fs::is_empty(dir / "taken.exr"));
  }
  SECTION("frames that do not match the skeleton") {
    ikg::BakedClip bad = w.clip;
    bad.frames.pop_back();
    const auto r = ikg::write_animation_texture(dir / "bad.exr", skeleton, bad, w.fps);
    REQUIRE_FALSE(r.ok());
    CHECK(one_line_naming(r.error().message, dir / "bad.exr"));
    CHECK(r.error().message.find("joints") != std::string::npos);
    CHECK(listing(dir.path()).empty());
  }
  SECTION("a bad frame rate") {
    const auto r = ikg::write_animation_texture(dir / "bad.exr", skeleton, w.clip, 0.0f);
    REQUIRE_FALSE(r.ok());
    CHECK(one_line_naming(r.error().message, dir / "bad.exr"));
    CHECK(listing(dir.path()).empty());
  }
  SECTION("a joint name or clip name holding a NUL byte, which an EXR string cannot hold") {
    ikg::Skeleton named = skeleton;
    named.names[1] = std::string("hip\0s", 5);
    const auto r = ikg::write_animation_texture(dir / "nul.exr", named, w.clip, w.fps);
    REQUIRE_FALSE(r.ok());
    CHECK(one_line_naming(r.error().message, dir / "nul.exr"));
    CHECK(r.error().message.find("ikg.jointNames: joint 1") != std::string::npos);
    ikg::BakedClip clip = w.clip;
    clip.name = std::string("Walk\0", 5);
    const auto c = ikg::write_animation_texture(dir / "nul.exr", skeleton, clip, w.fps);
    REQUIRE_FALSE(c.ok());
    CHECK(c.error().message.find("ikg.clip:") != std::string::npos);
    CHECK(listing(dir.path()).empty());
  }
  SECTION("reading a file that does not exist") {
    const auto r = ikg::read_animation_texture(dir / "nope.exr");
    REQUIRE_FALSE(r.ok());
    CHECK(one_line_naming(r.error().message, dir / "nope.exr"));
  }
  SECTION("reading a file that is not EXR") {
    ikg::test::write_file(dir / "text.exr", "not an image\nat all\n");
    const auto r = ikg::read_animation_texture(dir / "text.exr");
    REQUIRE_FALSE(r.ok());
    CHECK(one_line_naming(r.error().message, dir / "text.exr"));
  }
  SECTION("reading a truncated texture") {
    REQUIRE(ikg::write_animation_texture(dir / "whole.exr", skeleton, w.clip, w.fps).ok());
    const std::string bytes = ikg::test::read_file(dir / "whole.exr");
    ikg::test::write_file(dir / "cut.exr", bytes.substr(0, bytes.size() / 2));
    const auto r = ikg::read_animation_texture(dir / "cut.exr");
    REQUIRE_FALSE(r.ok());
    CHECK(one_line_naming(r.error().message, dir / "cut.exr"));
  }
}

TEST_CASE("an EXR header claiming more than the file holds is refused at once, by name",
          "[runtime][exr]") {
  // OpenEXR allocated what an attribute's size claimed before failing: ikg.clip claiming 2 GB took
  // 2 GB and 7-8 s. Every attribute of the walker's texture, given a random size past the end.
  const Walker w = walker();
  ikg::test::TempDir dir;
  const fs::path good = dir / "good.exr";
  REQUIRE(ikg::write_animation_texture(good, w.doc.skeletons[0], w.clip, w.fps).ok());
  const std::string bytes = ikg::test::read_file(good);
  REQUIRE(ikg::read_animation_texture(good).ok());
  REQUIRE(ikg::read_heightfield(good).ok());

  std::mt19937 rng(7321);
  const fs::path bad = dir / "bad.exr";
  for (const std::string name :
       {"channels", "compression", "dataWindow", "displayWindow", "lineOrder", "pixelAspectRatio",
        "screenWindowCenter", "screenWindowWidth", "ikg.clip", "ikg.fps", "ikg.frameCount",
        "ikg.frameTimes", "ikg.jointCount", "ikg.jointNames", "ikg.layoutVersion"}) {
    const std::size_t at = bytes.find(name + '\0');
    REQUIRE(at != std::string::npos);
    const std::size_t size_at = bytes.find('\0', at + name.size() + 1) + 1;  // past the type
    for (int trial = 0; trial < 4; ++trial) {
      const std::uint32_t claimed = std::uniform_int_distribution<std::uint32_t>(
          static_cast<std::uint32_t>(bytes.size()), 0x7fffffffu)(rng);
      std::string patched = bytes;
      std::memcpy(patched.data() + size_at, &claimed, 4);
      ikg::test::write_file(bad, patched);
      INFO(name << " claiming " << claimed << " bytes");
      const auto start = std::chrono::steady_clock::now();
      const auto texture = ikg::read_animation_texture(bad);
      const auto field = ikg::read_heightfield(bad);
      CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(1));
      REQUIRE_FALSE(texture.ok());
      REQUIRE_FALSE(field.ok());
      const std::string expected = bad.string() + ": " + name + ": a ";
      CHECK(texture.error().message.starts_with(expected));
      CHECK(field.error().message == texture.error().message);
      CHECK(one_line_naming(texture.error().message, bad));
    }
  }
}

TEST_CASE("an EXR data window too large for its file is refused before OpenEXR sizes it",
          "[runtime][exr]") {
  ikg::Heightfield field;
  field.width = field.height = 4;
  field.size = ikg::Vec2(3.0f, 3.0f);
  field.heights.assign(16, 0.0f);
  ikg::test::TempDir dir;
  REQUIRE(ikg::write_heightfield(dir / "good.exr", field).ok());
  const std::string bytes = ikg::test::read_file(dir / "good.exr");
  const std::string key("dataWindow\0box2i\0", 17);
  const std::size_t at = bytes.find(key);
  REQUIRE(at != std::string::npos);
  const auto with_max = [&](std::int32_t max_x, std::int32_t max_y) {
    std::string patched = bytes;
    std::memcpy(patched.data() + at + key.size() + 4 + 8, &max_x, 4);
    std::memcpy(patched.data() + at + key.size() + 4 + 12, &max_y, 4);
    ikg::test::write_file(dir / "bad.exr", patched);
    const auto start = std::chrono::steady_clock::now();
    auto r = ikg::read_heightfield(dir / "bad.exr");
    CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(1));
    REQUIRE_FALSE(r.ok());
    CHECK(one_line_naming(r.error().message, dir / "bad.exr"));
    return r.error().message;
  };
  // 2^24 rows of ZIP (16 per chunk) need a 8 MiB offset table in a file of a few hundred bytes.
  CHECK(with_max(3, (1 << 24) - 1) ==
        (dir / "bad.exr").string() + ": dataWindow: 4x16777216 texels need an offset table of " +
            "1048576 chunks, past the end of the file (" + std::to_string(bytes.size()) +
            " bytes)");
  // 2^31 texels in one row: one chunk, but a line buffer of 8 GiB.
  CHECK(with_max(0x7ffffffe, 0) ==
        (dir / "bad.exr").string() + ": dataWindow: 2147483647x1 texels is too large");
}

TEST_CASE("a truncated or corrupted EXR gives one line naming the file, never a crash",
          "[runtime][exr]") {
  // Every cut point of the header and the first chunks, then spaced through the pixels; then single
  // bytes overwritten at random (fixed seed). Both readers, on a texture and on a heightfield.
  const Walker w = walker();
  ikg::test::TempDir dir;
  ikg::Heightfield field;
  field.width = 19;
  field.height = 37;  // three ZIP chunks, the last one partial
  for (int i = 0; i < field.width * field.height; ++i) field.heights.push_back(0.01f * (i % 97));
  field.size = ikg::Vec2(1.8f, 3.6f);
  REQUIRE(
      ikg::write_animation_texture(dir / "texture.exr", w.doc.skeletons[0], w.clip, w.fps).ok());
  REQUIRE(ikg::write_heightfield(dir / "field.exr", field).ok());
  std::mt19937 rng(9127);
  const fs::path bad = dir / "bad.exr";
  const auto expect_one_line_or_ok = [&](const std::string& bytes, bool must_fail) {
    ikg::test::write_file(bad, bytes);
    const auto texture = ikg::read_animation_texture(bad);
    const auto heights = ikg::read_heightfield(bad);
    if (must_fail) {
      CHECK_FALSE(texture.ok());
      CHECK_FALSE(heights.ok());
    }
    if (!texture.ok()) CHECK(one_line_naming(texture.error().message, bad));
    if (!heights.ok()) CHECK(one_line_naming(heights.error().message, bad));
  };
  for (const char* name : {"texture.exr", "field.exr"}) {
    const std::string bytes = ikg::test::read_file(dir / name);
    // Found by fuzzing: a type name holding a newline was quoted into the message as it was.
    const std::string key("dataWindow\0box2i\0", 17);
    const std::size_t window = bytes.find(key);
    REQUIRE(window != std::string::npos);
    for (const std::uint32_t claimed : {16u, 1u << 20}) {
      std::string patched = bytes;
      patched.replace(window, key.size(), std::string("dataWindow\0bo\nxi\0", 17));
      std::memcpy(patched.data() + window + key.size(), &claimed, 4);
      expect_one_line_or_ok(patched, true);
    }
    INFO(name << ", " << bytes.size() << " bytes");
    for (std::size_t cut = 0; cut < bytes.size(); cut += cut < 2048 ? 1 : 97) {
      INFO("cut at " << cut);
      expect_one_line_or_ok(bytes.substr(0, cut), true);
    }
    for (int trial = 0; trial < 400; ++trial) {
      std::string patched = bytes;
      const std::size_t at = std::uniform_int_distribution<std::size_t>(0, bytes.size() - 1)(rng);
      patched[at] = static_cast<char>(rng());
      INFO("byte " << at << " set to "
                   << static_cast<int>(static_cast<unsigned char>(patched[at])));
      expect_one_line_or_ok(patched, false);
    }
  }
}
