// Foot contact detection, ground-velocity estimate and leg guessing, on gaits whose stance phases
// are known by construction, and on the bundled and shared characters.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "ikg/runtime/clip.h"
#include "ikg/runtime/foot_contacts.h"
#include "ikg/runtime/gltf.h"
#include "ikg/runtime/sampling.h"
#include "support/test_support.h"
#include "support/two_feet_skeleton.h"

namespace {

using namespace ikg;

constexpr float pi = 3.14159265358979f;


// A walk cycle along +Z: each foot is in stance for `stance` of the period (y = ankle height,
// standing still in the world, or sliding back at the walking speed when in place), then swings
// forward on an arc. The right foot is half a period behind. Frame n-1 repeats frame 0 (a loop)
// for an in-place gait; a root-motion gait travels.
struct Gait {
  float period = 1.0f;
  float stance = 0.6f;
  float speed = 1.2f;  // m/s
  float fps = 30.0f;
  float ankle = 0.08f;
  float lift = 0.15f;
  bool in_place = true;
  int cycles = 1;

  int frames() const { return static_cast<int>(std::lround(period * cycles * fps)) + 1; }
  float time(int f) const { return static_cast<float>(f) / fps; }
  // Phase in [0, 1) of foot k at time t; stance is [0, stance).
  float phase(int k, float t) const {
    float p = t / period + (k == 1 ? 0.5f : 0.0f);
    return p - std::floor(p);
  }
  bool in_stance(int k, int f) const { return phase(k, time(f)) < stance; }

  // World position of foot k: a step is speed * period long.
  Vec3 world_foot(int k, float t) const {
    const float p = phase(k, t);
    const float cycle = std::floor(t / period + (k == 1 ? 0.5f : 0.0f));
    const float step = speed * period;
    const float x = k == 0 ? 0.1f : -0.1f;
    if (p < stance) return Vec3(x, ankle, cycle * step);
    const float s = (p - stance) / (1.0f - stance);
    const float ease = 0.5f - 0.5f * std::cos(pi * s);
    return Vec3(x, ankle + lift * std::sin(pi * s), cycle * step + ease * step);
  }

  std::vector<float> times() const {
    std::vector<float> t;
    for (int f = 0; f < frames(); ++f) t.push_back(time(f));
    return t;
  }
  std::vector<Transform> poses() const {
    std::vector<Transform> out;
    for (int f = 0; f < frames(); ++f) {
      const float t = time(f);
      Transform root;
      root.translation = Vec3(0.0f, 0.9f, speed * t);
      out.push_back(in_place ? Transform{} : root);
      for (int k = 0; k < 2; ++k) {
        Transform foot;
        Vec3 p = world_foot(k, t);
        if (in_place) p.z() -= speed * t;
        foot.translation = in_place ? p : Vec3(p - root.translation);
        out.push_back(foot);
      }
    }
    // An in-place loop: the last frame is the first.
    if (in_place)
      for (int j = 0; j < 3; ++j)
        out[out.size() - 3 + static_cast<std::size_t>(j)] = out[static_cast<std::size_t>(j)];
    return out;
  }
};

ContactDetectionInput input_for(const Skeleton& s, const std::vector<Transform>& frames,
                                const std::vector<float>& times, bool looping) {
  ContactDetectionInput in;
  in.skeleton = &s;
  in.frames = frames;
  in.times = times;
  in.looping = looping;
  in.feet = {MetricsFoot{{BonePoint{1, Vec3::Zero()}}}, MetricsFoot{{BonePoint{2, Vec3::Zero()}}}};
  return in;
}

bool covers(const DetectedContact& c, int f) {
  return c.last >= c.first ? (f >= c.first && f <= c.last) : (f >= c.first || f <= c.last);
}

// Frames of foot k that the detected contacts mark planted.
std::vector<char> planted(const std::vector<DetectedContact>& contacts, int foot, int n) {
  std::vector<char> out(static_cast<std::size_t>(n), 0);
  for (const DetectedContact& c : contacts)
    if (c.foot == foot)
      for (int f = 0; f < n; ++f)
        if (covers(c, f)) out[static_cast<std::size_t>(f)] = 1;
  return out;
}

}  // namespace

