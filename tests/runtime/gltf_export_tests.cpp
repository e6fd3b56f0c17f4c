// glTF export: baked clips written into a copy of the document, read back, and compared.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "ikg/runtime/runtime.h"
#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::set<std::string> folder_listing(const fs::path& folder) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder)) {
    names.insert(entry.path().filename().string());
  }
  return names;
}

json document_json(const fs::path& path) {
  const std::string bytes = ikg::test::read_file(path);
  if (bytes.compare(0, 4, "glTF") == 0) {
    std::uint32_t length;
    std::memcpy(&length, bytes.data() + 12, 4);
    return json::parse(bytes.substr(20, length));
  }
  return json::parse(bytes);
}

// The bytes of a bufferView of a .glb (its BIN chunk) or a .gltf (its one external .bin).
std::string view_bytes(const fs::path& path, const json& doc, int view_index) {
  const std::string bytes = ikg::test::read_file(path);
  std::string buffer;
  if (bytes.compare(0, 4, "glTF") == 0) {
    std::uint32_t json_length, bin_length;
    std::memcpy(&json_length, bytes.data() + 12, 4);
    std::memcpy(&bin_length, bytes.data() + 20 + json_length, 4);
    buffer = bytes.substr(28 + json_length, bin_length);
  } else {
    buffer = ikg::test::read_file(path.parent_path() / doc["buffers"][0]["uri"].get<std::string>());
  }
  const json& view = doc["bufferViews"][view_index];
  REQUIRE(view["buffer"] == 0);
  return buffer.substr(view.value("byteOffset", 0), view["byteLength"].get<std::size_t>());
}

std::vector<ikg::Transform> sample_frames(const ikg::Clip& clip, const ikg::Skeleton& skeleton,
                                          const std::vector<float>& times) {
  const ikg::Clip bound = ikg::bind(clip, skeleton);
  ikg::SamplingCache cache;
  std::vector<ikg::Transform> frames;
  std::vector<ikg::Transform> pose(skeleton.rest.size());
  for (float t : times) {
    ikg::sample(bound, skeleton, t, cache, pose);
    frames.insert(frames.end(), pose.begin(), pose.end());
  }
  return frames;
}

std::vector<ikg::Mat4> world_frames(const ikg::Skeleton& skeleton,
                                    std::span<const ikg::Transform> frames) {
  const std::size_t n = skeleton.rest.size();
  std::vector<ikg::Mat4> world(frames.size());
  for (std::size_t f = 0; f * n < frames.size(); ++f) {
    ikg::local_to_model(skeleton, frames.subspan(f * n, n),
                        std::span(world).subspan(f * n, n));
  }
  return world;
}

float model_size(const std::vector<ikg::Mat4>& world) {
  float size = 1.0f;
  for (const auto& m : world) size = std::max(size, m.block<3, 1>(0, 3).cwiseAbs().maxCoeff());
  return size;
}

// A clip resampled at its own key rate, as the round trip requires.
ikg::BakedClip resample(const ikg::GltfDocument& doc, int clip, int skeleton, int replaces,
                        const std::string& name) {
  ikg::BakedClip baked;
  baked.name = name;
  baked.replaces = replaces;
  baked.skeleton = skeleton;
  const ikg::Clip& source = doc.clips[clip];
  baked.times = ikg::frame_times(source, ikg::key_rate(source));
  const auto frames = sample_frames(source, doc.skeletons[skeleton], baked.times);
  baked.frames.assign(frames.begin(), frames.end());
  baked.source_clip = &source;
  return baked;
}

