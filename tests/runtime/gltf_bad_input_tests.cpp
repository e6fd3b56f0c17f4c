// glTF import of malformed files: each is a one-line Error naming the file and the element, never a
// crash, and nothing is written.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "ikg/runtime/runtime.h"
#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Bytes = std::vector<unsigned char>;

std::string base64(const Bytes& data) {
  static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < data.size(); i += 3) {
    const std::uint32_t b = (std::uint32_t(data[i]) << 16) |
                            (i + 1 < data.size() ? std::uint32_t(data[i + 1]) << 8 : 0) |
                            (i + 2 < data.size() ? std::uint32_t(data[i + 2]) : 0);
    out += digits[(b >> 18) & 63];
    out += digits[(b >> 12) & 63];
    out += i + 1 < data.size() ? digits[(b >> 6) & 63] : '=';
    out += i + 2 < data.size() ? digits[b & 63] : '=';
  }
  return out;
}

std::string u32(std::uint32_t v) {
  return std::string(reinterpret_cast<const char*>(&v), 4);
}

// A small valid file: root → joint, one skin, one animation rotating the joint over three keys
// (accessor 0: times, accessor 1: rotations). Each test corrupts one thing.
struct Model {
  json doc = json::parse(R"({
    "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
    "nodes": [{"name": "root", "children": [1]}, {"name": "joint", "translation": [0, 1, 0]}],
    "skins": [{"joints": [0, 1], "name": "body"}],
    "buffers": [{"byteLength": 60}],
    "bufferViews": [{"buffer": 0, "byteLength": 12}, {"buffer": 0, "byteOffset": 12, "byteLength": 48}],
    "accessors": [
      {"bufferView": 0, "componentType": 5126, "count": 3, "type": "SCALAR", "min": [0], "max": [1]},
      {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC4"}],
    "animations": [{"name": "Turn", "samplers": [{"input": 0, "output": 1}],
                    "channels": [{"sampler": 0, "target": {"node": 1, "path": "rotation"}}]}]
  })");
  std::vector<float> times = {0.0f, 0.5f, 1.0f};
  std::vector<float> rotations = {0, 0, 0, 1, 0, 0.7071068f, 0, 0.7071068f, 0, 1, 0, 0};

  Bytes bin() const {
    Bytes out((times.size() + rotations.size()) * 4);
    std::memcpy(out.data(), times.data(), times.size() * 4);
    std::memcpy(out.data() + times.size() * 4, rotations.data(), rotations.size() * 4);
    return out;
  }
  // .gltf with the buffer as a data: URI.
  fs::path gltf(const fs::path& path) {
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bin());
    ikg::test::write_file(path, doc.dump());
    return path;
  }
  // .gltf with the buffer in `bin_name` beside it.
  fs::path gltf_external(const fs::path& path, const std::string& bin_name = "model.bin") {
    const Bytes b = bin();
    ikg::test::write_file(path.parent_path() / bin_name, std::string(b.begin(), b.end()));
    doc["buffers"][0]["uri"] = bin_name;
    ikg::test::write_file(path, doc.dump());
    return path;
  }
  std::string glb_bytes() {
    doc["buffers"][0].erase("uri");
    std::string text = doc.dump();
    while (text.size() % 4) text += ' ';
    const Bytes b = bin();
    std::string data(b.begin(), b.end());
    while (data.size() % 4) data += '\0';
    return "glTF" + u32(2) + u32(std::uint32_t(28 + text.size() + data.size())) +
           u32(std::uint32_t(text.size())) + "JSON" + text + u32(std::uint32_t(data.size())) +
           std::string("BIN\0", 4) + data;
  }
  fs::path glb(const fs::path& path) {
    ikg::test::write_file(path, glb_bytes());
    return path;
  }
};

std::set<std::string> folder_listing(const fs::path& folder) {
  std::set<std::string> names;
  for (const auto& entry : fs::recursive_directory_iterator(folder)) {
    names.insert(fs::relative(entry.path(), folder).string());
  }
  return names;
}

