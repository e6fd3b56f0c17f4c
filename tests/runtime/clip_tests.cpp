#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "ikg/runtime/clip.h"
#include "ikg/runtime/skeleton.h"

namespace {

using namespace ikg;

Clip clip_with_times(std::vector<std::vector<float>> timelines) {
  Clip c;
  c.timelines = std::move(timelines);
  c.end = 0.0f;
  for (std::size_t i = 0; i < c.timelines.size(); ++i) {
    Track t;
    t.node = static_cast<int>(i);
    t.timeline = static_cast<int>(i);
    t.values.assign(c.timelines[i].size() * 3, 0.0f);
    c.tracks.push_back(t);
    c.end = std::max(c.end, c.timelines[i].back());
  }
  return c;
}

std::vector<float> regular(int keys, double fps, double start = 0.0) {
  std::vector<float> times;
  for (int k = 0; k < keys; ++k) times.push_back(static_cast<float>(start + k / fps));
  return times;
}

Skeleton nodes_skeleton(std::vector<int> nodes) {
  Skeleton s;
  for (std::size_t j = 0; j < nodes.size(); ++j) {
    s.names.push_back("joint" + std::to_string(j));
    s.parents.push_back(static_cast<int>(j) - 1);
    s.subtree_end.push_back(static_cast<int>(nodes.size()));
    s.rest.emplace_back();
    s.inverse_bind.push_back(Mat4::Identity());
    s.in_skin.push_back(1);
  }
  s.gltf_node = std::move(nodes);
  return s;
}

}  // namespace

TEST_CASE("interpolations and paths print as glTF spells them", "[runtime][clip]") {
  REQUIRE(std::string(to_string(Interpolation::step)) == "STEP");
  REQUIRE(std::string(to_string(Interpolation::linear)) == "LINEAR");
  REQUIRE(std::string(to_string(Interpolation::cubic_spline)) == "CUBICSPLINE");
  REQUIRE(std::string(to_string(TrackPath::translation)) == "translation");
  REQUIRE(std::string(to_string(TrackPath::rotation)) == "rotation");
  REQUIRE(std::string(to_string(TrackPath::scale)) == "scale");
}

TEST_CASE("key_rate is the most common key interval's rate", "[runtime][clip]") {
  REQUIRE(key_rate(clip_with_times({regular(61, 30)})) == 30.0f);
  REQUIRE(key_rate(clip_with_times({regular(50, 24, 0.5)})) == 24.0f);
  REQUIRE(key_rate(clip_with_times({regular(100, 60, 3.0)})) == 60.0f);
  // Within 1% of a whole rate: rounded.
  REQUIRE(key_rate(clip_with_times({regular(40, 29.97)})) == 30.0f);
  // Not within 1%: kept.
  REQUIRE(key_rate(clip_with_times({regular(40, 14.2857)})) == Approx(14.2857f).epsilon(1e-4));
  // The most common interval wins over a few odd ones, across timelines.
  REQUIRE(key_rate(clip_with_times({regular(30, 25), {0.0f, 0.3f, 0.35f}, regular(5, 10)})) ==
          25.0f);
  // Fewer than two keys anywhere.
  REQUIRE(key_rate(clip_with_times({{0.5f}})) == 30.0f);
  REQUIRE(key_rate(Clip{}) == 30.0f);
}