// Writes every clip of `asset` resampled for skeleton 0, reads the output and compares the world
// matrices at the frame times.
void round_trip(const std::string& asset, const std::string& output_name) {
  const auto path = ikg::test::asset(asset);
  if (!path) {
    WARN("skipped: shared asset " << asset << " not found");
    return;
  }
  INFO(asset << " -> " << output_name);
  auto doc = ikg::load_gltf(*path);
  REQUIRE(doc.ok());
  REQUIRE_FALSE(doc->skeletons.empty());
  std::vector<ikg::BakedClip> baked;
  for (int c = 0; c < int(doc->clips.size()); ++c) {
    baked.push_back(resample(*doc, c, 0, -1, doc->clips[c].name + " resampled"));
  }
  ikg::test::TempDir dir;
  const fs::path out = dir / output_name;
  const auto written = ikg::write_gltf(*doc, baked, out);
  INFO((written.ok() ? std::string() : written.error().message));
  REQUIRE(written.ok());

  auto again = ikg::load_gltf(out);
  INFO((again.ok() ? std::string() : again.error().message));
  REQUIRE(again.ok());
  REQUIRE(again->skeletons.size() == doc->skeletons.size());
  REQUIRE(again->clips.size() == 2 * doc->clips.size());
  const ikg::Skeleton& before = doc->skeletons[0];
  const ikg::Skeleton& after = again->skeletons[0];
  REQUIRE(after.names == before.names);
  REQUIRE(after.parents == before.parents);
  for (const auto& b : baked) {
    INFO("clip " << b.name);
    const int index = again->find_clip(b.name).value();
    const ikg::Clip& clip = again->clips[index];
    CHECK(clip.timelines.size() == 1);  // every channel shares the frame times
    for (const auto& track : clip.tracks) CHECK(track.interpolation == ikg::Interpolation::linear);
    const auto expected = world_frames(before, b.frames);
    const auto actual = world_frames(after, sample_frames(clip, after, b.times));
    const float tolerance = 1e-5f * model_size(expected);
    float worst = 0;
    for (std::size_t i = 0; i < expected.size(); ++i) {
      worst = std::max(worst, (expected[i] - actual[i]).cwiseAbs().maxCoeff());
    }
    CHECK(worst <= tolerance);
  }
  // The original animations are still there, unchanged in name.
  for (std::size_t c = 0; c < doc->clips.size(); ++c) {
    CHECK(again->clips[c].name == doc->clips[c].name);
  }
}

}  // namespace

TEST_CASE("glTF export: round trip through .glb at the key rate", "[runtime][gltf]") {
  round_trip("CesiumMan/CesiumMan.glb", "cesium.glb");
  round_trip("Fox/Fox.glb", "fox.glb");
  round_trip("RiggedFigure/RiggedFigure.glb", "figure.glb");
  round_trip("RiggedSimple/RiggedSimple.glb", "simple.glb");
  round_trip("SimpleSkin/SimpleSkin.gltf", "skin.glb");
  round_trip("InterpolationTest/InterpolationTest.glb", "interpolation.glb");
  round_trip("RecursiveSkeletons/RecursiveSkeletons.glb", "recursive.glb");
}

TEST_CASE("glTF export: round trip through .gltf + .bin", "[runtime][gltf]") {
  round_trip("SimpleSkin/SimpleSkin.gltf", "skin.gltf");
  round_trip("CesiumMan/CesiumMan.glb", "cesium man.gltf");
  round_trip("Fox/Fox.glb", "fox.gltf");
}

TEST_CASE("glTF export: .gltf output is one JSON file and one .bin named after it",
          "[runtime][gltf]") {
  const auto path = ikg::test::asset("SimpleSkin/SimpleSkin.gltf");
  if (!path) IKG_SKIP("shared asset SimpleSkin not found");
  auto doc = ikg::load_gltf(*path);
  REQUIRE(doc.ok());
  const ikg::BakedClip baked = resample(*doc, 0, 0, -1, "baked");
  ikg::test::TempDir dir;
  REQUIRE(ikg::write_gltf(*doc, {&baked, 1}, dir / "my skin.gltf").ok());
  CHECK(folder_listing(dir.path()) == std::set<std::string>{"my skin.gltf", "my skin.bin"});
  const json out = document_json(dir / "my skin.gltf");
  REQUIRE(out["buffers"].size() == 1);  // the four input buffers, concatenated
  CHECK(out["buffers"][0]["uri"] == "my%20skin.bin");
  CHECK(out["buffers"][0]["byteLength"] == fs::file_size(dir / "my skin.bin"));
  // New time accessors carry min and max, as the validator requires of animation inputs.
  const json& sampler = out["animations"].back()["samplers"][0];
  const json& input = out["accessors"][sampler["input"].get<int>()];
  CHECK(input["min"][0] == Approx(0.0));
  CHECK(input["max"][0] == Approx(baked.times.back()));
  CHECK(sampler["interpolation"] == "LINEAR");
}