// Loads `file`, expects an Error that is one line, starts with the file's name and mentions each
// of `parts`, and checks the folder holds only what the test wrote.
std::string expect_error(const fs::path& file, const std::vector<std::string>& parts,
                         const ikg::test::TempDir* dir = nullptr) {
  const std::set<std::string> before = dir ? folder_listing(dir->path()) : std::set<std::string>{};
  auto result = ikg::load_gltf(file);
  REQUIRE_FALSE(result.ok());
  const std::string& message = result.error().message;
  INFO("message: " << message);
  CHECK(message.rfind(file.string() + ": ", 0) == 0);
  CHECK(message.find('\n') == std::string::npos);
  for (const auto& part : parts) CHECK_THAT(message, Catch::Contains(part));
  if (dir) CHECK(folder_listing(dir->path()) == before);
  return message;
}

}  // namespace

TEST_CASE("glTF bad input: the unmodified model loads (.gltf, external .bin, .glb)",
          "[runtime][gltf]") {
  ikg::test::TempDir dir;
  for (const auto& path : {Model().gltf(dir / "a.gltf"), Model().gltf_external(dir / "b.gltf"),
                           Model().glb(dir / "c.glb")}) {
    INFO(path);
    auto doc = ikg::load_gltf(path);
    INFO((doc.ok() ? std::string() : doc.error().message));
    REQUIRE(doc.ok());
    CHECK(doc->skeletons.size() == 1);
    CHECK(doc->clips.size() == 1);
    CHECK(doc->clips[0].tracks.size() == 1);
    CHECK(doc->warnings.empty());
  }
}

TEST_CASE("glTF bad input: missing file", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  expect_error(dir / "nothing.glb", {"file not found"}, &dir);
  fs::create_directory(dir / "folder.gltf");
  expect_error(dir / "folder.gltf", {"not a regular file"}, &dir);
}

TEST_CASE("glTF bad input: truncated .glb", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  const std::string whole = Model().glb_bytes();
  for (std::size_t keep : {std::size_t(0), std::size_t(7), std::size_t(12), std::size_t(30),
                           whole.size() / 2, whole.size() - 4, whole.size() - 1}) {
    INFO("first " << keep << " bytes");
    ikg::test::write_file(dir / "cut.glb", whole.substr(0, keep));
    expect_error(dir / "cut.glb", {"truncated GLB"}, &dir);
  }
  // A chunk whose length runs past the declared total.
  std::string bad_chunk = whole;
  const std::string too_long = u32(std::uint32_t(whole.size()));
  bad_chunk.replace(12, 4, too_long);
  ikg::test::write_file(dir / "chunk.glb", bad_chunk);
  expect_error(dir / "chunk.glb", {"GLB chunk 0", "truncated GLB"}, &dir);
  // Not a GLB at all.
  ikg::test::write_file(dir / "text.glb", "{\"asset\": {\"version\": \"2.0\"}}");
  expect_error(dir / "text.glb", {"bad magic"}, &dir);
}

TEST_CASE("glTF bad input: invalid JSON", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  ikg::test::write_file(dir / "broken.gltf", "{\"asset\": {\"version\": \"2.0\"},\n  \"nodes\": [");
  expect_error(dir / "broken.gltf", {"invalid JSON", "line 2"}, &dir);
  ikg::test::write_file(dir / "array.gltf", "[1, 2, 3]");
  expect_error(dir / "array.gltf", {"invalid JSON", "not an object"}, &dir);
  // A number beyond double is not a parse_error but an out_of_range: it came out as the JSON
  // library's own message, its "[json.exception...]" id included.
  ikg::test::write_file(dir / "huge.gltf", "{\"asset\": {\"version\": \"2.0\"}, \"scene\": 1e400}");
  expect_error(dir / "huge.gltf", {"invalid JSON", "1e400"}, &dir);
  CHECK(ikg::load_gltf(dir / "huge.gltf").error().message.find("json.exception") ==
        std::string::npos);
  // Inside a .glb whose container is consistent: the JSON chunk starts with a stray bracket.
  std::string glb = Model().glb_bytes();
  glb[20] = '[';
  ikg::test::write_file(dir / "broken.glb", glb);
  expect_error(dir / "broken.glb", {"invalid JSON"}, &dir);
  // Deep nesting (tinygltf would recurse through it) is refused before parsing.
  Model deep;
  deep.doc["extras"] = json::array();
  json* inner = &deep.doc["extras"];
  for (int i = 0; i < 300; ++i) {
    inner->push_back(json::array());
    inner = &inner->back();
  }
  expect_error(deep.gltf(dir / "deep.gltf"), {"invalid JSON", "nested deeper than"}, &dir);
  Model no_version;
  no_version.doc["asset"].erase("version");
  expect_error(no_version.gltf(dir / "version.gltf"), {"asset.version", "missing"}, &dir);
}