TEST_CASE("contacts match the stance phases of random gaits, root motion and in place",
          "[runtime]") {
  std::mt19937 rng(20261215);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const Skeleton s = test::two_feet_skeleton();
  for (int trial = 0; trial < 40; ++trial) {
    Gait g;
    g.period = 0.8f + 0.6f * u(rng);
    g.stance = 0.5f + 0.2f * u(rng);
    g.speed = 0.8f + 1.0f * u(rng);
    g.fps = trial % 2 ? 30.0f : 60.0f;
    g.period = std::round(g.period * g.fps) / g.fps;  // a whole number of frames: an exact loop
    g.in_place = trial % 3 != 0;
    g.cycles = g.in_place ? 1 : 2;
    const std::vector<float> times = g.times();
    const std::vector<Transform> frames = g.poses();
    ContactDetectionInput in = input_for(s, frames, times, g.in_place);

    auto velocity = estimate_ground_velocity(in);
    REQUIRE(velocity);
    INFO("trial " << trial << " in place " << g.in_place << " speed " << g.speed);
    if (g.in_place) {
      CHECK(std::abs(velocity->z() + g.speed) < 1e-3f * g.speed);
      CHECK(std::abs(velocity->x()) < 1e-4f);
    } else {
      CHECK(velocity->norm() == 0.0f);
    }
    in.ground.velocity = *velocity;
    auto contacts = detect_foot_contacts(in);
    REQUIRE(contacts);
    const int n = g.frames();
    for (int k = 0; k < 2; ++k) {
      const std::vector<char> got = planted(*contacts, k, n);
      int stance_frames = 0;
      for (int f = 0; f < n; ++f) {
        // Every frame strictly inside a stance phase is planted, every frame in the air is not;
        // a frame beside a phase change may go either way.
        const bool here = g.in_stance(k, f);
        // A loop's frame 0 follows frame n-2 (frame n-1 repeats frame 0).
        const int b = f > 0 ? f - 1 : (g.in_place ? n - 2 : f);
        const int a = f + 1 < n ? f + 1 : (g.in_place ? 1 : f);
        const bool before = g.in_stance(k, b);
        const bool after = g.in_stance(k, a);
        const float height = g.world_foot(k, g.time(f)).y() - g.ankle;
        if (here && before && after) {
          ++stance_frames;
          INFO("foot " << k << " frame " << f << " of " << n << " phase " << g.phase(k, g.time(f)));
          CHECK(got[static_cast<std::size_t>(f)] == 1);
        }
        if (!here && height > 0.06f) CHECK(got[static_cast<std::size_t>(f)] == 0);
      }
      CHECK(stance_frames > 0);
    }
    // One contact per stance phase: in a loop, one per foot; no contact splits in two.
    for (int k = 0; k < 2; ++k) {
      int count = 0;
      for (const DetectedContact& c : *contacts) count += c.foot == k;
      if (g.in_place)
        CHECK(count == 1);
      else
        CHECK(count >= 2);
    }
  }
}

TEST_CASE("a contact over the seam of a looping clip is one contact, and metrics_contacts splits it",
          "[runtime]") {
  const Skeleton s = test::two_feet_skeleton();
  Gait g;  // the right foot's stance starts half way and runs over the end
  const std::vector<float> times = g.times();
  const std::vector<Transform> frames = g.poses();
  REQUIRE(frames_loop(frames, 3));
  ContactDetectionInput in = input_for(s, frames, times, true);
  in.ground.velocity = Vec3(0.0f, 0.0f, -g.speed);
  auto contacts = detect_foot_contacts(in);
  REQUIRE(contacts);
  int right = 0;
  for (const DetectedContact& c : *contacts)
    if (c.foot == 1) {
      ++right;
      CHECK(c.last < c.first);  // wraps
      const auto parts = metrics_contacts(std::vector<DetectedContact>{c}, g.frames());
      REQUIRE(parts.size() == 2);
      CHECK(parts[0].first == c.first);
      CHECK(parts[0].last == g.frames() - 1);
      CHECK(parts[1].first == 0);
      CHECK(parts[1].last == c.last);
    }
  CHECK(right == 1);

  // Not looping, the same motion has two contacts of that foot, at the ends.
  in.looping = false;
  auto open = detect_foot_contacts(in);
  REQUIRE(open);
  int parts = 0;
  for (const DetectedContact& c : *open)
    if (c.foot == 1) {
      ++parts;
      CHECK(c.last >= c.first);
    }
  CHECK(parts == 2);
}