TEST_CASE("glTF export: same input, byte-identical output", "[runtime][gltf]") {
  const auto path = ikg::test::asset("Fox/Fox.glb");
  if (!path) IKG_SKIP("shared asset Fox not found");
  auto doc = ikg::load_gltf(*path);
  REQUIRE(doc.ok());
  std::vector<ikg::BakedClip> baked = {resample(*doc, 1, 0, -1, "Walk resampled"),
                                       resample(*doc, 2, 0, 2, "Run resampled")};
  ikg::test::TempDir one, two;
  for (const char* name : {"fox.glb", "fox.gltf"}) {
    INFO(name);
    REQUIRE(ikg::write_gltf(*doc, baked, one / name).ok());
    const std::string first = ikg::test::read_file(one / name);
    REQUIRE(ikg::write_gltf(*doc, baked, one / name).ok());  // over the previous output
    CHECK(ikg::test::read_file(one / name) == first);
    auto reloaded = ikg::load_gltf(*path);
    REQUIRE(reloaded.ok());
    std::vector<ikg::BakedClip> again = {resample(*reloaded, 1, 0, -1, "Walk resampled"),
                                         resample(*reloaded, 2, 0, 2, "Run resampled")};
    REQUIRE(ikg::write_gltf(*reloaded, again, two / name).ok());
    CHECK(ikg::test::read_file(two / name) == first);
  }
  CHECK(ikg::test::read_file(one / "fox.bin") == ikg::test::read_file(two / "fox.bin"));
  CHECK(folder_listing(one.path()) == std::set<std::string>{"fox.glb", "fox.gltf", "fox.bin"});
}

TEST_CASE("glTF export: the input is never modified", "[runtime][gltf]") {
  const auto path = ikg::test::asset("SimpleSkin/SimpleSkin.gltf");
  if (!path) IKG_SKIP("shared asset SimpleSkin not found");
  // Work on a copy so that a failure here cannot damage the shared assets.
  ikg::test::TempDir dir;
  for (const auto& entry : fs::directory_iterator(path->parent_path())) {
    fs::copy_file(entry.path(), dir / entry.path().filename().string());
  }
  const fs::path input = dir / "SimpleSkin.gltf";
  std::map<std::string, std::string> before;
  for (const auto& name : folder_listing(dir.path()))
    before[name] = ikg::test::read_file(dir / name);

  auto doc = ikg::load_gltf(input);
  REQUIRE(doc.ok());
  const ikg::BakedClip baked = resample(*doc, 0, 0, 0, "replaced");
  REQUIRE(ikg::write_gltf(*doc, {&baked, 1}, dir / "out.glb").ok());
  REQUIRE(ikg::write_gltf(*doc, {&baked, 1}, dir / "out.gltf").ok());
  // Writing over the input, or over one of its buffers, is refused.
  const auto over_input = ikg::write_gltf(*doc, {&baked, 1}, input);
  REQUIRE_FALSE(over_input.ok());
  CHECK_THAT(over_input.error().message, Catch::Contains("would overwrite the input"));
  const auto over_bin = ikg::write_gltf(*doc, {&baked, 1}, dir / "skinAnimation.gltf");
  REQUIRE_FALSE(over_bin.ok());
  CHECK_THAT(over_bin.error().message, Catch::Contains("skinAnimation.bin"));

  for (const auto& [name, bytes] : before) {
    INFO(name);
    CHECK(ikg::test::read_file(dir / name) == bytes);
  }
  std::set<std::string> expected;
  for (const auto& [name, bytes] : before) expected.insert(name);
  expected.insert({"out.glb", "out.gltf", "out.bin"});
  CHECK(folder_listing(dir.path()) == expected);
}