TEST_CASE("glTF bad input: buffer out of range", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  {
    Model m;
    m.rotations.resize(8);  // the data URI holds 44 bytes, byteLength says 60
    expect_error(m.gltf(dir / "short_uri.gltf"), {"buffers[0]", "byteLength is 60", "44 bytes"},
                 &dir);
  }
  {
    Model m;
    m.rotations.resize(8);
    expect_error(m.gltf_external(dir / "short_bin.gltf", "short.bin"),
                 {"buffers[0]", "byteLength is 60", "\"short.bin\" has 44 bytes"}, &dir);
  }
  {
    Model m;
    m.doc["buffers"][0]["byteLength"] = 64;  // more than the BIN chunk
    expect_error(m.glb(dir / "short.glb"), {"buffers[0].byteLength", "exceeds the GLB BIN chunk"},
                 &dir);
  }
  {
    Model m;
    m.doc["buffers"][0]["uri"] = "absent.bin";
    ikg::test::write_file(dir / "absent.gltf", m.doc.dump());
    expect_error(dir / "absent.gltf", {"buffers[0].uri", "\"absent.bin\": file not found"}, &dir);
  }
}

TEST_CASE("glTF bad input: bufferView out of range", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  {
    Model m;
    m.doc["bufferViews"][1]["byteLength"] = 1000;
    expect_error(m.gltf(dir / "view.gltf"), {"bufferViews[1]", "out of range of buffers[0]"}, &dir);
  }
  {
    Model m;
    m.doc["bufferViews"][0]["buffer"] = 3;
    expect_error(m.glb(dir / "view.glb"), {"bufferViews[0].buffer", "3 out of range"}, &dir);
  }
  {
    // An image in an out-of-range bufferView: tinygltf would read it blindly.
    Model m;
    m.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", 40}, {"byteLength", 4000}});
    m.doc["images"] = json::array({{{"bufferView", 2}, {"mimeType", "image/png"}}});
    expect_error(m.glb(dir / "image.glb"), {"bufferViews[2]", "out of range"}, &dir);
  }
}

TEST_CASE("glTF bad input: accessor out of range", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  {
    Model m;
    m.doc["accessors"][1]["count"] = 4;  // 4 × 16 bytes in a 48-byte view
    expect_error(m.gltf(dir / "count.gltf"), {"accessors[1]", "out of range of bufferViews[1]"},
                 &dir);
  }
  {
    Model m;
    m.doc["accessors"][1]["byteOffset"] = 8;
    expect_error(m.glb(dir / "offset.glb"), {"accessors[1]", "out of range of bufferViews[1]"},
                 &dir);
  }
  {
    Model m;
    m.doc["accessors"][0]["bufferView"] = 9;
    expect_error(m.gltf(dir / "view.gltf"), {"accessors[0].bufferView", "9 out of range"}, &dir);
  }
  {
    Model m;
    m.doc["animations"][0]["samplers"][0]["output"] = 5;
    expect_error(m.gltf(dir / "sampler.gltf"),
                 {"animations[0].samplers[0].output", "5 out of range"}, &dir);
  }
  {
    Model m;
    m.doc["accessors"][0]["componentType"] = 5123;  // key times must be FLOAT
    m.doc["accessors"][0]["count"] = 6;
    expect_error(
        m.gltf(dir / "type.gltf"),
        {"animations[0].samplers[0].input", "SCALAR UNSIGNED_SHORT", "expected SCALAR FLOAT"},
        &dir);
  }
  {
    Model m;
    m.doc["accessors"][1]["type"] = "VEC3";
    m.doc["accessors"][1]["count"] = 4;
    expect_error(m.gltf(dir / "vec3.gltf"),
                 {"animations[0].samplers[0].output", "VEC3", "rotation needs VEC4"}, &dir);
  }
  {
    Model m;
    m.doc["skins"][0]["inverseBindMatrices"] = 1;  // VEC4, not MAT4
    expect_error(m.gltf(dir / "ibm.gltf"), {"skins[0].inverseBindMatrices", "expected MAT4 FLOAT"},
                 &dir);
  }
}

