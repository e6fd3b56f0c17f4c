// glTF import: the shared sample assets and small synthetic files, checked against the raw JSON and
// buffers read independently of tinygltf and of the importer.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "ikg/runtime/runtime.h"
#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Mat4d = Eigen::Matrix4d;
using Bytes = std::vector<unsigned char>;

// --- An independent reader: JSON, GLB BIN chunk or external .bin files, FLOAT accessors. -------

struct RawGltf {
  json doc;
  std::vector<Bytes> buffers;
};

std::uint32_t u32(const std::string& s, std::size_t at) {
  std::uint32_t v;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}

RawGltf read_raw(const fs::path& path) {
  const std::string bytes = ikg::test::read_file(path);
  RawGltf raw;
  std::string bin;
  if (bytes.compare(0, 4, "glTF") == 0) {
    const std::uint32_t json_length = u32(bytes, 12);
    raw.doc = json::parse(bytes.substr(20, json_length));
    const std::size_t bin_at = 20 + json_length;
    if (bin_at + 8 <= bytes.size()) bin = bytes.substr(bin_at + 8, u32(bytes, bin_at));
  } else {
    raw.doc = json::parse(bytes);
  }
  for (const auto& buffer : raw.doc.value("buffers", json::array())) {
    std::string data;
    if (!buffer.contains("uri")) {
      data = bin;
    } else {
      const std::string uri = buffer["uri"];
      REQUIRE(uri.rfind("data:", 0) != 0);  // the shared assets use files
      data = ikg::test::read_file(path.parent_path() / uri);
    }
    raw.buffers.emplace_back(data.begin(), data.end());
  }
  return raw;
}

int components(const std::string& type) {
  const std::map<std::string, int> n = {
      {"SCALAR", 1}, {"VEC2", 2}, {"VEC3", 3}, {"VEC4", 4}, {"MAT4", 16}};
  return n.at(type);
}

std::vector<double> raw_floats(const RawGltf& raw, int index) {
  const json& accessor = raw.doc["accessors"][index];
  REQUIRE(accessor["componentType"] == 5126);
  REQUIRE_FALSE(accessor.contains("sparse"));
  const json& view = raw.doc["bufferViews"][accessor["bufferView"].get<int>()];
  const int n = components(accessor["type"]);
  const std::size_t stride = view.value("byteStride", std::size_t(4 * n));
  const Bytes& buffer = raw.buffers[view["buffer"].get<int>()];
  const std::size_t base =
      view.value("byteOffset", std::size_t(0)) + accessor.value("byteOffset", std::size_t(0));
  std::vector<double> out;
  for (std::size_t i = 0; i < accessor["count"].get<std::size_t>(); ++i) {
    for (int c = 0; c < n; ++c) {
      float f;
      std::memcpy(&f, buffer.data() + base + i * stride + 4 * c, 4);
      out.push_back(f);
    }
  }
  return out;
}

// T * R * S, written out from the quaternion formula rather than through Eigen's geometry module.
Mat4d trs(const std::vector<double>& t, std::vector<double> q, const std::vector<double>& s) {
  const double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& c : q) c /= len;
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  Mat4d m = Mat4d::Identity();
  m(0, 0) = 1 - 2 * (y * y + z * z);
  m(0, 1) = 2 * (x * y - z * w);
  m(0, 2) = 2 * (x * z + y * w);
  m(1, 0) = 2 * (x * y + z * w);
  m(1, 1) = 1 - 2 * (x * x + z * z);
  m(1, 2) = 2 * (y * z - x * w);
  m(2, 0) = 2 * (x * z - y * w);
  m(2, 1) = 2 * (y * z + x * w);
  m(2, 2) = 1 - 2 * (x * x + y * y);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) *= s[c];
    m(r, 3) = t[r];
  }
  return m;
}

struct RawTrs {
  std::vector<double> t{0, 0, 0}, r{0, 0, 0, 1}, s{1, 1, 1};
  bool has_matrix = false;
  Mat4d matrix = Mat4d::Identity();
};

RawTrs raw_node(const json& node) {
  RawTrs n;
  if (node.contains("matrix")) {
    n.has_matrix = true;
    for (int k = 0; k < 16; ++k) n.matrix(k % 4, k / 4) = node["matrix"][k].get<double>();
  }
  if (node.contains("translation")) n.t = node["translation"].get<std::vector<double>>();
  if (node.contains("rotation")) n.r = node["rotation"].get<std::vector<double>>();
  if (node.contains("scale")) n.s = node["scale"].get<std::vector<double>>();
  return n;
}

