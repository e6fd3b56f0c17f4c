// Key reduction: reduced clips, written and read back through the glTF exporter and importer,
// re-sampled by the project's sampler, stay within both tolerances at every baked frame.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "ikg/runtime/key_reduction.h"
#include "ikg/runtime/runtime.h"
#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;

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

std::vector<ikg::Vec3> joint_positions(const ikg::Skeleton& skeleton,
                                       std::span<const ikg::Transform> frames) {
  const std::size_t n = skeleton.rest.size();
  std::vector<ikg::Mat4> model(n);
  std::vector<ikg::Vec3> positions;
  for (std::size_t f = 0; f * n < frames.size(); ++f) {
    ikg::local_to_model(skeleton, frames.subspan(f * n, n), model);
    for (const auto& m : model) positions.push_back(m.block<3, 1>(0, 3));
  }
  return positions;
}

struct Walker {
  ikg::GltfDocument doc;
  std::vector<float> times;
  std::vector<ikg::Transform> frames;
  const ikg::Skeleton& skeleton() const { return doc.skeletons[0]; }
};

Walker load_walker() {
  auto doc = ikg::load_gltf(ikg::test::sample_character());
  REQUIRE(doc.ok());
  Walker w{std::move(*doc), {}, {}};
  const ikg::Clip& clip = w.doc.clips[0];
  w.times = ikg::frame_times(clip, ikg::key_rate(clip));
  w.frames = sample_frames(clip, w.skeleton(), w.times);
  return w;
}

// The walk with a smooth random layer on every joint (and, when `jitter`, per-frame noise on the
// spine), so that each seed reduces differently.
std::vector<ikg::Transform> perturbed(const Walker& w, unsigned seed, bool jitter) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  const int joints = w.skeleton().joint_count();
  std::vector<ikg::Transform> frames = w.frames;
  for (int j = 0; j < joints; ++j) {
    const ikg::Vec3 axis = ikg::Vec3(unit(rng), unit(rng), unit(rng)).normalized();
    const float amplitude = 0.3f * unit(rng), frequency = 1.0f + 4.0f * std::abs(unit(rng));
    const float phase = 3.0f * unit(rng);
    const ikg::Vec3 shift = 0.05f * ikg::Vec3(unit(rng), unit(rng), unit(rng));
    for (std::size_t f = 0; f < w.times.size(); ++f) {
      ikg::Transform& t = frames[f * joints + j];
      const float s = std::sin(frequency * w.times[f] + phase);
      float angle = amplitude * s;
      if (jitter && (j == 2 || j == 3)) angle += 0.01f * unit(rng);
      t.rotation = (t.rotation * ikg::Quat(Eigen::AngleAxisf(angle, axis))).normalized();
      if (j == 0) t.translation += shift * s;
    }
  }
  return frames;
}

ikg::BakedClip baked_clip(const Walker& w, const std::vector<ikg::Transform>& frames,
                          const ikg::KeyReduction* reduction) {
  ikg::BakedClip baked;
  baked.name = "reduced";
  baked.times = w.times;
  baked.frames.assign(frames.begin(), frames.end());
  baked.source_clip = &w.doc.clips[0];
  if (reduction) baked.kept_keys = reduction->kept;
  return baked;
}

// Writes the clip, reads the file back and returns the largest model-space error of any joint at
// the baked frames, and the largest at each contact joint during its contacts.
struct Measured {
  float joint = 0.0f;
  float contact = 0.0f;
  std::size_t keys = 0;  // keys of the written animation, as re-imported
};

Measured write_and_measure(const Walker& w, const ikg::BakedClip& baked,
                           const std::vector<ikg::ReductionContact>& contacts,
                           const fs::path& path) {
  const auto written = ikg::write_gltf(w.doc, {&baked, 1}, path);
  INFO((written.ok() ? std::string() : written.error().message));
  REQUIRE(written.ok());
  auto again = ikg::load_gltf(path);
  REQUIRE(again.ok());
  const ikg::Clip& clip = again->clips.back();
  Measured m;
  for (const ikg::Track& t : clip.tracks)
    m.keys += clip.timelines[static_cast<std::size_t>(t.timeline)].size();
  const auto expected = joint_positions(w.skeleton(), baked.frames);
  const auto actual =
      joint_positions(again->skeletons[0], sample_frames(clip, again->skeletons[0], w.times));
  REQUIRE(actual.size() == expected.size());
  const int joints = w.skeleton().joint_count();
  for (std::size_t i = 0; i < expected.size(); ++i)
    m.joint = std::max(m.joint, (expected[i] - actual[i]).norm());
  for (const auto& c : contacts)
    for (int f = c.first; f <= c.last; ++f) {
      const std::size_t i = static_cast<std::size_t>(f * joints + c.joint);
      m.contact = std::max(m.contact, (expected[i] - actual[i]).norm());
    }
  return m;
}

}  // namespace