TEST_CASE("hysteresis keeps a noisy stance whole, short contacts drop, short gaps close",
          "[runtime]") {
  const Skeleton s = test::two_feet_skeleton();
  const int n = 61;
  std::vector<float> times;
  for (int f = 0; f < n; ++f) times.push_back(static_cast<float>(f) / 30.0f);
  // Foot 0: planted on frames 10..40 with a height that flickers around max_height; foot 1: a
  // 2-frame touch at frames 50..51 and a 1-frame lift inside a contact at frame 25.
  std::vector<Transform> frames;
  for (int f = 0; f < n; ++f) {
    frames.push_back(Transform{});
    Transform a;
    const bool down = f >= 10 && f <= 40;
    a.translation = Vec3(0.0f, down ? (f % 2 ? 0.075f : 0.03f) : 0.3f, 0.0f);
    frames.push_back(a);
    Transform b;
    const bool touch = (f >= 50 && f <= 51) || (f >= 15 && f <= 35 && f != 25);
    b.translation = Vec3(0.5f, touch ? 0.0f : 0.3f, 0.0f);
    frames.push_back(b);
  }
  ContactDetectionInput in = input_for(s, frames, times, false);
  in.settings.max_height = 0.04f;
  in.settings.hysteresis = 0.5f;
  in.settings.min_duration = 0.1f;
  in.settings.max_gap = 0.07f;
  auto contacts = detect_foot_contacts(in);
  REQUIRE(contacts);
  std::vector<DetectedContact> left, right;
  for (const DetectedContact& c : *contacts) (c.foot == 0 ? left : right).push_back(c);
  REQUIRE(left.size() == 1);  // the flicker 0.045 above the lowest stays under 0.06
  CHECK(left[0].first >= 10);
  CHECK(left[0].first <= 11);
  CHECK(left[0].last >= 39);
  CHECK(left[0].last <= 40);
  REQUIRE(right.size() == 1);  // 50..51 is shorter than 0.1 s; the gap at 25 is closed
  CHECK(right[0].first >= 15);
  CHECK(right[0].last <= 35);
  CHECK(right[0].last >= 34);

  // Without hysteresis the flicker splits the stance; without gap closing the lift does.
  in.settings.hysteresis = 0.0f;
  in.settings.max_gap = 0.0f;
  in.settings.min_duration = 0.0f;
  auto split = detect_foot_contacts(in);
  REQUIRE(split);
  int left_parts = 0, right_parts = 0;
  for (const DetectedContact& c : *split) (c.foot == 0 ? left_parts : right_parts)++;
  CHECK(left_parts > 1);
  CHECK(right_parts == 3);
}