TEST_CASE("glTF export: replace an animation or append one", "[runtime][gltf]") {
  const auto path = ikg::test::asset("Fox/Fox.glb");
  if (!path) IKG_SKIP("shared asset Fox not found");
  auto doc = ikg::load_gltf(*path);
  REQUIRE(doc.ok());
  ikg::test::TempDir dir;

  const ikg::BakedClip replacing = resample(*doc, 1, 0, 1, "Walk baked");
  REQUIRE(ikg::write_gltf(*doc, {&replacing, 1}, dir / "replaced.glb").ok());
  auto replaced = ikg::load_gltf(dir / "replaced.glb");
  REQUIRE(replaced.ok());
  REQUIRE(replaced->clips.size() == 3);
  CHECK(replaced->clips[0].name == "Survey");
  CHECK(replaced->clips[1].name == "Walk baked");
  CHECK(replaced->clips[2].name == "Run");
  CHECK(replaced->clips[1].end == Approx(doc->clips[1].end));

  const ikg::BakedClip appending = resample(*doc, 1, 0, -1, "Walk baked");
  REQUIRE(ikg::write_gltf(*doc, {&appending, 1}, dir / "appended.glb").ok());
  auto appended = ikg::load_gltf(dir / "appended.glb");
  REQUIRE(appended.ok());
  REQUIRE(appended->clips.size() == 4);
  CHECK(appended->clips[1].name == "Walk");
  CHECK(appended->clips[3].name == "Walk baked");

  // Out-of-range and doubled replacements are errors, and nothing is written.
  ikg::BakedClip bad = replacing;
  bad.replaces = 3;
  auto status = ikg::write_gltf(*doc, {&bad, 1}, dir / "bad.glb");
  REQUIRE_FALSE(status.ok());
  CHECK_THAT(status.error().message, Catch::Contains("bad.glb") && Catch::Contains("replaces"));
  const std::vector<ikg::BakedClip> twice = {replacing, replacing};
  status = ikg::write_gltf(*doc, twice, dir / "bad.glb");
  REQUIRE_FALSE(status.ok());
  CHECK_THAT(status.error().message, Catch::Contains("replaced twice"));
  CHECK(folder_listing(dir.path()) == std::set<std::string>{"replaced.glb", "appended.glb"});
}

TEST_CASE("glTF export: everything else is preserved", "[runtime][gltf]") {
  const auto path = ikg::test::asset("CesiumMan/CesiumMan.glb");
  if (!path) IKG_SKIP("shared asset CesiumMan not found");
  auto doc = ikg::load_gltf(*path);
  REQUIRE(doc.ok());
  const ikg::BakedClip baked = resample(*doc, 0, 0, -1, "baked");
  ikg::test::TempDir dir;
  const json in = document_json(*path);
  for (const char* name : {"out.glb", "out.gltf"}) {
    INFO(name);
    REQUIRE(ikg::write_gltf(*doc, {&baked, 1}, dir / name).ok());
    const json out = document_json(dir / name);
    for (const char* key : {"asset", "scene", "scenes", "meshes", "skins", "materials", "textures",
                            "samplers", "images"}) {
      INFO(key);
      CHECK(out.value(key, json()) == in.value(key, json()));
    }
    CHECK(out["animations"][0] == in["animations"][0]);
    // Nodes keep everything; only animated `matrix` nodes would change, and none is here.
    CHECK(out["nodes"] == in["nodes"]);
    // Accessors and buffer views of the input keep their index and content.
    for (std::size_t i = 0; i < in["accessors"].size(); ++i) {
      CHECK(out["accessors"][i] == in["accessors"][i]);
    }
    for (std::size_t i = 0; i < in["bufferViews"].size(); ++i) {
      CHECK(view_bytes(dir / name, out, int(i)) == view_bytes(*path, in, int(i)));
    }
    // The texture (JPEG in a bufferView) is the same bytes.
    const int image_view = out["images"][0]["bufferView"];
    CHECK(view_bytes(dir / name, out, image_view).substr(0, 3) == "\xFF\xD8\xFF");
  }
}