Mat4d local_matrix(const RawTrs& n) {
  return n.has_matrix ? n.matrix : trs(n.t, n.r, n.s);
}

std::vector<int> raw_parents(const json& doc) {
  std::vector<int> parent(doc["nodes"].size(), -1);
  for (std::size_t i = 0; i < doc["nodes"].size(); ++i) {
    for (int c : doc["nodes"][i].value("children", std::vector<int>())) parent[c] = int(i);
  }
  return parent;
}

// World matrices of every node, with the nodes' TRS overridden by `pose`.
std::vector<Mat4d> raw_world(const json& doc, const std::map<int, RawTrs>& pose) {
  const std::vector<int> parent = raw_parents(doc);
  std::vector<Mat4d> world(parent.size());
  std::vector<bool> done(parent.size(), false);
  for (std::size_t i = 0; i < parent.size(); ++i) {
    std::vector<int> chain;
    for (int n = int(i); n != -1 && !done[n]; n = parent[n]) chain.push_back(n);
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      const int n = *it;
      const auto p = pose.find(n);
      const Mat4d local = local_matrix(p != pose.end() ? p->second : raw_node(doc["nodes"][n]));
      world[n] = parent[n] == -1 ? local : Mat4d(world[parent[n]] * local);
      done[n] = true;
    }
  }
  return world;
}

// The pose every animated node holds at the first (or last) key of its channel.
std::map<int, RawTrs> raw_end_pose(const RawGltf& raw, int animation, bool last) {
  std::map<int, RawTrs> pose;
  const json& a = raw.doc["animations"][animation];
  for (const auto& channel : a["channels"]) {
    const std::string path = channel["target"]["path"];
    if (path == "weights") continue;
    const int node = channel["target"]["node"];
    if (!pose.count(node)) {
      pose[node] = raw_node(raw.doc["nodes"][node]);
      if (pose[node].has_matrix) {
        const ikg::Transform t = ikg::Transform::from_matrix(pose[node].matrix.cast<float>());
        pose[node] = RawTrs{{t.translation.x(), t.translation.y(), t.translation.z()},
                            {t.rotation.x(), t.rotation.y(), t.rotation.z(), t.rotation.w()},
                            {t.scale.x(), t.scale.y(), t.scale.z()}};
      }
    }
    const json& sampler = a["samplers"][channel["sampler"].get<int>()];
    const std::vector<double> values = raw_floats(raw, sampler["output"]);
    const std::size_t keys = raw.doc["accessors"][sampler["input"].get<int>()]["count"];
    const int width = path == "rotation" ? 4 : 3;
    const bool cubic = sampler.value("interpolation", "LINEAR") == std::string("CUBICSPLINE");
    const std::size_t key = last ? keys - 1 : 0;
    const std::size_t element = cubic ? 3 * key + 1 : key;
    std::vector<double> v(values.begin() + element * width, values.begin() + (element + 1) * width);
    if (path == "translation") pose[node].t = v;
    if (path == "rotation") pose[node].r = v;
    if (path == "scale") pose[node].s = v;
  }
  return pose;
}

double model_size(const std::vector<Mat4d>& world) {
  double size = 1.0;
  for (const Mat4d& m : world) size = std::max(size, m.block<3, 1>(0, 3).cwiseAbs().maxCoeff());
  return size;
}

// --- Checks shared by every asset. -----------------------------------------------------------

void check_structure(const ikg::Skeleton& s) {
  const auto n = std::size_t(s.joint_count());
  REQUIRE(n > 0);
  REQUIRE(s.parents.size() == n);
  REQUIRE(s.subtree_end.size() == n);
  REQUIRE(s.rest.size() == n);
  REQUIRE(s.inverse_bind.size() == n);
  REQUIRE(s.gltf_node.size() == n);
  REQUIRE(s.in_skin.size() == n);
  for (int i = 0; i < int(n); ++i) {
    INFO("joint " << i << " " << s.names[i]);
    REQUIRE(s.parents[i] < i);
    REQUIRE(s.subtree_end[i] > i);
    REQUIRE(s.subtree_end[i] <= int(n));
    REQUIRE(s.find_node(s.gltf_node[i]) == i);
    for (int j = 0; j < int(n); ++j) {
      bool ancestor = false;
      for (int k = j; k != -1; k = s.parents[k]) ancestor = ancestor || k == i;
      REQUIRE(s.is_ancestor(i, j) == ancestor);
    }
  }
}