TEST_CASE("glTF bad input: sampler input/output count mismatch", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Model m;
  m.doc["accessors"][1]["count"] = 2;
  expect_error(m.gltf(dir / "counts.gltf"),
               {"animations[0].samplers[0]", "output has 2 elements for 3 input keys"}, &dir);
  Model cubic;
  cubic.doc["animations"][0]["samplers"][0]["interpolation"] = "CUBICSPLINE";
  expect_error(cubic.glb(dir / "cubic.glb"),
               {"animations[0].samplers[0]", "output has 3 elements for 3 input keys",
                "CUBICSPLINE needs 3 per key"},
               &dir);
  Model unknown;
  unknown.doc["animations"][0]["samplers"][0]["interpolation"] = "SMOOTH";
  expect_error(unknown.gltf(dir / "smooth.gltf"),
               {"animations[0].samplers[0].interpolation", "unknown \"SMOOTH\""}, &dir);
}

TEST_CASE("glTF bad input: key times not strictly increasing", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Model equal;
  equal.times = {0.0f, 0.5f, 0.5f};
  expect_error(equal.gltf(dir / "equal.gltf"),
               {"animations[0].samplers[0].input", "key times not increasing at key 2"}, &dir);
  Model decreasing;
  decreasing.times = {0.0f, 0.5f, 0.25f};
  expect_error(decreasing.glb(dir / "decreasing.glb"),
               {"animations[0].samplers[0].input", "key times not increasing at key 2"}, &dir);
  Model negative;
  negative.times = {-1.0f, 0.5f, 1.0f};
  expect_error(negative.gltf(dir / "negative.gltf"),
               {"animations[0].samplers[0].input", "negative key time"}, &dir);
}

TEST_CASE("glTF bad input: NaN or Inf in keys", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Model nan_time;
  nan_time.times[1] = std::numeric_limits<float>::quiet_NaN();
  expect_error(nan_time.gltf(dir / "time.gltf"),
               {"animations[0].samplers[0].input", "key time 1 is NaN or Inf"}, &dir);
  Model inf_value;
  inf_value.rotations[9] = std::numeric_limits<float>::infinity();
  expect_error(inf_value.glb(dir / "value.glb"),
               {"animations[0].samplers[0].output", "NaN or Inf at key 2"}, &dir);
  Model zero;
  std::fill(zero.rotations.begin() + 4, zero.rotations.begin() + 8, 0.0f);
  expect_error(zero.gltf(dir / "zero.gltf"),
               {"animations[0].samplers[0].output", "zero-length quaternion at key 1"}, &dir);
}