TEST_CASE("glTF export: animated matrix nodes become TRS, and channels are those that move",
          "[runtime][gltf][validator]") {
  const auto path = ikg::test::asset("RiggedSimple/RiggedSimple.glb");
  if (!path) IKG_SKIP("shared asset RiggedSimple not found");
  auto doc = ikg::load_gltf(*path);
  REQUIRE(doc.ok());
  const ikg::Skeleton& s = doc->skeletons[0];
  const int bone = s.find("Bone");  // a skin joint stored as a `matrix`
  REQUIRE(bone == 2);
  REQUIRE(document_json(*path)["nodes"][s.gltf_node[bone]].contains("matrix"));

  // No source clip: only what differs from the rest pose is written.
  ikg::BakedClip baked;
  baked.name = "bend";
  baked.times = {0.0f, 0.5f, 1.0f};
  for (int f = 0; f < 3; ++f) {
    std::vector<ikg::Transform> pose = s.rest;
    pose[bone].rotation =
        s.rest[bone].rotation * ikg::Quat(Eigen::AngleAxisf(0.4f * f, ikg::Vec3::UnitZ()));
    baked.frames.insert(baked.frames.end(), pose.begin(), pose.end());
  }
  ikg::test::TempDir dir;
  REQUIRE(ikg::write_gltf(*doc, {&baked, 1}, dir / "bent.glb").ok());
  const json out = document_json(dir / "bent.glb");
  const json& node = out["nodes"][s.gltf_node[bone]];
  CHECK_FALSE(node.contains("matrix"));
  CHECK(node.contains("translation"));
  CHECK(node.contains("rotation"));
  CHECK(node.contains("scale"));
  const json& animation = out["animations"].back();
  REQUIRE(animation["channels"].size() == 1);
  CHECK(animation["channels"][0]["target"]["node"] == s.gltf_node[bone]);
  CHECK(animation["channels"][0]["target"]["path"] == "rotation");
  // Other `matrix` nodes, not animated, keep their matrix.
  CHECK(out["nodes"][0].contains("matrix"));

  auto again = ikg::load_gltf(dir / "bent.glb");
  REQUIRE(again.ok());
  const auto expected = world_frames(s, baked.frames);
  const auto actual = world_frames(
      again->skeletons[0], sample_frames(again->clips.back(), again->skeletons[0], baked.times));
  for (std::size_t i = 0; i < expected.size(); ++i) {
    CHECK((expected[i] - actual[i]).cwiseAbs().maxCoeff() <= 1e-5f * model_size(expected));
  }
  if (auto report = ikg::test::validate_gltf({dir / "bent.glb"})) CHECK(*report == "");

  // A clip that holds the rest pose still has the one channel glTF requires.
  ikg::BakedClip still = baked;
  still.frames.clear();
  for (int f = 0; f < 3; ++f) still.frames.insert(still.frames.end(), s.rest.begin(), s.rest.end());
  REQUIRE(ikg::write_gltf(*doc, {&still, 1}, dir / "still.glb").ok());
  CHECK(document_json(dir / "still.glb")["animations"].back()["channels"].size() == 1);
}