TEST_CASE("key reduction: reduced clips re-imported stay within both tolerances",
          "[runtime][key_reduction]") {
  const Walker w = load_walker();
  const ikg::Skeleton& s = w.skeleton();
  const int frames = static_cast<int>(w.times.size());
  ikg::test::TempDir dir;
  std::mt19937 rng(20261215);
  for (unsigned seed = 1; seed <= 6; ++seed) {
    INFO("seed " << seed);
    const auto frames_in = perturbed(w, seed, seed % 2 == 0);
    std::uniform_real_distribution<float> tol(0.0002f, 0.005f);
    std::uniform_int_distribution<int> start(0, frames / 2), length(3, frames / 2);
    ikg::KeyReductionInput in;
    in.skeleton = &s;
    in.frames = frames_in;
    in.times = w.times;
    in.joint_tolerance = tol(rng);
    in.contact_tolerance = in.joint_tolerance / 10.0f;
    for (const char* foot : {"foot_l", "toe_l", "foot_r", "toe_r"}) {
      const int first = start(rng);
      in.contacts.push_back({s.find(foot), first, std::min(frames - 1, first + length(rng))});
    }
    const auto reduced = ikg::reduce_keys(in);
    REQUIRE(reduced.ok());
    CHECK(reduced->joint_error <= in.joint_tolerance);
    CHECK(reduced->contact_error <= in.contact_tolerance);
    CHECK(reduced->keys_after < reduced->keys_before);
    for (const auto& kept : reduced->kept) {
      REQUIRE(kept.size() >= 2);
      CHECK(kept.front() == 0);
      CHECK(kept.back() == frames - 1);
    }
    const ikg::BakedClip baked = baked_clip(w, frames_in, &*reduced);
    const Measured m =
        write_and_measure(w, baked, in.contacts, dir / ("r" + std::to_string(seed) + ".glb"));
    INFO("tolerances " << in.joint_tolerance << " / " << in.contact_tolerance << ", errors "
                       << m.joint << " / " << m.contact);
    CHECK(m.joint <= in.joint_tolerance);
    CHECK(m.contact <= in.contact_tolerance);
    CHECK(m.keys == ikg::written_key_count(s, baked));
    // Without its contacts the same clip is allowed to move the feet by the joint tolerance: the
    // contacts are what keeps them tighter.
    ikg::KeyReductionInput loose = in;
    loose.contacts.clear();
    const auto coarse = ikg::reduce_keys(loose);
    REQUIRE(coarse.ok());
    CHECK(coarse->keys_after < reduced->keys_after);
    const Measured c = write_and_measure(w, baked_clip(w, frames_in, &*coarse), in.contacts,
                                         dir / ("c" + std::to_string(seed) + ".glb"));
    CHECK(c.contact > in.contact_tolerance);
  }
}