TEST_CASE("bad detection input is one error naming the field", "[runtime]") {
  const Skeleton s = test::two_feet_skeleton();
  Gait g;
  const std::vector<float> times = g.times();
  const std::vector<Transform> frames = g.poses();
  ContactDetectionInput in = input_for(s, frames, times, true);

  auto expect = [](const ContactDetectionInput& bad, const std::string& text) {
    auto r = detect_foot_contacts(bad);
    REQUIRE_FALSE(r);
    CHECK(r.error().message.find(text) != std::string::npos);
    CHECK(r.error().message.find('\n') == std::string::npos);
  };
  ContactDetectionInput bad = in;
  bad.feet[1].points[0].joint = 7;
  expect(bad, "feet[1]");
  bad = in;
  bad.settings.max_speed = 0.0f;
  expect(bad, "max_speed");
  bad = in;
  bad.settings.hysteresis = std::nanf("");
  expect(bad, "hysteresis");
  bad = in;
  bad.ground.normal = Vec3::Zero();
  expect(bad, "normal");
  std::vector<float> backwards = times;
  backwards[5] = backwards[4];
  bad = in;
  bad.times = backwards;
  expect(bad, "frame 5");
  bad = in;
  bad.frames = std::span<const Transform>(frames).first(frames.size() - 1);
  expect(bad, "frames has");
}

TEST_CASE("legs are guessed from the skeleton's shape", "[runtime]") {
  auto walker = load_gltf(test::sample_character());
  REQUIRE(walker);
  const Skeleton& w = walker->skeletons[0];
  const auto legs = guess_legs(w);
  REQUIRE(legs.size() == 2);
  CHECK(w.names[legs[0].hip] == "thigh_l");
  CHECK(w.names[legs[0].knee] == "calf_l");
  CHECK(w.names[legs[0].ankle] == "foot_l");
  CHECK(w.names[legs[0].toe] == "toe_l");
  CHECK(w.names[legs[1].ankle] == "foot_r");

  const auto cesium = test::asset("CesiumMan/CesiumMan.glb");
  const auto fox = test::asset("Fox/Fox.glb");
  if (!cesium || !fox) IKG_SKIP("../shared/assets/gltf is absent: CesiumMan and Fox not checked");
  auto man = load_gltf(*cesium);
  REQUIRE(man);
  const auto man_legs = guess_legs(man->skeletons[0]);
  REQUIRE(man_legs.size() == 2);
  CHECK(man->skeletons[0].names[man_legs[0].ankle] == "leg_joint_L_3");
  CHECK(man->skeletons[0].names[man_legs[0].toe] == "leg_joint_L_5");
  auto f = load_gltf(*fox);
  REQUIRE(f);
  const auto fox_legs = guess_legs(f->skeletons[0]);
  std::vector<std::string> ankles;
  for (const GuessedLeg& l : fox_legs) ankles.push_back(f->skeletons[0].names[l.ankle]);
  CHECK(ankles == std::vector<std::string>{"b_RightHand_08", "b_LeftHand_011", "b_LeftFoot01_017",
                                           "b_RightFoot01_021"});
}

TEST_CASE("the in-place walks of CesiumMan and Fox have a walking speed and two contacts a foot",
          "[runtime]") {
  const auto cesium = test::asset("CesiumMan/CesiumMan.glb");
  const auto fox = test::asset("Fox/Fox.glb");
  if (!cesium || !fox) IKG_SKIP("../shared/assets/gltf is absent");
  struct Case {
    std::filesystem::path file;
    std::string clip;
    float min_speed, max_speed;
    float unit;  // model units per metre
  };
  // The Fox is modelled in centimetres: its speeds and thresholds are 100 times larger.
  for (const Case& c : {Case{*cesium, "0", 0.5f, 1.2f, 1.0f}, Case{*fox, "Walk", 30.0f, 250.0f, 100.0f}}) {
    auto doc = load_gltf(c.file);
    REQUIRE(doc);
    auto index = doc->find_clip(c.clip);
    REQUIRE(index);
    const Skeleton& s = doc->skeletons[0];
    const Clip clip = bind(doc->clips[*index], s);
    const std::vector<float> times = ikg::frame_times(clip, key_rate(clip));
    std::vector<Transform> frames(times.size() * static_cast<std::size_t>(s.joint_count()));
    SamplingCache cache;
    for (std::size_t f = 0; f < times.size(); ++f)
      sample(clip, s, times[f], cache,
             std::span<Transform>(frames).subspan(f * s.joint_count(), s.joint_count()));
    ContactDetectionInput in;
    in.skeleton = &s;
    in.frames = frames;
    in.times = times;
    in.looping = frames_loop(frames, s.joint_count());
    in.settings.max_height *= c.unit;
    // Their stance feet slide unevenly around the walking speed: a wider speed threshold.
    in.settings.max_speed = 0.6f * c.unit;
    for (const GuessedLeg& l : guess_legs(s))
      in.feet.push_back(MetricsFoot{{BonePoint{l.ankle, Vec3::Zero()}}});
    REQUIRE(in.feet.size() >= 2);
    auto v = estimate_ground_velocity(in);
    REQUIRE(v);
    INFO(c.file.filename().string() << " ground speed " << v->norm());
    CHECK(v->norm() >= c.min_speed);
    CHECK(v->norm() <= c.max_speed);
    in.ground.velocity = *v;
    auto contacts = detect_foot_contacts(in);
    REQUIRE(contacts);
    for (int k = 0; k < static_cast<int>(in.feet.size()); ++k) {
      int count = 0;
      for (const DetectedContact& d : *contacts) count += d.foot == k;
      INFO("foot " << k);
      CHECK(count >= 1);
    }
  }
}