TEST_CASE("glTF export: a failing write leaves nothing behind", "[runtime][gltf]") {
  const auto path = ikg::test::asset("CesiumMan/CesiumMan.glb");
  if (!path) IKG_SKIP("shared asset CesiumMan not found");
  auto doc = ikg::load_gltf(*path);
  REQUIRE(doc.ok());
  const ikg::BakedClip baked = resample(*doc, 0, 0, -1, "baked");
  ikg::test::TempDir dir;

  for (const char* name : {"missing/out.glb", "missing/out.gltf"}) {
    const auto status = ikg::write_gltf(*doc, {&baked, 1}, dir / name);
    REQUIRE_FALSE(status.ok());
    CHECK_THAT(status.error().message, Catch::Contains(name) && Catch::Contains("does not exist"));
  }
  const auto extension = ikg::write_gltf(*doc, {&baked, 1}, dir / "out.fbx");
  REQUIRE_FALSE(extension.ok());
  CHECK_THAT(extension.error().message, Catch::Contains("out.fbx"));

  ikg::BakedClip short_frames = baked;
  short_frames.frames.pop_back();
  const auto frames = ikg::write_gltf(*doc, {&short_frames, 1}, dir / "out.glb");
  REQUIRE_FALSE(frames.ok());
  CHECK_THAT(frames.error().message, Catch::Contains("out.glb") && Catch::Contains("frames"));

  ikg::BakedClip unordered = baked;
  std::swap(unordered.times[1], unordered.times[2]);
  REQUIRE_FALSE(ikg::write_gltf(*doc, {&unordered, 1}, dir / "out.gltf").ok());

  // A read-only folder: the temporary file cannot be created.
  const fs::path locked = dir / "locked";
  fs::create_directory(locked);
  fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
  const bool root = ::access(locked.c_str(), W_OK) == 0;  // root ignores permissions
  if (!root) {
    const auto status = ikg::write_gltf(*doc, {&baked, 1}, locked / "out.gltf");
    REQUIRE_FALSE(status.ok());
    CHECK_THAT(status.error().message, Catch::Contains("out.gltf"));
    CHECK(folder_listing(locked).empty());
  }
  fs::permissions(locked, fs::perms::owner_all);

  // An output path that is a folder: the rename fails after the temporary file was written.
  fs::create_directory(dir / "taken.glb");
  fs::create_directory(dir / "taken.glb" / "x");
  const auto taken = ikg::write_gltf(*doc, {&baked, 1}, dir / "taken.glb");
  REQUIRE_FALSE(taken.ok());
  CHECK_THAT(taken.error().message, Catch::Contains("taken.glb"));

  CHECK(folder_listing(dir.path()) == std::set<std::string>{"locked", "taken.glb"});
}