void check_against_raw(const ikg::GltfDocument& doc, const RawGltf& raw) {
  const std::vector<int> parent = raw_parents(raw.doc);
  const std::vector<Mat4d> rest_world = raw_world(raw.doc, {});
  const double tolerance = 1e-5 * model_size(rest_world);
  for (const ikg::Skeleton& s : doc.skeletons) {
    INFO("skeleton " << s.name);
    check_structure(s);
    std::set<int> joints;
    if (s.gltf_skin >= 0) {
      const json& skin = raw.doc["skins"][s.gltf_skin];
      for (int j : skin["joints"]) joints.insert(j);
      std::vector<double> ibm;
      if (skin.contains("inverseBindMatrices")) ibm = raw_floats(raw, skin["inverseBindMatrices"]);
      for (std::size_t k = 0; k < skin["joints"].size(); ++k) {
        const int joint = s.find_node(skin["joints"][k]);
        REQUIRE(joint >= 0);
        Mat4d expected = Mat4d::Identity();
        if (!ibm.empty()) expected = Eigen::Map<const Mat4d>(&ibm[16 * k]);
        CHECK(s.inverse_bind[joint].cast<double>().isApprox(expected, 1e-6));
      }
    }
    for (int i = 0; i < s.joint_count(); ++i) {
      const int node = s.gltf_node[i];
      // Parents are the nodes' glTF parents; every ancestor of a joint is kept.
      if (parent[node] == -1) {
        CHECK(s.parents[i] == -1);
      } else {
        REQUIRE(s.parents[i] >= 0);
        CHECK(s.gltf_node[s.parents[i]] == parent[node]);
      }
      const json& n = raw.doc["nodes"][node];
      CHECK(s.names[i] == n.value("name", "node " + std::to_string(node)));
      if (s.gltf_skin >= 0) {
        CHECK(bool(s.in_skin[i]) == bool(joints.count(node)));
        if (!s.in_skin[i]) CHECK(s.inverse_bind[i].isIdentity());
      }
      CHECK(s.rest[i].matrix().cast<double>().isApprox(local_matrix(raw_node(n)), 1e-5));
    }
    std::vector<ikg::Mat4> model(s.rest.size());
    ikg::local_to_model(s, s.rest, model);
    for (int i = 0; i < s.joint_count(); ++i) {
      INFO("rest pose, joint " << s.names[i]);
      CHECK((model[i].cast<double>() - rest_world[s.gltf_node[i]]).cwiseAbs().maxCoeff() <=
            tolerance);
    }
  }

  for (std::size_t c = 0; c < doc.clips.size(); ++c) {
    const ikg::Clip& clip = doc.clips[c];
    const json& a = raw.doc["animations"][c];
    INFO("clip " << clip.name);
    CHECK(clip.gltf_animation == int(c));
    CHECK(clip.name == a.value("name", "animation " + std::to_string(c)));
    std::set<int> inputs;
    double end = 0, start = 1e30;
    std::size_t channels = 0;
    for (const auto& channel : a["channels"]) {
      if (channel["target"]["path"] == "weights") continue;
      ++channels;
      const json& sampler = a["samplers"][channel["sampler"].get<int>()];
      inputs.insert(sampler["input"].get<int>());
      const std::vector<double> times = raw_floats(raw, sampler["input"]);
      start = std::min(start, times.front());
      end = std::max(end, times.back());
    }
    CHECK(clip.tracks.size() == channels);
    CHECK(clip.timelines.size() == inputs.size());
    CHECK(clip.end == Approx(end).margin(1e-6));
    CHECK(clip.start == Approx(start).margin(1e-6));
    for (const ikg::Track& track : clip.tracks) {
      CHECK(track.joint == -1);
      const auto& times = clip.timelines.at(track.timeline);
      const std::size_t per_key = track.interpolation == ikg::Interpolation::cubic_spline ? 3 : 1;
      CHECK(track.values.size() == times.size() * per_key * track.width());
      if (track.path == ikg::TrackPath::rotation && per_key == 1) {
        for (std::size_t k = 0; k < times.size(); ++k) {
          CHECK(Eigen::Map<const ikg::Vec4>(&track.values[4 * k]).norm() ==
                Approx(1.0f).margin(1e-6));
        }
      }
    }

    // At the clip's ends every track holds its first or last key (glTF clamping).
    for (bool last : {false, true}) {
      const std::vector<Mat4d> expected = raw_world(raw.doc, raw_end_pose(raw, int(c), last));
      const float t = last ? clip.end + 0.25f : 0.0f;
      for (const ikg::Skeleton& s : doc.skeletons) {
        const ikg::Clip bound = ikg::bind(clip, s);
        ikg::SamplingCache cache;
        std::vector<ikg::Transform> local(s.rest.size());
        ikg::sample(bound, s, t, cache, local);
        std::vector<ikg::Mat4> model(s.rest.size());
        ikg::local_to_model(s, local, model);
        for (int i = 0; i < s.joint_count(); ++i) {
          INFO("t = " << t << ", skeleton " << s.name << ", joint " << s.names[i]);
          CHECK((model[i].cast<double>() - expected[s.gltf_node[i]]).cwiseAbs().maxCoeff() <=
                tolerance);
        }
      }
    }
  }
}