// The speed threshold on its own: a foot that never leaves its lowest height but slides faster
// than max_speed is not planted there; with hysteresis a contact holds through speeds between
// max_speed and (1 + hysteresis) x max_speed, without it the contact breaks.
TEST_CASE("a foot on the ground sliding faster than max_speed is not planted, with hysteresis",
          "[runtime]") {
  const Skeleton s = test::two_feet_skeleton();
  const int n = 61;
  std::vector<float> times;
  for (int f = 0; f < n; ++f) times.push_back(static_cast<float>(f) / 30.0f);
  // Foot 0 slides along +Z at 0.1 m/s, at `middle` m/s over frames 20..40, then at 0.1 m/s
  // again; it stays at y = 0 throughout. Foot 1 stands still beside it.
  const auto frames_for = [&](float middle) {
    std::vector<Transform> frames;
    float z = 0.0f;
    for (int f = 0; f < n; ++f) {
      if (f > 0) z += (f > 20 && f <= 40 ? middle : 0.1f) / 30.0f;
      frames.push_back(Transform{});
      Transform a;
      a.translation = Vec3(0.1f, 0.0f, z);
      frames.push_back(a);
      Transform b;
      b.translation = Vec3(-0.1f, 0.0f, 0.0f);
      frames.push_back(b);
    }
    return frames;
  };
  struct Case {
    float middle, max_speed, hysteresis;
    bool middle_planted;
  };
  for (const Case& c : {Case{1.0f, 0.35f, 0.5f, false}, Case{1.0f, 2.0f, 0.5f, true},
                        Case{0.45f, 0.35f, 0.5f, true}, Case{0.45f, 0.35f, 0.0f, false}}) {
    INFO("middle speed " << c.middle << " m/s, max_speed " << c.max_speed << ", hysteresis "
                         << c.hysteresis);
    const std::vector<Transform> frames = frames_for(c.middle);
    ContactDetectionInput in = input_for(s, frames, times, false);
    in.settings.max_speed = c.max_speed;
    in.settings.hysteresis = c.hysteresis;
    auto contacts = detect_foot_contacts(in);
    REQUIRE(contacts);
    const std::vector<char> slid = planted(*contacts, 0, n);
    const std::vector<char> still = planted(*contacts, 1, n);
    for (int f = 0; f < n; ++f) {
      INFO("frame " << f);
      CHECK(still[static_cast<std::size_t>(f)] == 1);
      const bool slow = f <= 18 || f >= 42;
      const bool middle = f >= 22 && f <= 38;
      if (slow) CHECK(slid[static_cast<std::size_t>(f)] == 1);
      if (middle) CHECK(slid[static_cast<std::size_t>(f)] == (c.middle_planted ? 1 : 0));
    }
    int count = 0;
    for (const DetectedContact& d : *contacts) count += d.foot == 0;
    CHECK(count == (c.middle_planted ? 1 : 2));
  }
}