TEST_CASE("glTF export: external images are embedded", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  // Pixels are never decoded, so any bytes after the PNG signature do.
  const std::string png = std::string("\x89PNG\r\n\x1a\n", 8) + "not really pixels";
  ikg::test::write_file(dir / "skin texture.png", png);
  const std::string times = std::string("\0\0\0\0\0\0\x80\x3f", 8);  // 0, 1 as floats
  std::string rotations(32, '\0');
  const float keys[8] = {0, 0, 0, 1, 0, 0, 0, 1};
  std::memcpy(rotations.data(), keys, 32);
  ikg::test::write_file(dir / "data.bin", times + rotations);
  const json gltf = json::parse(R"({
    "asset": {"version": "2.0", "extras": {"note": "kept"}},
    "scene": 0, "scenes": [{"nodes": [0]}],
    "nodes": [{"name": "root", "children": [1]}, {"name": "joint", "extras": {"a": 1}}],
    "skins": [{"joints": [0, 1]}],
    "images": [{"uri": "skin%20texture.png"}], "textures": [{"source": 0}],
    "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
    "buffers": [{"uri": "data.bin", "byteLength": 40}],
    "bufferViews": [{"buffer": 0, "byteLength": 8}, {"buffer": 0, "byteOffset": 8, "byteLength": 32}],
    "accessors": [
      {"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1]},
      {"bufferView": 1, "componentType": 5126, "count": 2, "type": "VEC4"}],
    "animations": [{"samplers": [{"input": 0, "output": 1}],
                    "channels": [{"sampler": 0, "target": {"node": 1, "path": "rotation"}}]}]
  })");
  ikg::test::write_file(dir / "in.gltf", gltf.dump());
  auto doc = ikg::load_gltf(dir / "in.gltf");
  REQUIRE(doc.ok());
  const ikg::BakedClip baked = resample(*doc, 0, 0, -1, "baked");
  fs::create_directory(dir / "elsewhere");
  for (const char* name : {"elsewhere/out.glb", "elsewhere/out.gltf"}) {
    INFO(name);
    REQUIRE(ikg::write_gltf(*doc, {&baked, 1}, dir / name).ok());
    const json out = document_json(dir / name);
    const json& image = out["images"][0];
    CHECK_FALSE(image.contains("uri"));
    CHECK(image["mimeType"] == "image/png");
    CHECK(view_bytes(dir / name, out, image["bufferView"]) == png);
    CHECK(out["asset"]["extras"]["note"] == "kept");
    CHECK(out["nodes"][1]["extras"]["a"] == 1);
    CHECK(out["materials"] == gltf["materials"]);
    auto again = ikg::load_gltf(dir / name);
    REQUIRE(again.ok());
    CHECK(again->clips.size() == 2);
  }
}

TEST_CASE("glTF export: every written file passes the Khronos glTF-Validator",
          "[runtime][gltf][validator]") {
  ikg::test::TempDir dir;
  std::vector<fs::path> written;
  for (const char* asset :
       {"CesiumMan/CesiumMan.glb", "Fox/Fox.glb", "RiggedFigure/RiggedFigure.glb",
        "RiggedSimple/RiggedSimple.glb", "SimpleSkin/SimpleSkin.gltf",
        "InterpolationTest/InterpolationTest.glb", "RecursiveSkeletons/RecursiveSkeletons.glb"}) {
    const auto path = ikg::test::asset(asset);
    if (!path) IKG_SKIP("shared asset " << asset << " not found");
    auto doc = ikg::load_gltf(*path);
    REQUIRE(doc.ok());
    // Odd clips replace their animation, even ones are appended.
    std::vector<ikg::BakedClip> baked;
    for (int c = 0; c < int(doc->clips.size()); ++c) {
      baked.push_back(resample(*doc, c, 0, c % 2 ? c : -1, "baked " + std::to_string(c)));
    }
    const std::string stem = fs::path(asset).stem().string();
    for (const std::string& name : {stem + ".glb", stem + ".gltf"}) {
      INFO(name);
      REQUIRE(ikg::write_gltf(*doc, baked, dir / name).ok());
      written.push_back(dir / name);
    }
  }
  const auto report = ikg::test::validate_gltf(written);
  if (!report) IKG_SKIP("node or tests/node/node_modules not installed");
  CHECK(*report == "");
}

TEST_CASE("glTF export: a file without animations or buffers is copied", "[runtime][gltf]") {
  // write_gltf adds "bufferViews", "accessors" and "animations" to the ordered JSON map; it held a
  // reference to the first across the other insertions, which reallocated the map: a
  // heap-use-after-free under ASan (found by fuzzing `ikgraph resample` on such a file).
  ikg::test::TempDir dir;
  ikg::test::write_file(dir / "still.gltf", R"({"asset": {"version": "2.0"}, "scene": 0,
    "scenes": [{"nodes": [0]}],
    "nodes": [{"name": "root", "children": [1]}, {"name": "joint", "translation": [0, 1, 0]}],
    "skins": [{"joints": [0, 1]}]})");
  auto doc = ikg::load_gltf(dir / "still.gltf");
  REQUIRE(doc.ok());
  REQUIRE(doc->clips.empty());
  for (const char* name : {"out.glb", "out.gltf"}) {
    INFO(name);
    REQUIRE(ikg::write_gltf(*doc, std::span<const ikg::BakedClip>{}, dir / name).ok());
    auto back = ikg::load_gltf(dir / name);
    REQUIRE(back.ok());
    CHECK(back->skeletons.size() == 1);
    const json written = document_json(dir / name);
    CHECK(written["nodes"].size() == 2);
    CHECK_FALSE(written.contains("animations"));
    CHECK_FALSE(written.contains("accessors"));
  }
}