struct Loaded {
  ikg::GltfDocument doc;
  RawGltf raw;
};

std::optional<Loaded> load_asset(const std::string& relative) {
  const auto path = ikg::test::asset(relative);
  if (!path) return std::nullopt;
  auto doc = ikg::load_gltf(*path);
  INFO(relative);
  REQUIRE(doc.ok());
  return Loaded{std::move(doc.value()), read_raw(*path)};
}

#define LOAD_ASSET_OR_SKIP(var, relative)                                                    \
  auto var##_loaded = load_asset(relative);                                                  \
  if (!var##_loaded) IKG_SKIP("shared asset " << relative << " not found (IKG_ASSETS_DIR)"); \
  auto& var = *var##_loaded

int in_skin_count(const ikg::Skeleton& s) {
  int n = 0;
  for (auto v : s.in_skin) n += v;
  return n;
}

}  // namespace

TEST_CASE("glTF import: CesiumMan", "[runtime][gltf]") {
  LOAD_ASSET_OR_SKIP(a, "CesiumMan/CesiumMan.glb");
  REQUIRE(a.doc.skeletons.size() == 1);
  const ikg::Skeleton& s = a.doc.skeletons[0];
  CHECK(s.gltf_skin == 0);
  // 19 skin joints plus the armature and the Z_UP node above them, both `matrix` nodes.
  CHECK(s.joint_count() == 21);
  CHECK(in_skin_count(s) == 19);
  CHECK(s.names[0] == "Z_UP");
  CHECK(s.names[1] == "Armature");
  CHECK(s.subtree_end[0] == 21);
  // Z_UP turns the Z-up model to glTF's Y-up: -90 degrees about x.
  CHECK(std::abs(s.rest[0].rotation.angularDistance(
            ikg::Quat(Eigen::AngleAxisf(-float(M_PI) / 2, ikg::Vec3::UnitX())))) < 1e-5f);
  REQUIRE(a.doc.clips.size() == 1);
  const ikg::Clip& clip = a.doc.clips[0];
  CHECK(clip.name == "animation 0");
  CHECK(clip.tracks.size() == 57);
  CHECK(clip.timelines.size() == 19);
  CHECK(clip.end == Approx(2.0f));
  for (const auto& track : clip.tracks) CHECK(track.interpolation == ikg::Interpolation::linear);
  CHECK(a.doc.warnings.empty());
  check_against_raw(a.doc, a.raw);
}

TEST_CASE("glTF import: Fox", "[runtime][gltf]") {
  LOAD_ASSET_OR_SKIP(a, "Fox/Fox.glb");
  REQUIRE(a.doc.skeletons.size() == 1);
  const ikg::Skeleton& s = a.doc.skeletons[0];
  CHECK(in_skin_count(s) == 24);
  CHECK(s.joint_count() == 25);
  REQUIRE(a.doc.clips.size() == 3);
  CHECK(a.doc.clips[0].name == "Survey");
  CHECK(a.doc.clips[1].name == "Walk");
  CHECK(a.doc.clips[2].name == "Run");
  CHECK(a.doc.clips[0].duration() == Approx(3.4166667f));
  CHECK(a.doc.clips[1].duration() == Approx(0.7083333f));
  CHECK(a.doc.clips[2].duration() == Approx(1.1583333f));
  for (const auto& clip : a.doc.clips) {
    CHECK(clip.timelines.size() == 1);  // all 21 samplers share one input accessor
    CHECK(clip.tracks.size() == 21);
  }
  CHECK(a.doc.find_clip("Walk").value() == 1);
  CHECK(a.doc.find_clip("2").value() == 2);
  CHECK(a.doc.find_skeleton("0").value() == 0);
  check_against_raw(a.doc, a.raw);
}

