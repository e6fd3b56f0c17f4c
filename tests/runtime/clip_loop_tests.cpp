// clip_loop: a clip loops in place (its last frame its first) or with root motion (its last
// frame its first moved by one horizontal travel), and a travelling loop counts only on ground
// that one travel leaves the same. Random root-motion gaits (fixed seed) of a root and two feet.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <vector>

#include "ikg/runtime/foot_contacts.h"
#include "support/two_feet_skeleton.h"

namespace {

using namespace ikg;


// One cycle of a walk along `direction` (horizontal, unit) at `speed`: the root travels, each foot
// stands for 60% of the period then swings one step on, the right half a period behind, so the
// last frame's local poses are the first's and the root is speed * period further. 30 fps.
struct Walk {
  std::vector<float> times;
  std::vector<Transform> frames;
  Vec3 travel;
};

Walk walk(float period, float speed, const Vec3& direction, float turn) {
  Walk w;
  const int n = static_cast<int>(std::lround(period * 30.0f)) + 1;
  period = static_cast<float>(n - 1) / 30.0f;
  const float step = speed * period;
  const Quat facing(Eigen::AngleAxisf(turn, Vec3::UnitY()));
  for (int f = 0; f < n; ++f) {
    const float t = static_cast<float>(f) / 30.0f;
    w.times.push_back(t);
    Transform root;
    root.translation = Vec3(0.3f, 0.9f, -0.2f) + direction * (speed * t);
    root.rotation = facing;
    w.frames.push_back(root);
    for (int k = 0; k < 2; ++k) {
      float p = t / period + (k == 1 ? 0.5f : 0.0f);
      const float cycle = std::floor(p);
      p -= cycle;
      const float s = p < 0.6f ? 0.0f : (p - 0.6f) / 0.4f;
      const float on = (cycle + 0.5f - 0.5f * std::cos(3.14159265f * s)) * step;
      const Vec3 world = Vec3(0.3f, 0.08f + 0.15f * std::sin(3.14159265f * s), -0.2f) +
                         direction * on + facing * Vec3(k == 0 ? 0.1f : -0.1f, 0.0f, 0.0f);
      Transform foot;
      foot.translation = facing.conjugate() * (world - root.translation);
      w.frames.push_back(foot);
    }
  }
  w.travel = direction * step;
  return w;
}

}  // namespace

TEST_CASE("clip_loop finds a root-motion loop's travel and rejects what does not repeat",
          "[runtime]") {
  const Skeleton s = test::two_feet_skeleton();
  std::mt19937 rng(6);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int trial = 0; trial < 20; ++trial) {
    const float heading = 6.2831853f * u(rng);
    const Vec3 direction(std::sin(heading), 0.0f, std::cos(heading));
    Walk w = walk(0.8f + 0.6f * u(rng), 0.5f + 1.5f * u(rng), direction, heading);
    INFO("trial " << trial << ": travel " << w.travel.transpose());
    REQUIRE_FALSE(frames_loop(w.frames, 3));

    const ClipLoop loop = clip_loop(s, w.frames);
    CHECK(loop.looping);
    CHECK((loop.travel - w.travel).norm() <= 1e-5f);
    CHECK(loop.travel.y() == 0.0f);

    // A foot left where it was while the root travels on: another local pose, no loop.
    std::vector<Transform> behind = w.frames;
    behind[behind.size() - 2].translation -= w.frames[0].rotation.conjugate() * w.travel;
    CHECK_FALSE(clip_loop(s, behind).looping);
    // A foot 1 mm off its travelled place, or turned by 1e-3 rad.
    std::vector<Transform> off = w.frames;
    off.back().translation.x() += 1e-3f;
    CHECK_FALSE(clip_loop(s, off).looping);
    std::vector<Transform> turned = w.frames;
    turned.back().rotation = Quat(Eigen::AngleAxisf(1e-3f, Vec3::UnitX())) * turned.back().rotation;
    CHECK_FALSE(clip_loop(s, turned).looping);
    // The whole body rising as it travels (a climb) is no horizontal loop.
    std::vector<Transform> climb = w.frames;
    climb[climb.size() - 3].translation.y() += 0.05f;
    CHECK_FALSE(clip_loop(s, climb).looping);

    // Ground: a level plane and a plane the travel runs along keep it; a plane it climbs and a
    // heightfield do not.
    const Ground level = Ground::plane(0.0f, Vec3::UnitY());
    const Ground along = Ground::plane(0.0f, Vec3::UnitY() + 0.2f * direction.cross(Vec3::UnitY()));
    const Ground climbing = Ground::plane(0.0f, Vec3(0.0f, 1.0f, 0.0f) - 0.1f * direction);
    Heightfield flat;
    flat.width = flat.height = 2;
    flat.heights.assign(4, 0.0f);
    flat.size = Vec2(10.0f, 10.0f);
    const auto field = Ground::heightfield(flat);
    REQUIRE(field);
    CHECK(clip_loop(s, w.frames, &level).looping);
    INFO("normal along the travel: " << along.normal_at(0.0f, 0.0f).transpose());
    CHECK(std::abs(along.normal_at(0.0f, 0.0f).dot(direction)) < 1e-5f);
    CHECK(clip_loop(s, w.frames, &along).looping);
    CHECK_FALSE(clip_loop(s, w.frames, &climbing).looping);
    CHECK_FALSE(clip_loop(s, w.frames, &*field).looping);
  }
}

TEST_CASE("a root-motion loop's contact over the seam is one contact given its travel",
          "[runtime]") {
  const Skeleton s = test::two_feet_skeleton();
  // 1 s at 1.2 m/s: the right foot stands from 0.5 s to 1.1 s, over the end.
  const Walk w = walk(1.0f, 1.2f, Vec3::UnitZ(), 0.0f);
  const ClipLoop loop = clip_loop(s, w.frames);
  REQUIRE(loop.looping);
  ContactDetectionInput in;
  in.skeleton = &s;
  in.frames = w.frames;
  in.times = w.times;
  in.feet = {MetricsFoot{{BonePoint{1, Vec3::Zero()}}}, MetricsFoot{{BonePoint{2, Vec3::Zero()}}}};
  for (const bool with_travel : {true, false}) {
    INFO((with_travel ? "with the loop's travel" : "as a loop in place"));
    in.looping = true;
    in.loop_travel = with_travel ? loop.travel : Vec3::Zero();
    auto velocity = estimate_ground_velocity(in);
    REQUIRE(velocity);
    CHECK(velocity->norm() == 0.0f);  // root motion
    auto contacts = detect_foot_contacts(in);
    REQUIRE(contacts);
    int right = 0;
    bool wraps = false;
    for (const DetectedContact& c : *contacts)
      if (c.foot == 1) {
        ++right;
        wraps = wraps || c.last < c.first;
      }
    if (with_travel) {
      CHECK(right == 1);
      CHECK(wraps);
    } else {
      // Without the travel the seam frames' speeds read a loop's travel in one frame: the
      // contact is cut there.
      CHECK_FALSE((right == 1 && wraps));
    }
  }
}