TEST_CASE("key reduction: a linear stretch reduces to its endpoints", "[runtime][key_reduction]") {
  // A two-joint chain: the root translates at constant velocity and the child turns at constant
  // angular velocity about one axis; nothing else moves.
  ikg::Skeleton s;
  s.names = {"root", "child", "tip"};
  s.parents = {-1, 0, 1};
  s.subtree_end = {3, 3, 3};
  s.rest.assign(3, ikg::Transform{});
  s.rest[1].translation = {0.0f, 0.5f, 0.0f};
  s.rest[2].translation = {0.0f, 0.5f, 0.0f};
  s.inverse_bind.assign(3, ikg::Mat4::Identity());
  s.gltf_node = {0, 1, 2};
  s.in_skin = {1, 1, 1};
  std::vector<float> times;
  std::vector<ikg::Transform> frames;
  for (int f = 0; f <= 32; ++f) {
    const float t = f / 32.0f;
    times.push_back(t);
    std::vector<ikg::Transform> pose = s.rest;
    pose[0].translation = {0.25f * f / 8.0f, 0.0f, -0.125f * f / 8.0f};
    pose[1].rotation = ikg::Quat(Eigen::AngleAxisf(1.2f * t, ikg::Vec3::UnitZ()));
    frames.insert(frames.end(), pose.begin(), pose.end());
  }
  ikg::KeyReductionInput in;
  in.skeleton = &s;
  in.frames = frames;
  in.times = times;
  in.joint_tolerance = 1e-5f;
  in.contact_tolerance = 1e-6f;
  in.contacts = {{2, 0, 32}};
  const auto reduced = ikg::reduce_keys(in);
  REQUIRE(reduced.ok());
  for (const auto& kept : reduced->kept) CHECK(kept == std::vector<int>{0, 32});
  CHECK(reduced->keys_before == 9u * 33u);
  CHECK(reduced->keys_after == 9u * 2u);

  // A bend in the middle of the stretch costs exactly one key in the channel that bends.
  for (int f = 16; f <= 32; ++f) frames[f * 3 + 0].translation.y() = 0.02f * (f - 16) / 16.0f;
  const auto bent = ikg::reduce_keys(in);
  REQUIRE(bent.ok());
  CHECK(bent->kept[0] == std::vector<int>{0, 16, 32});
  CHECK(bent->keys_after == 9u * 2u + 1u);
}

TEST_CASE("key reduction: tolerance 0 keeps every frame that moves a joint, and only those",
          "[runtime][key_reduction]") {
  const Walker w = load_walker();
  const ikg::Skeleton& s = w.skeleton();
  const int joints = s.joint_count(), frames = static_cast<int>(w.times.size());
  // The walk, with the head's rotation noisy at every frame and one arm held still.
  std::vector<ikg::Transform> in_frames = w.frames;
  const int head = s.find("head"), upperarm = s.find("upperarm_l");
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  for (int f = 0; f < frames; ++f) {
    ikg::Transform& h = in_frames[f * joints + head];
    h.rotation = (h.rotation * ikg::Quat(Eigen::AngleAxisf(0.05f * unit(rng), ikg::Vec3::UnitY())))
                     .normalized();
    for (int j = upperarm; j < s.subtree_end[upperarm]; ++j) in_frames[f * joints + j] = s.rest[j];
  }
  ikg::KeyReductionInput in;
  in.skeleton = &s;
  in.frames = in_frames;
  in.times = w.times;
  in.joint_tolerance = 0.0f;
  in.contact_tolerance = 0.0f;
  const auto reduced = ikg::reduce_keys(in);
  REQUIRE(reduced.ok());
  // The head is an end joint: its rotation moves no joint but counts through its axis points.
  CHECK(reduced->kept[head * 3 + 1].size() == static_cast<std::size_t>(frames));
  for (int j = upperarm; j < s.subtree_end[upperarm]; ++j)
    for (int path = 0; path < 3; ++path) CHECK(reduced->kept[j * 3 + path].size() == 2u);
  ikg::test::TempDir dir;
  const ikg::BakedClip baked = baked_clip(w, in_frames, &*reduced);
  const Measured m = write_and_measure(w, baked, {}, dir / "zero.glb");
  CHECK(m.joint <= 1e-5f);  // float rounding of the sampler, not reduction
}

TEST_CASE("key reduction: same input, same keys and same bytes", "[runtime][key_reduction]") {
  const Walker w = load_walker();
  const auto frames = perturbed(w, 3, true);
  ikg::KeyReductionInput in;
  in.skeleton = &w.skeleton();
  in.frames = frames;
  in.times = w.times;
  in.joint_tolerance = 0.001f;
  in.contact_tolerance = 0.0001f;
  in.contacts = {{w.skeleton().find("foot_l"), 3, 12}, {w.skeleton().find("foot_r"), 30, 5}};
  const auto a = ikg::reduce_keys(in);
  const auto b = ikg::reduce_keys(in);
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  CHECK(a->kept == b->kept);
  ikg::test::TempDir dir;
  REQUIRE(ikg::write_gltf(w.doc, std::vector{baked_clip(w, frames, &*a)}, dir / "a.glb").ok());
  REQUIRE(ikg::write_gltf(w.doc, std::vector{baked_clip(w, frames, &*b)}, dir / "b.glb").ok());
  CHECK(ikg::test::read_file(dir / "a.glb") == ikg::test::read_file(dir / "b.glb"));
}