TEST_CASE("glTF import: RiggedFigure", "[runtime][gltf]") {
  LOAD_ASSET_OR_SKIP(a, "RiggedFigure/RiggedFigure.glb");
  REQUIRE(a.doc.skeletons.size() == 1);
  CHECK(a.doc.skeletons[0].joint_count() == 21);
  CHECK(in_skin_count(a.doc.skeletons[0]) == 19);
  REQUIRE(a.doc.clips.size() == 1);
  CHECK(a.doc.clips[0].end == Approx(1.25f));
  CHECK(a.doc.clips[0].tracks.size() == 57);
  check_against_raw(a.doc, a.raw);
}

TEST_CASE("glTF import: RiggedSimple", "[runtime][gltf]") {
  LOAD_ASSET_OR_SKIP(a, "RiggedSimple/RiggedSimple.glb");
  REQUIRE(a.doc.skeletons.size() == 1);
  const ikg::Skeleton& s = a.doc.skeletons[0];
  CHECK(s.joint_count() == 4);  // Z_UP, Armature, Bone, Bone.001
  CHECK(s.names == std::vector<std::string>{"Z_UP", "Armature", "Bone", "Bone.001"});
  CHECK(s.parents == std::vector<int>{-1, 0, 1, 2});
  CHECK(s.subtree_end == std::vector<int>{4, 4, 4, 4});
  // Bone is a skin joint given as a `matrix`: its rest is the decomposed matrix.
  CHECK(s.in_skin[2] == 1);
  REQUIRE(a.doc.clips.size() == 1);
  CHECK(a.doc.clips[0].tracks.size() == 3);
  check_against_raw(a.doc, a.raw);
}

TEST_CASE("glTF import: SimpleSkin (.gltf, external buffers, non-unit quaternions)",
          "[runtime][gltf]") {
  LOAD_ASSET_OR_SKIP(a, "SimpleSkin/SimpleSkin.gltf");
  REQUIRE(a.doc.skeletons.size() == 1);
  const ikg::Skeleton& s = a.doc.skeletons[0];
  CHECK(s.joint_count() == 2);
  CHECK(s.names == std::vector<std::string>{"node 1", "node 2"});
  REQUIRE(a.doc.clips.size() == 1);
  const ikg::Clip& clip = a.doc.clips[0];
  REQUIRE(clip.tracks.size() == 1);
  CHECK(clip.tracks[0].path == ikg::TrackPath::rotation);
  CHECK(clip.end == Approx(5.5f));
  // The file's keys are slightly off unit length; the importer normalises each one.
  const json& sampler = a.raw.doc["animations"][0]["samplers"][0];
  const std::vector<double> raw = raw_floats(a.raw, sampler["output"]);
  double worst = 0;
  for (std::size_t k = 0; k < raw.size() / 4; ++k) {
    const double norm =
        std::sqrt(raw[4 * k] * raw[4 * k] + raw[4 * k + 1] * raw[4 * k + 1] +
                  raw[4 * k + 2] * raw[4 * k + 2] + raw[4 * k + 3] * raw[4 * k + 3]);
    worst = std::max(worst, std::abs(norm - 1));
    for (int c = 0; c < 4; ++c) {
      CHECK(clip.tracks[0].values[4 * k + c] == Approx(raw[4 * k + c] / norm).margin(1e-6));
    }
  }
  CHECK(worst > 1e-6);
  check_against_raw(a.doc, a.raw);
}

TEST_CASE("glTF import: InterpolationTest (node animation, no skin)", "[runtime][gltf]") {
  LOAD_ASSET_OR_SKIP(a, "InterpolationTest/InterpolationTest.glb");
  REQUIRE(a.doc.skeletons.size() == 1);
  const ikg::Skeleton& s = a.doc.skeletons[0];
  CHECK(s.name == "nodes");
  CHECK(s.gltf_skin == -1);
  REQUIRE(a.doc.clips.size() == 9);
  std::set<int> animated;
  for (const auto& clip : a.doc.clips) {
    REQUIRE(clip.tracks.size() == 1);
    const ikg::Track& track = clip.tracks[0];
    animated.insert(track.node);
    const std::string kind = clip.name.substr(0, clip.name.find(' '));
    const std::string path = clip.name.substr(clip.name.find(' ') + 1);
    INFO(clip.name);
    CHECK(std::string(ikg::to_string(track.interpolation)) == (kind == "CubicSpline" ? "CUBICSPLINE"
                                                               : kind == "Step"      ? "STEP"
                                                                                     : "LINEAR"));
    std::string lower = path;
    lower[0] = char(std::tolower(lower[0]));
    CHECK(std::string(ikg::to_string(track.path)) == lower);
    REQUIRE(s.find_node(track.node) >= 0);
    CHECK(s.in_skin[s.find_node(track.node)] == 1);
  }
  CHECK(animated.size() == 9);
  int in_skin = 0;
  for (auto v : s.in_skin) in_skin += v;
  CHECK(in_skin == 9);
  check_against_raw(a.doc, a.raw);
}