TEST_CASE("frame_times covers [0, end] and always ends on the last frame", "[runtime][clip]") {
  SECTION("end on a frame") {
    Clip c = clip_with_times({regular(61, 30)});
    const auto times = frame_times(c, 30.0f);
    REQUIRE(times.size() == 61);
    REQUIRE(times.front() == 0.0f);
    REQUIRE(times.back() == c.end);
    for (std::size_t i = 1; i < times.size(); ++i)
      REQUIRE(times[i] - times[i - 1] == Approx(1.0 / 30).epsilon(1e-4));
  }
  SECTION("end between frames: one extra, shorter last frame") {
    Clip c;
    c.end = 1.01f;
    const auto times = frame_times(c, 30.0f);
    REQUIRE(times.size() == 32);
    REQUIRE(times[30] == Approx(1.0f));
    REQUIRE(times.back() == 1.01f);
  }
  SECTION("end a hair after a frame: no near-duplicate frame") {
    Clip c;
    c.end = 1.0f + 1e-6f;
    const auto times = frame_times(c, 30.0f);
    REQUIRE(times.size() == 31);
    REQUIRE(times.back() == c.end);
    REQUIRE(times[29] == Approx(29.0 / 30));
  }
  SECTION("end a hair before a frame") {
    Clip c;
    c.end = 1.0f - 1e-6f;
    const auto times = frame_times(c, 30.0f);
    REQUIRE(times.size() == 31);
    REQUIRE(times.back() == c.end);
  }
  SECTION("a still clip has one frame") {
    Clip c;
    REQUIRE(frame_times(c, 30.0f) == std::vector<float>{0.0f});
  }
  SECTION("a rate that is not positive and finite, or below 1 / end, gives the end frames") {
    // 1e-30 fps reached the baker from `--fps`; none of these may give NaN times or an allocation.
    Clip c;
    c.end = 2.5f;
    const std::vector<float> ends{0.0f, 2.5f};
    for (float fps : {0.0f, -0.0f, -30.0f, std::numeric_limits<float>::quiet_NaN(),
                      std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
                      1e-30f, std::numeric_limits<float>::denorm_min(), 0.39f}) {
      INFO(fps);
      CHECK(frame_times(c, fps) == ends);
    }
    CHECK(frame_times(Clip{}, std::numeric_limits<float>::quiet_NaN()) == std::vector<float>{0.0f});
    // Just above 1 / end there is a frame between.
    CHECK(frame_times(c, 0.5f).size() == 3);
  }
  SECTION("strictly increasing at any rate and length") {
    std::mt19937 rng(8);
    std::uniform_real_distribution<float> end(0.001f, 300.0f);
    std::uniform_real_distribution<float> fps(1.0f, 240.0f);
    for (int i = 0; i < 200; ++i) {
      Clip c;
      c.end = end(rng);
      const float rate = fps(rng);
      const auto times = frame_times(c, rate);
      REQUIRE(times.front() == 0.0f);
      REQUIRE(times.back() == c.end);
      REQUIRE(times.size() >= static_cast<std::size_t>(std::floor(c.end * rate)));
      REQUIRE(times.size() <= static_cast<std::size_t>(std::floor(c.end * rate)) + 2);
      for (std::size_t k = 1; k < times.size(); ++k) REQUIRE(times[k] > times[k - 1]);
    }
  }
}

TEST_CASE("bind keeps the skeleton's tracks and only the timelines they use", "[runtime][clip]") {
  Clip c = clip_with_times({regular(3, 30), regular(5, 30), regular(7, 30)});
  c.name = "walk";
  c.gltf_animation = 4;
  c.start = 0.0f;
  c.tracks[0].node = 11;  // not in the skeleton
  c.tracks[1].node = 20;
  c.tracks[2].node = 10;
  Track rotation;
  rotation.node = 10;
  rotation.path = TrackPath::rotation;
  rotation.timeline = 1;
  for (int k = 0; k < 5; ++k) rotation.values.insert(rotation.values.end(), {0, 0, 0, 1});
  c.tracks.push_back(rotation);

  const Skeleton s = nodes_skeleton({10, 20});
  const Clip bound = bind(c, s);
  REQUIRE(bound.name == "walk");
  REQUIRE(bound.gltf_animation == 4);
  REQUIRE(bound.end == c.end);
  REQUIRE(bound.start == c.start);
  REQUIRE(bound.tracks.size() == 3);
  REQUIRE(bound.timelines.size() == 2);
  for (const Track& t : bound.tracks) {
    REQUIRE(t.joint == s.find_node(t.node));
    REQUIRE(bound.timelines[static_cast<std::size_t>(t.timeline)].size() * t.width() ==
            t.values.size());
  }
  REQUIRE(bound.tracks[0].node == 20);
  REQUIRE(bound.tracks[0].joint == 1);
  REQUIRE(bound.tracks[1].joint == 0);
  // Prepared for sampling: every LINEAR track packed on its timeline.
  REQUIRE(bound.packed.size() == bound.timelines.size());
  std::size_t packed = 0;
  for (const PackedTimeline& p : bound.packed)
    packed += p.vec3_tracks.size() + p.quat_tracks.size();
  REQUIRE(packed == 3);
}