TEST_CASE("glTF export: clips encoded on their own threads write the same bytes",
          "[runtime][gltf]") {
  const auto path = ikg::test::asset("Fox/Fox.glb");
  if (!path) IKG_SKIP("shared asset Fox not found");
  auto doc = ikg::load_gltf(*path);
  REQUIRE(doc.ok());
  const std::size_t joints = doc->skeletons[0].rest.size();
  // Full clips, a replacing one, and reduced ones whose kept frames are drawn at random (fixed
  // seed): they share key-time accessors where their kept frames are the same sets.
  std::vector<ikg::BakedClip> baked;
  for (int c = 0; c < int(doc->clips.size()); ++c)
    baked.push_back(resample(*doc, c, 0, c == 1 ? 1 : -1, doc->clips[c].name + " baked"));
  std::srand(7);
  for (int r = 0; r < 2; ++r) {
    ikg::BakedClip reduced = resample(*doc, r, 0, -1, "reduced " + std::to_string(r));
    const int frames = static_cast<int>(reduced.times.size());
    std::vector<std::vector<int>> shared_sets(3);
    for (auto& set : shared_sets) {
      set = {0};
      for (int f = 1; f + 1 < frames; ++f)
        if (std::rand() % 3 == 0) set.push_back(f);
      set.push_back(frames - 1);
    }
    for (std::size_t k = 0; k < joints * 3; ++k)
      reduced.kept_keys.push_back(shared_sets[static_cast<std::size_t>(std::rand()) % 3]);
    baked.push_back(std::move(reduced));
  }
  ikg::test::TempDir one, two;
  for (const char* name : {"fox.glb", "fox.gltf"}) {
    INFO(name);
    REQUIRE(ikg::write_gltf(*doc, baked, one / name).ok());
    // Each clip encoded on a thread of its own, in any order, as a bake's clip tasks do.
    std::vector<std::optional<ikg::Result<ikg::EncodedClip>>> encoded(baked.size());
    {
      std::vector<std::jthread> threads;
      for (std::size_t c = baked.size(); c-- > 0;)
        threads.emplace_back(
            [&, c] { encoded[c].emplace(ikg::encode_clip(*doc, baked[c], two / name, c)); });
    }
    std::vector<ikg::EncodedClip> clips;
    for (auto& e : encoded) {
      REQUIRE(e->ok());
      CHECK(e->value().bytes.size() % 4 == 0);
      clips.push_back(std::move(e->value()));
    }
    REQUIRE(ikg::write_encoded_gltf(*doc, clips, two / name).ok());
    CHECK(ikg::test::read_file(one / name) == ikg::test::read_file(two / name));
    if (std::string(name) == "fox.gltf")
      CHECK(ikg::test::read_file(one / "fox.bin") == ikg::test::read_file(two / "fox.bin"));
  }

  // A clip that does not fit the document: the error names the output and the clip.
  ikg::BakedClip short_frames = baked[2];
  short_frames.frames.pop_back();
  const auto bad = ikg::encode_clip(*doc, short_frames, two / "bad.glb", 2);
  REQUIRE_FALSE(bad.ok());
  CHECK_THAT(bad.error().message, Catch::Contains("bad.glb") && Catch::Contains("clips[2]") &&
                                      Catch::Contains("frames"));
}