TEST_CASE("glTF import: RecursiveSkeletons (84 skins, no default scene)", "[runtime][gltf]") {
  LOAD_ASSET_OR_SKIP(a, "RecursiveSkeletons/RecursiveSkeletons.glb");
  CHECK_FALSE(a.raw.doc.contains("scene"));
  REQUIRE(a.doc.skeletons.size() == 84);
  for (std::size_t k = 0; k < 84; ++k) {
    CHECK(a.doc.skeletons[k].gltf_skin == int(k));
    CHECK(a.doc.skeletons[k].name == "skin " + std::to_string(k));
    CHECK(in_skin_count(a.doc.skeletons[k]) == int(a.raw.doc["skins"][k]["joints"].size()));
  }
  CHECK(a.doc.find_skeleton("skin 83").value() == 83);
  CHECK(a.doc.find_skeleton("83").value() == 83);
  REQUIRE(a.doc.clips.size() == 1);
  CHECK(a.doc.clips[0].name == "Track0");
  CHECK(a.doc.clips[0].tracks.size() == 840);
  CHECK(a.doc.clips[0].timelines.size() == 840);  // one input accessor per sampler
  check_against_raw(a.doc, a.raw);
}

// --- Synthetic files for what the assets do not cover. ----------------------------------------

namespace {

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

// A two-node file (root → joint) with one buffer; tests add accessors and animations.
struct Builder {
  json doc = json::parse(R"({
    "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
    "nodes": [{"name": "root", "children": [1]}, {"name": "joint", "translation": [0, 1, 0]}],
    "skins": [{"joints": [0, 1]}], "buffers": [{}], "bufferViews": [], "accessors": []
  })");
  Bytes bin;

  int add(const Bytes& bytes, int component_type, const char* type, std::size_t count,
          bool normalized = false) {
    while (bin.size() % 4) bin.push_back(0);
    doc["bufferViews"].push_back(
        {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes.size()}});
    bin.insert(bin.end(), bytes.begin(), bytes.end());
    json accessor = {{"bufferView", doc["bufferViews"].size() - 1},
                     {"componentType", component_type},
                     {"count", count},
                     {"type", type}};
    if (normalized) accessor["normalized"] = true;
    doc["accessors"].push_back(accessor);
    return int(doc["accessors"].size() - 1);
  }
  int add_floats(const std::vector<float>& v, const char* type) {
    Bytes bytes(v.size() * 4);
    std::memcpy(bytes.data(), v.data(), bytes.size());
    return add(bytes, 5126, type, v.size() / components(type));
  }
  void animate(int node, const char* path, int input, int output,
               const char* interpolation = "LINEAR") {
    if (!doc.contains("animations")) doc["animations"] = json::array({json::object()});
    json& a = doc["animations"][0];
    a["samplers"].push_back(
        {{"input", input}, {"output", output}, {"interpolation", interpolation}});
    a["channels"].push_back(
        {{"sampler", a["samplers"].size() - 1}, {"target", {{"node", node}, {"path", path}}}});
  }
  fs::path write(const fs::path& path) {
    if (bin.empty()) {
      doc.erase("buffers");
      doc.erase("bufferViews");
      doc.erase("accessors");
      ikg::test::write_file(path, doc.dump());
      return path;
    }
    doc["buffers"][0]["byteLength"] = bin.size();
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bin);
    ikg::test::write_file(path, doc.dump());
    return path;
  }
};

}  // namespace