TEST_CASE("key reduction: bad input is an Error naming the field", "[runtime][key_reduction]") {
  const Walker w = load_walker();
  ikg::KeyReductionInput in;
  in.skeleton = &w.skeleton();
  in.frames = w.frames;
  in.times = w.times;
  for (float bad : {-0.001f, std::nanf(""), INFINITY}) {
    ikg::KeyReductionInput j = in, c = in;
    j.joint_tolerance = bad;
    c.contact_tolerance = bad;
    const auto rj = ikg::reduce_keys(j), rc = ikg::reduce_keys(c);
    REQUIRE_FALSE(rj.ok());
    REQUIRE_FALSE(rc.ok());
    CHECK_THAT(rj.error().message, Catch::Contains("joint_tolerance"));
    CHECK_THAT(rc.error().message, Catch::Contains("contact_tolerance"));
  }
  ikg::KeyReductionInput contact = in;
  contact.contacts = {{0, 0, static_cast<int>(w.times.size())}};
  REQUIRE_FALSE(ikg::reduce_keys(contact).ok());
  CHECK_THAT(ikg::reduce_keys(contact).error().message, Catch::Contains("contacts[0]"));
  ikg::KeyReductionInput short_frames = in;
  short_frames.frames = std::span(w.frames).first(w.frames.size() - 1);
  REQUIRE_FALSE(ikg::reduce_keys(short_frames).ok());

  // The exporter checks the kept frames it is given.
  ikg::BakedClip baked = baked_clip(w, w.frames, nullptr);
  baked.kept_keys.assign(w.skeleton().joint_count() * 3, {0, 1});
  ikg::test::TempDir dir;
  const auto written = ikg::write_gltf(w.doc, {&baked, 1}, dir / "bad.glb");
  REQUIRE_FALSE(written.ok());
  CHECK_THAT(written.error().message, Catch::Contains("kept_keys[0]"));
}

TEST_CASE("key reduction: reduced files pass the Khronos glTF-Validator",
          "[runtime][key_reduction][validator]") {
  const Walker w = load_walker();
  ikg::test::TempDir dir;
  std::vector<fs::path> files;
  const auto frames = perturbed(w, 5, false);
  ikg::KeyReductionInput in;
  in.skeleton = &w.skeleton();
  in.frames = frames;
  in.times = w.times;
  const auto reduced = ikg::reduce_keys(in);
  REQUIRE(reduced.ok());
  for (const char* name : {"walker.glb", "walker.gltf"}) {
    REQUIRE(ikg::write_gltf(w.doc, std::vector{baked_clip(w, frames, &*reduced)}, dir / name).ok());
    files.push_back(dir / name);
  }
  for (const char* asset : {"CesiumMan/CesiumMan.glb", "Fox/Fox.glb"}) {
    const auto path = ikg::test::asset(asset);
    if (!path) {
      WARN("skipped " << asset << ": shared asset not found");
      continue;
    }
    auto doc = ikg::load_gltf(*path);
    REQUIRE(doc.ok());
    std::vector<ikg::BakedClip> baked;
    for (std::size_t c = 0; c < doc->clips.size(); ++c) {
      ikg::BakedClip b;
      b.name = doc->clips[c].name + "_reduced";
      b.times = ikg::frame_times(doc->clips[c], ikg::key_rate(doc->clips[c]));
      const auto frames = sample_frames(doc->clips[c], doc->skeletons[0], b.times);
      b.frames.assign(frames.begin(), frames.end());
      b.source_clip = &doc->clips[c];
      ikg::KeyReductionInput r;
      r.skeleton = &doc->skeletons[0];
      r.frames = b.frames;
      r.times = b.times;
      const auto kept = ikg::reduce_keys(r);
      REQUIRE(kept.ok());
      b.kept_keys = kept->kept;
      baked.push_back(std::move(b));
    }
    const fs::path out = dir / (fs::path(asset).stem().string() + ".glb");
    REQUIRE(ikg::write_gltf(*doc, baked, out).ok());
    files.push_back(out);
  }
  const auto report = ikg::test::validate_gltf(files);
  if (!report) IKG_SKIP("node or tests/node/node_modules not installed");
  CHECK(*report == "");
}