TEST_CASE("glTF bad input: a node's number beyond float range", "[runtime][gltf]") {
  // 1e39 is a finite double in the JSON but an infinite float once stored: the file loaded and
  // every world matrix below the node was infinite.
  ikg::test::TempDir dir;
  Model translation;
  translation.doc["nodes"][1]["translation"] = {0, 1e39, 0};
  expect_error(translation.gltf(dir / "t.gltf"),
               {"nodes[1].translation", "1e+39 is out of float range"}, &dir);
  Model scale;
  scale.doc["nodes"][0]["scale"] = {1, 1, -4e38};
  expect_error(scale.glb(dir / "s.glb"), {"nodes[0].scale", "out of float range"}, &dir);
  Model matrix;
  matrix.doc["nodes"][0]["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1e300, 0, 0, 1};
  expect_error(matrix.gltf(dir / "m.gltf"), {"nodes[0].matrix", "out of float range"}, &dir);
  // The largest floats themselves load.
  Model largest;
  largest.doc["nodes"][1]["translation"] = {0, 3.4e38, 0};
  CHECK(ikg::load_gltf(largest.gltf(dir / "ok.gltf")).ok());
}

TEST_CASE("glTF bad input: a cycle in the node hierarchy", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Model m;
  m.doc["nodes"].push_back({{"name", "a"}, {"children", {3}}});
  m.doc["nodes"].push_back({{"name", "b"}, {"children", {2}}});
  expect_error(m.gltf(dir / "cycle.gltf"), {"nodes[2]", "cycle in the node hierarchy"}, &dir);
  Model self;
  self.doc["nodes"][1]["children"] = {1};
  expect_error(self.glb(dir / "self.glb"), {"nodes[1].children[0]", "cycle"}, &dir);
  Model range;
  range.doc["nodes"][1]["children"] = {7};
  expect_error(range.gltf(dir / "child.gltf"), {"nodes[1].children[0]", "7 out of range"}, &dir);
}

TEST_CASE("glTF bad input: a node with two parents", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Model m;
  m.doc["nodes"].push_back({{"name", "second parent"}, {"children", {1}}});
  m.doc["scenes"][0]["nodes"].push_back(2);
  expect_error(m.gltf(dir / "parents.gltf"), {"nodes[1]", "two parents", "0 and 2"}, &dir);
}

TEST_CASE("glTF bad input: a skin joint outside the scene", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Model m;
  m.doc["nodes"].push_back({{"name", "elsewhere"}});
  m.doc["skins"][0]["joints"].push_back(2);
  expect_error(m.gltf(dir / "outside.gltf"), {"skins[0].joints[2]", "node 2 is not in scene 0"},
               &dir);
  Model twice;
  twice.doc["skins"][0]["joints"].push_back(1);
  expect_error(twice.gltf(dir / "twice.gltf"), {"skins[0].joints[2]", "listed twice"}, &dir);
  Model not_root;
  not_root.doc["scenes"][0]["nodes"] = {1};
  expect_error(not_root.gltf(dir / "root.gltf"), {"scenes[0].nodes[0]", "not a root"}, &dir);
}

TEST_CASE("glTF bad input: external URIs may not leave the file's folder", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  fs::create_directory(dir / "model");
  const Bytes bin = Model().bin();
  ikg::test::write_file(dir / "outside.bin", std::string(bin.begin(), bin.end()));
  const auto refused = [&](const std::string& uri, const std::string& why) {
    INFO("uri " << uri);
    Model m;
    m.doc["buffers"][0]["uri"] = uri;
    ikg::test::write_file(dir / "model/escape.gltf", m.doc.dump());
    expect_error(dir / "model/escape.gltf", {"buffers[0].uri", why}, &dir);
  };
  refused("../outside.bin", "leaves the file's folder");
  refused("sub/../../outside.bin", "leaves the file's folder");
  refused("%2E%2E/outside.bin", "leaves the file's folder");
  refused("..\\outside.bin", "leaves the file's folder");
  refused((dir / "outside.bin").string(), "absolute URIs are refused");
  refused("file:///" + (dir / "outside.bin").string(), "absolute URIs are refused");
  refused("bad%zzescape.bin", "malformed percent-escape");

  // A symbolic link inside the folder that points outside.
  fs::create_symlink(dir / "outside.bin", dir / "model/link.bin");
  refused("link.bin", "symbolic link");

  // Images too, though they are never decoded.
  Model image;
  image.doc["images"] = json::array({{{"uri", "../outside.png"}}});
  image.gltf(dir / "model/image.gltf");
  expect_error(dir / "model/image.gltf", {"images[0].uri", "leaves the file's folder"}, &dir);

  // Paths that go down and back up without leaving are fine.
  Model inside;
  fs::create_directory(dir / "model/sub");
  inside.gltf_external(dir / "model/inside.gltf", "inside.bin");
  inside.doc["buffers"][0]["uri"] = "sub/../inside.bin";
  ikg::test::write_file(dir / "model/inside.gltf", inside.doc.dump());
  CHECK(ikg::load_gltf(dir / "model/inside.gltf").ok());
}

TEST_CASE("glTF bad input: unknown clip or skin lists the available ones", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Model m;
  m.doc["animations"].push_back(m.doc["animations"][0]);
  m.doc["animations"][1]["name"] = "Spin";
  const fs::path path = m.gltf(dir / "two.gltf");
  auto doc = ikg::load_gltf(path);
  REQUIRE(doc.ok());
  CHECK(doc->find_clip("Spin").value() == 1);
  CHECK(doc->find_clip("0").value() == 0);
  CHECK(doc->find_skeleton("body").value() == 0);

  auto clip = doc->find_clip("Walk");
  REQUIRE_FALSE(clip.ok());
  CHECK(clip.error().message ==
        path.string() + ": unknown clip \"Walk\" (available: \"Turn\", \"Spin\", 0..1)");
  auto index = doc->find_clip("2");
  REQUIRE_FALSE(index.ok());
  CHECK_THAT(index.error().message, Catch::Contains("unknown clip \"2\""));
  auto skin = doc->find_skeleton("legs");
  REQUIRE_FALSE(skin.ok());
  CHECK(skin.error().message ==
        path.string() + ": unknown skin \"legs\" (available: \"body\", 0..0)");
  CHECK(folder_listing(dir.path()) == std::set<std::string>{"two.gltf"});
}

TEST_CASE("glTF bad input: channels", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Model node;
  node.doc["animations"][0]["channels"][0]["target"]["node"] = 12;
  expect_error(node.gltf(dir / "node.gltf"), {"animations[0].channels[0].target.node", "12"}, &dir);
  Model sampler;
  sampler.doc["animations"][0]["channels"][0]["sampler"] = 4;
  expect_error(sampler.gltf(dir / "sampler.gltf"),
               {"animations[0].channels[0].sampler", "4 out of range"}, &dir);
  Model twice;
  twice.doc["animations"][0]["channels"].push_back(twice.doc["animations"][0]["channels"][0]);
  expect_error(twice.gltf(dir / "twice.gltf"),
               {"animations[0].channels[1]", "already animated by channels[0]"}, &dir);
}

TEST_CASE("glTF bad input: node transforms", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Model both;
  both.doc["nodes"][1]["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  expect_error(both.gltf(dir / "both.gltf"), {"nodes[1]", "both `matrix` and"}, &dir);
  Model size;
  size.doc["nodes"][1]["translation"] = {1, 2};
  expect_error(size.gltf(dir / "size.gltf"), {"nodes[1].translation", "2 numbers"}, &dir);
  Model zero;
  zero.doc["nodes"][1]["rotation"] = {0, 0, 0, 0};
  expect_error(zero.gltf(dir / "zero.gltf"), {"nodes[1].rotation", "zero-length quaternion"}, &dir);
}

TEST_CASE("glTF bad input: random corruption never crashes", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  const std::string glb = Model().glb_bytes();
  Model text_model;
  text_model.gltf(dir / "base.gltf");
  const std::string text = ikg::test::read_file(dir / "base.gltf");
  std::uint32_t state = 12345;
  const auto next = [&] { return state = state * 1664525u + 1013904223u; };
  int failures = 0;
  for (int round = 0; round < 400; ++round) {
    const bool binary = round % 2 == 0;
    std::string bytes = binary ? glb : text;
    for (int k = 0; k < 3; ++k) bytes[next() % bytes.size()] = char(next() >> 24);
    const fs::path path = dir / (binary ? "fuzz.glb" : "fuzz.gltf");
    ikg::test::write_file(path, bytes);
    auto doc = ikg::load_gltf(path);
    if (!doc.ok()) {
      ++failures;
      CHECK(doc.error().message.find('\n') == std::string::npos);
      CHECK(doc.error().message.rfind(path.string() + ": ", 0) == 0);
    }
  }
  CHECK(failures > 0);
}