TEST_CASE("glTF import: normalized integer rotations are decoded per the spec", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Builder b;
  const int times = b.add_floats({0.0f, 1.0f}, "SCALAR");
  // SHORT: max(c / 32767, -1); -32768 decodes to -1 like -32767.
  std::vector<std::int16_t> shorts = {0, 0, -32768, 32767, 16384, 0, 0, 32767};
  Bytes bytes(shorts.size() * 2);
  std::memcpy(bytes.data(), shorts.data(), bytes.size());
  const int rotations = b.add(bytes, 5122, "VEC4", 2, true);
  b.animate(1, "rotation", times, rotations);
  // UNSIGNED_BYTE translation: c / 255.
  const int translations = b.add({0, 51, 255, 0, 255, 0, 0, 0}, 5121, "VEC3", 2, true);
  b.animate(0, "translation", times, translations);
  auto doc = ikg::load_gltf(b.write(dir / "quantized.gltf"));
  REQUIRE(doc.ok());
  const ikg::Clip& clip = doc->clips[0];
  REQUIRE(clip.tracks.size() == 2);
  const auto& r = clip.tracks[0].values;
  // Key 0: (0, 0, -1, 1) normalised; key 1: (0.50002, 0, 0, 1) normalised.
  const float h = 1.0f / std::sqrt(2.0f);
  CHECK(r[0] == Approx(0.0f).margin(1e-7));
  CHECK(r[2] == Approx(-h));
  CHECK(r[3] == Approx(h));
  const float x = 16384.0f / 32767.0f;
  CHECK(r[4] == Approx(x / std::sqrt(x * x + 1)));
  CHECK(r[7] == Approx(1 / std::sqrt(x * x + 1)));
  const auto& t = clip.tracks[1].values;
  CHECK(t[0] == 0.0f);
  CHECK(t[1] == Approx(0.2f));
  CHECK(t[2] == 1.0f);
  CHECK(t[4] == 1.0f);
  // Two tracks, one input accessor: one timeline.
  CHECK(clip.timelines.size() == 1);
  CHECK(clip.tracks[0].timeline == clip.tracks[1].timeline);
}

TEST_CASE("glTF import: CUBICSPLINE keeps tangents as stored, weights are skipped with a warning",
          "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Builder b;
  const int times = b.add_floats({0.5f, 1.5f}, "SCALAR");
  const int spline =
      b.add_floats({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18}, "VEC3");
  b.animate(1, "translation", times, spline, "CUBICSPLINE");
  const int weights = b.add_floats({0.0f, 1.0f}, "SCALAR");
  b.animate(1, "weights", times, weights);
  auto doc = ikg::load_gltf(b.write(dir / "spline.gltf"));
  REQUIRE(doc.ok());
  REQUIRE(doc->clips[0].tracks.size() == 1);
  const ikg::Track& track = doc->clips[0].tracks[0];
  CHECK(track.interpolation == ikg::Interpolation::cubic_spline);
  REQUIRE(track.values.size() == 18);
  for (int i = 0; i < 18; ++i) CHECK(track.values[i] == float(i + 1));
  CHECK(doc->clips[0].start == 0.5f);
  CHECK(doc->clips[0].end == 1.5f);
  for (const auto& w : doc->warnings) UNSCOPED_INFO(w);
  REQUIRE(doc->warnings.size() == 1);
  CHECK(doc->warnings[0] == "animations[0].channels[1]: weights channel skipped");
}

TEST_CASE("glTF import: without scenes, every parentless node is a root", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Builder b;
  b.doc.erase("scene");
  b.doc.erase("scenes");
  b.doc["nodes"].push_back({{"name", "other"}, {"children", {3}}});
  b.doc["nodes"].push_back({{"name", "other joint"}});
  b.doc["skins"].push_back({{"joints", {3}}, {"name", "second"}});
  auto doc = ikg::load_gltf(b.write(dir / "noscene.gltf"));
  INFO((doc.ok() ? std::string() : doc.error().message));
  REQUIRE(doc.ok());
  REQUIRE(doc->skeletons.size() == 2);
  CHECK(doc->skeletons[0].names == std::vector<std::string>{"root", "joint"});
  CHECK(doc->skeletons[1].name == "second");
  CHECK(doc->skeletons[1].names == std::vector<std::string>{"other", "other joint"});
  CHECK(doc->skeletons[1].in_skin == std::vector<std::uint8_t>{0, 1});
  CHECK(doc->find_skeleton("second").value() == 1);
}

TEST_CASE("glTF import: choose_skeleton takes a name or index and defaults to the first",
          "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Builder b;
  b.doc["nodes"].push_back({{"name", "other"}, {"children", {3}}});
  b.doc["nodes"].push_back({{"name", "other joint"}});
  b.doc["skins"].push_back({{"joints", {3}}, {"name", "second"}});
  b.doc["scenes"][0]["nodes"].push_back(2);
  auto doc = ikg::load_gltf(b.write(dir / "two.gltf"));
  INFO((doc.ok() ? std::string() : doc.error().message));
  REQUIRE(doc.ok());
  REQUIRE(doc->skeletons.size() == 2);
  CHECK(doc->choose_skeleton("").value() == 0);
  CHECK(doc->choose_skeleton("second").value() == 1);
  CHECK(doc->choose_skeleton("1").value() == 1);
  const auto unknown = doc->choose_skeleton("third");
  REQUIRE_FALSE(unknown.ok());
  CHECK(unknown.error().message == doc->find_skeleton("third").error().message);

  Builder none;
  none.doc.erase("skins");
  none.doc.erase("animations");
  auto bare = ikg::load_gltf(none.write(dir / "bare.gltf"));
  INFO((bare.ok() ? std::string() : bare.error().message));
  REQUIRE(bare.ok());
  REQUIRE(bare->skeletons.empty());
  for (const char* skin : {"", "0"}) {
    const auto chosen = bare->choose_skeleton(skin);
    REQUIRE_FALSE(chosen.ok());
    CHECK(chosen.error().message ==
          (dir / "bare.gltf").string() + ": no skins and no animated nodes");
  }
}

TEST_CASE("glTF import: external buffers with escaped names, sparse accessors", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Builder b;
  const int times = b.add_floats({0.0f, 1.0f, 2.0f}, "SCALAR");
  // Scale keys all zero but for key 1, given sparsely.
  const int scales = b.add_floats({0, 0, 0, 0, 0, 0, 0, 0, 0}, "VEC3");
  b.doc["accessors"][scales].erase("bufferView");
  const int index_view = b.add({1, 0, 0, 0}, 5121, "SCALAR", 1);
  const int value_view = b.add_floats({2, 3, 4}, "VEC3");
  b.doc["accessors"][scales]["sparse"] = {
      {"count", 1},
      {"indices",
       {{"bufferView", b.doc["accessors"][index_view]["bufferView"]}, {"componentType", 5121}}},
      {"values", {{"bufferView", b.doc["accessors"][value_view]["bufferView"]}}}};
  b.animate(1, "scale", times, scales, "STEP");
  b.doc["buffers"][0]["byteLength"] = b.bin.size();
  b.doc["buffers"][0]["uri"] = "my%20data.bin";
  ikg::test::write_file(dir / "my data.bin", std::string(b.bin.begin(), b.bin.end()));
  ikg::test::write_file(dir / "sparse.gltf", b.doc.dump());
  auto doc = ikg::load_gltf(dir / "sparse.gltf");
  REQUIRE(doc.ok());
  const auto& v = doc->clips[0].tracks[0].values;
  CHECK(v == std::vector<float>{0, 0, 0, 2, 3, 4, 0, 0, 0});
}

TEST_CASE("glTF import: .glb with its BIN chunk", "[runtime][gltf]") {
  ikg::test::TempDir dir;
  Builder b;
  const int times = b.add_floats({0.0f, 1.0f}, "SCALAR");
  const int rotations = b.add_floats({0, 0, 0, 1, 0, 1, 0, 0}, "VEC4");
  b.animate(1, "rotation", times, rotations);
  b.doc["buffers"][0] = {{"byteLength", b.bin.size()}};
  std::string text = b.doc.dump();
  while (text.size() % 4) text += ' ';
  std::string bin(b.bin.begin(), b.bin.end());
  while (bin.size() % 4) bin += '\0';
  auto u32s = [](std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  const std::string glb = "glTF" + u32s(2) + u32s(std::uint32_t(28 + text.size() + bin.size())) +
                          u32s(std::uint32_t(text.size())) + "JSON" + text +
                          u32s(std::uint32_t(bin.size())) + std::string("BIN\0", 4) + bin;
  ikg::test::write_file(dir / "small.glb", glb);
  auto doc = ikg::load_gltf(dir / "small.glb");
  REQUIRE(doc.ok());
  CHECK(doc->clips[0].tracks[0].values == std::vector<float>{0, 0, 0, 1, 0, 1, 0, 0});
  CHECK(doc->skeletons[0].rest[1].translation == ikg::Vec3(0, 1, 0));
}
