// Motion-quality metrics on constructed motions whose answers are known analytically.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "ikg/runtime/motion_metrics.h"

namespace {

using namespace ikg;

// A chain: joint i's parent is i-1; rest translations as given, rest rotations identity.
Skeleton chain(const std::vector<Vec3>& rest_translations) {
  Skeleton s;
  const int count = static_cast<int>(rest_translations.size());
  for (int j = 0; j < count; ++j) {
    s.names.push_back("j" + std::to_string(j));
    s.parents.push_back(j - 1);
    s.subtree_end.push_back(count);
    Transform t;
    t.translation = rest_translations[static_cast<std::size_t>(j)];
    s.rest.push_back(t);
    s.inverse_bind.push_back(Mat4::Identity());
    s.gltf_node.push_back(j);
    s.in_skin.push_back(1);
  }
  return s;
}

std::vector<float> frame_times(int n, float fps, float start = 0.0f) {
  std::vector<float> t;
  for (int f = 0; f < n; ++f) t.push_back(start + static_cast<float>(f) / fps);
  return t;
}

// Every frame the rest pose.
std::vector<Transform> rest_frames(const Skeleton& s, int n) {
  std::vector<Transform> frames;
  for (int f = 0; f < n; ++f) frames.insert(frames.end(), s.rest.begin(), s.rest.end());
  return frames;
}

Transform& at(std::vector<Transform>& frames, const Skeleton& s, int f, int j) {
  return frames[static_cast<std::size_t>(f * s.joint_count() + j)];
}

MotionMetrics run(const MotionMetricsInput& input) {
  auto r = compute_motion_metrics(input);
  if (!r) FAIL(r.error().message);
  return *r;
}

// Root at the origin, a foot joint below it; the root is moved per frame.
struct FootRig {
  Skeleton skeleton = chain({Vec3::Zero(), Vec3(0.0f, -1.0f, 0.0f)});
  int n;
  std::vector<float> times;
  std::vector<Transform> frames;
  MotionMetricsInput input;

  explicit FootRig(int frame_count, float fps = 30.0f) : n(frame_count), times(frame_times(n, fps)) {
    frames = rest_frames(skeleton, n);
    input.skeleton = &skeleton;
    input.feet.push_back(MetricsFoot{{BonePoint{1, Vec3::Zero()}}});
  }
  // The foot's model position at frame f (the root carries it; the foot is 1 m below the root).
  void place_foot(int f, const Vec3& p) { at(frames, skeleton, f, 0).translation = p + Vec3(0, 1, 0); }
  MotionMetrics metrics() {
    input.frames = frames;
    input.times = times;
    return run(input);
  }
};

}  // namespace

TEST_CASE("foot skate: a planted foot sliding at a known speed", "[runtime][metrics]") {
  FootRig rig(10);
  const float speed = 0.5f;
  for (int f = 0; f < rig.n; ++f) rig.place_foot(f, Vec3(speed * rig.times[static_cast<std::size_t>(f)], 0, 0));
  rig.input.contacts = {{0, 0, 9}};

  SECTION("static ground: 0.5 m/s over 9 frame steps at 30 fps") {
    const MotionMetrics m = rig.metrics();
    REQUIRE(m.contacts.size() == 1);
    CHECK(m.contacts[0].skate == Approx(0.5 * 9 / 30.0).epsilon(1e-5));
    CHECK(m.total_skate == Approx(0.5 * 9 / 30.0).epsilon(1e-5));
    CHECK(m.contacts[0].first == 0);
    CHECK(m.contacts[0].last == 9);
  }
  SECTION("a ground frame moving with the foot: no skate") {
    rig.input.ground.velocity = Vec3(speed, 0, 0);
    const MotionMetrics m = rig.metrics();
    CHECK(m.total_skate == Approx(0.0).margin(1e-5));
  }
  SECTION("a ground frame moving the other way doubles it") {
    rig.input.ground.velocity = Vec3(-speed, 0, 0);
    CHECK(rig.metrics().total_skate == Approx(2 * 0.5 * 9 / 30.0).epsilon(1e-5));
  }
  SECTION("vertical motion and the ground velocity's normal part are not skate") {
    for (int f = 0; f < rig.n; ++f) rig.place_foot(f, Vec3(0, 0.01f * static_cast<float>(f % 2), 0));
    rig.input.ground.velocity = Vec3(0, 3.0f, 0);
    CHECK(rig.metrics().total_skate == Approx(0.0).margin(1e-6));
  }
  SECTION("only frames inside contacts count; per contact and total") {
    rig.input.contacts = {{0, 0, 2}, {0, 5, 9}};
    const MotionMetrics m = rig.metrics();
    REQUIRE(m.contacts.size() == 2);
    CHECK(m.contacts[0].skate == Approx(0.5 * 2 / 30.0).epsilon(1e-5));
    CHECK(m.contacts[1].skate == Approx(0.5 * 4 / 30.0).epsilon(1e-5));
    CHECK(m.total_skate == Approx(0.5 * 6 / 30.0).epsilon(1e-5));
  }
  SECTION("travel is path length: a foot going back and forth skates both ways") {
    for (int f = 0; f < rig.n; ++f) rig.place_foot(f, Vec3(0, 0, f % 2 == 0 ? 0.0f : 0.02f));
    CHECK(rig.metrics().total_skate == Approx(9 * 0.02).epsilon(1e-5));
  }
  SECTION("a tilted ground: horizontal means in the plane") {
    // Ground normal along x: motion along x is height, not skate.
    rig.input.ground.normal = Vec3(2.0f, 0, 0);  // not unit: normalised
    CHECK(rig.metrics().total_skate == Approx(0.0).margin(1e-6));
  }
}

TEST_CASE("foot skate: a contact wrapping around a looping clip is one contact", "[runtime][metrics]") {
  FootRig rig(10);
  // In place except a slide of 0.01 m per step over frames 7..9 and 0..2.
  const float xs[10] = {0.03f, 0.04f, 0.05f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.01f, 0.03f};
  for (int f = 0; f < rig.n; ++f) rig.place_foot(f, Vec3(xs[f], 0, 0));
  rig.input.contacts = {{0, 7, 9}, {0, 0, 2}, {0, 4, 5}};

  SECTION("looping: merged, no step across the seam") {
    rig.input.looping = true;
    const MotionMetrics m = rig.metrics();
    REQUIRE(m.contacts.size() == 2);
    CHECK(m.contacts[0].first == 7);
    CHECK(m.contacts[0].last == 2);
    CHECK(m.contacts[0].skate == Approx(0.03 + 0.02).epsilon(1e-5));
    CHECK(m.contacts[1].first == 4);
    CHECK(m.contacts[1].skate == Approx(0.0).margin(1e-7));
    CHECK(m.total_skate == Approx(0.05).epsilon(1e-5));
  }
  SECTION("not looping: two contacts") {
    const MotionMetrics m = rig.metrics();
    REQUIRE(m.contacts.size() == 3);
    CHECK(m.contacts[0].skate == Approx(0.03).epsilon(1e-5));
    CHECK(m.contacts[1].skate == Approx(0.02).epsilon(1e-5));
    CHECK(m.total_skate == Approx(0.05).epsilon(1e-5));
  }
}

TEST_CASE("penetration and float against the ground plane", "[runtime][metrics]") {
  FootRig rig(8);
  // A toe 0.1 m in front of the ankle and 0.05 m lower.
  rig.input.feet[0].points.push_back(BonePoint{1, Vec3(0, -0.05f, 0.1f)});
  for (int f = 0; f < rig.n; ++f) rig.place_foot(f, Vec3(0, 0.1f, 0));  // toe 0.05 above
  rig.place_foot(2, Vec3(0, 0.02f, 0));   // planted, ankle 0.02 above, toe 0.03 below
  rig.place_foot(3, Vec3(0, 0.03f, 0));   // planted, toe 0.02 below
  rig.place_foot(6, Vec3(0, -0.04f, 0));  // swing, ankle 0.04 below, toe 0.09 below
  rig.input.contacts = {{0, 1, 4}};

  SECTION("flat ground at 0") {
    const MotionMetrics m = rig.metrics();
    CHECK(m.max_penetration == Approx(0.09).epsilon(1e-5));
    CHECK(m.max_penetration_frame == 6);
    // Float is the contact point (the ankle) while planted: frames 1 and 4 at 0.1.
    CHECK(m.max_float == Approx(0.1).epsilon(1e-5));
    CHECK(m.contacts[0].max_float == Approx(0.1).epsilon(1e-5));
  }
  SECTION("a raised ground with a non-unit normal") {
    rig.input.ground.height = 0.05f;
    rig.input.ground.normal = Vec3(0, 4.0f, 0);
    const MotionMetrics m = rig.metrics();
    CHECK(m.max_penetration == Approx(0.14).epsilon(1e-5));
    CHECK(m.max_float == Approx(0.05).epsilon(1e-5));
  }
  SECTION("no point below: zero penetration, no frame") {
    rig.place_foot(2, Vec3(0, 0.1f, 0));
    rig.place_foot(3, Vec3(0, 0.1f, 0));
    rig.place_foot(6, Vec3(0, 0.1f, 0));
    rig.input.ground.height = -1.0f;
    const MotionMetrics m = rig.metrics();
    CHECK(m.max_penetration == 0.0f);
    CHECK(m.max_penetration_frame == -1);
    CHECK(m.max_float == Approx(1.1).epsilon(1e-5));
  }
}

// A heightfield of `columns` x `rows` texels over [origin, origin + size], heights from `height`.
Ground heightfield(int columns, int rows, Vec2 origin, Vec2 size, float (*height)(float, float)) {
  Heightfield field;
  field.width = columns;
  field.height = rows;
  field.origin = origin;
  field.size = size;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c)
      field.heights.push_back(height(origin.x() + size.x() * float(c) / float(columns - 1),
                                     origin.y() + size.y() * float(r) / float(rows - 1)));
  auto ground = Ground::heightfield(std::move(field));
  REQUIRE(ground.ok());
  return *ground;
}

TEST_CASE("penetration and float against a heightfield surface", "[runtime][metrics]") {
  // A 10 degree ramp up along +x: exact under bilinear sampling (heights linear in x).
  const float slope = std::tan(10.0f * 3.14159265f / 180.0f);
  static float s_slope;
  s_slope = slope;
  const Ground ramp =
      heightfield(5, 2, Vec2(-1, -1), Vec2(4, 2), [](float x, float) { return s_slope * x; });
  FootRig rig(9);
  rig.input.surface = &ramp;
  rig.input.contacts = {{0, 0, 8}};

  SECTION("a foot walking up the ramp on its surface: no penetration, no float, skate horizontal") {
    for (int f = 0; f < rig.n; ++f) {
      const float x = 0.25f * float(f);
      rig.place_foot(f, Vec3(x, slope * x, 0));
    }
    const MotionMetrics m = rig.metrics();
    CHECK(m.max_penetration == Approx(0.0).margin(1e-6));
    CHECK(m.max_float == Approx(0.0).margin(1e-6));
    CHECK(m.total_skate == Approx(0.25 * 8).epsilon(1e-5));  // along x, not along the slope
  }
  SECTION("a foot on flat ground y = 0 walking into the ramp penetrates it") {
    for (int f = 0; f < rig.n; ++f) rig.place_foot(f, Vec3(0.25f * float(f), 0, 0));
    const MotionMetrics m = rig.metrics();
    CHECK(m.max_penetration == Approx(slope * 2.0).epsilon(1e-5));
    CHECK(m.max_penetration_frame == 8);
    // The same motion against the plane y = 0 (no surface) neither penetrates nor floats.
    rig.input.surface = nullptr;
    const MotionMetrics flat = rig.metrics();
    CHECK(flat.max_penetration == 0.0f);
    CHECK(flat.max_float == Approx(0.0).margin(1e-6));
  }
  SECTION(
      "an in-place foot over a moving ground frame samples the ground where it is in that frame") {
    // The ground frame travels at -1 m/s along x: at time t the foot stands over x = t of the ramp.
    rig.input.ground.velocity = Vec3(-1.0f, 0.5f, 0);  // the Y part is ignored
    for (int f = 0; f < rig.n; ++f)
      rig.place_foot(f, Vec3(0, slope * rig.times[std::size_t(f)] + 0.01f, 0));
    const MotionMetrics m = rig.metrics();
    CHECK(m.max_penetration == Approx(0.0).margin(1e-6));
    CHECK(m.max_float == Approx(0.01).epsilon(1e-4));
  }
}

TEST_CASE("a surface's heights: random heightfields and feet at known heights above them",
          "[runtime][metrics]") {
  // Property: a foot placed d_f above the surface below its ground-frame position gives
  // penetration max(-d_f) and float max(d_f) over the contact, whatever the field and the motion.
  std::mt19937 rng(6);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  for (int trial = 0; trial < 50; ++trial) {
    CAPTURE(trial);
    Heightfield field;
    field.width = 2 + int(rng() % 6);
    field.height = 2 + int(rng() % 6);
    field.origin = Vec2(unit(rng), unit(rng));
    field.size = Vec2(1.0f + 2.0f * std::abs(unit(rng)), 1.0f + 2.0f * std::abs(unit(rng)));
    field.scale = 0.5f;
    for (int i = 0; i < field.width * field.height; ++i) field.heights.push_back(unit(rng));
    auto ground = Ground::heightfield(field);
    REQUIRE(ground.ok());

    FootRig rig(12);
    rig.input.surface = &*ground;
    rig.input.ground.velocity = Vec3(unit(rng), 0, unit(rng));
    rig.input.contacts = {{0, 2, 9}};
    float deepest = 0.0f, highest = 0.0f;
    for (int f = 0; f < rig.n; ++f) {
      const float t = rig.times[std::size_t(f)];
      // Anywhere, including outside the field (its border extends flat).
      const Vec3 in_ground_frame(2.0f * unit(rng), 0, 2.0f * unit(rng));
      const float d = 0.1f * unit(rng);
      const Vec3 p = in_ground_frame + rig.input.ground.velocity * t;
      rig.place_foot(
          f, Vec3(p.x(), ground->height_at(in_ground_frame.x(), in_ground_frame.z()) + d, p.z()));
      deepest = std::max(deepest, -d);
      if (f >= 2 && f <= 9) highest = std::max(highest, d);
    }
    const MotionMetrics m = rig.metrics();
    CHECK(m.max_penetration == Approx(deepest).margin(2e-6));
    CHECK(m.max_float == Approx(highest).margin(2e-6));
  }
}

TEST_CASE("a plane surface measures vertical heights, as Ground does", "[runtime][metrics]") {
  FootRig rig(4);
  for (int f = 0; f < rig.n; ++f)
    rig.place_foot(f, Vec3(0.3f * float(f), 0.05f - 0.1f * float(f), 0));
  rig.input.contacts = {{0, 0, 3}};
  const Ground level = Ground::plane(0.02f, Vec3::UnitY());
  rig.input.surface = &level;
  rig.input.ground.normal = Vec3::Zero();  // not used with a surface: no error
  const MotionMetrics on_surface = rig.metrics();
  rig.input.surface = nullptr;
  rig.input.ground.normal = Vec3::UnitY();
  rig.input.ground.height = 0.02f;
  const MotionMetrics on_plane = rig.metrics();
  CHECK(on_surface.max_penetration == Approx(on_plane.max_penetration).margin(1e-7));
  CHECK(on_surface.max_penetration == Approx(0.27).epsilon(1e-5));
  CHECK(on_surface.max_float == Approx(on_plane.max_float).margin(1e-7));
  CHECK(on_surface.total_skate == on_plane.total_skate);

  // A tilted plane: heights are vertical (Ground::height_above), not along the normal.
  const Ground tilted = Ground::plane(0.0f, Vec3(-1, 1, 0));  // y = x
  rig.input.surface = &tilted;
  const MotionMetrics m = rig.metrics();
  CHECK(m.max_penetration == Approx(0.9 + 0.25).epsilon(1e-5));  // frame 3: y = -0.25, x = 0.9
}

TEST_CASE("target error: distance of a bone point to its goal", "[runtime][metrics]") {
  FootRig rig(4);
  for (int f = 0; f < rig.n; ++f) rig.place_foot(f, Vec3(0, 0, 0));
  MetricsTarget target;
  target.point = BonePoint{1, Vec3(0.1f, 0, 0)};  // point at (0.1, 0, 0)
  const float nan = std::numeric_limits<float>::quiet_NaN();
  target.positions = {Vec3(0.1f, 0, 0), Vec3(0.1f, 0.3f, 0.4f), Vec3(nan, nan, nan), Vec3(0.2f, 0, 0)};
  rig.input.targets.push_back(target);
  const MotionMetrics m = rig.metrics();
  CHECK(m.max_target_error == Approx(0.5).epsilon(1e-5));
  CHECK(m.mean_target_error == Approx((0.0 + 0.5 + 0.1) / 3).epsilon(1e-5));
}

TEST_CASE("pops: peak angular acceleration by second differences", "[runtime][metrics]") {
  FootRig rig(12);
  const Vec3 axis = Vec3(1, 2, 2).normalized();

  SECTION("constant angular velocity: no acceleration") {
    for (int f = 0; f < rig.n; ++f)
      at(rig.frames, rig.skeleton, f, 1).rotation = Quat(Eigen::AngleAxisf(0.2f * static_cast<float>(f), axis));
    CHECK(rig.metrics().peak_angular_acceleration == Approx(0.0).margin(1e-2));
  }
  SECTION("theta = alpha t^2 / 2, uneven frame times: alpha") {
    const float alpha = 6.0f;
    rig.times = {0.0f, 0.03f, 0.07f, 0.1f, 0.15f, 0.18f, 0.2f, 0.25f, 0.3f, 0.34f, 0.4f, 0.45f};
    for (int f = 0; f < rig.n; ++f) {
      const float t = rig.times[static_cast<std::size_t>(f)];
      at(rig.frames, rig.skeleton, f, 1).rotation = Quat(Eigen::AngleAxisf(0.5f * alpha * t * t, axis));
    }
    const MotionMetrics m = rig.metrics();
    CHECK(m.peak_angular_acceleration == Approx(alpha).epsilon(2e-3));
    CHECK(m.peak_acceleration_joint == 1);
  }
  SECTION("a one-frame step of 0.1 rad at 30 fps: 0.1 * 30^2") {
    for (int f = 6; f < rig.n; ++f)
      at(rig.frames, rig.skeleton, f, 0).rotation = Quat(Eigen::AngleAxisf(0.1f, axis));
    const MotionMetrics m = rig.metrics();
    CHECK(m.peak_angular_acceleration == Approx(0.1 * 900).epsilon(1e-3));
    CHECK(m.peak_acceleration_joint == 0);
    CHECK((m.peak_acceleration_frame == 5 || m.peak_acceleration_frame == 6));
  }
  SECTION("looping: the seam frame is measured too") {
    // A triangle wave 0, 0.1, .. 0.5, 0.5, 0.4, .. 0.1, 0 (frame 11 duplicates frame 0): inside,
    // the turns at frames 5 and 6 change the velocity by 3 rad/s; across the seam it reverses
    // from -3 to +3 rad/s.
    for (int f = 0; f < rig.n; ++f)
      at(rig.frames, rig.skeleton, f, 1).rotation =
          Quat(Eigen::AngleAxisf(0.1f * static_cast<float>(std::min(f, 11 - f)), axis));
    const MotionMetrics open = rig.metrics();
    CHECK(open.peak_angular_acceleration == Approx(3 * 30).epsilon(1e-3));
    CHECK((open.peak_acceleration_frame == 5 || open.peak_acceleration_frame == 6));
    rig.input.looping = true;
    const MotionMetrics loop = rig.metrics();
    CHECK(loop.peak_angular_acceleration == Approx(6 * 30).epsilon(1e-3));
    CHECK(loop.peak_acceleration_frame == 0);
    CHECK(loop.peak_acceleration_joint == 1);
  }
}

TEST_CASE("deviation from the source clip", "[runtime][metrics]") {
  FootRig rig(5);
  const std::vector<Transform> source = rig.frames;
  for (int f = 0; f < rig.n; ++f)
    at(rig.frames, rig.skeleton, f, 1).rotation =
        Quat(Eigen::AngleAxisf(0.1f * static_cast<float>(f), Vec3::UnitX()));
  // A sign-flipped quaternion is the same rotation.
  at(rig.frames, rig.skeleton, 2, 0).rotation.coeffs() *= -1.0f;
  rig.input.source_frames = source;
  const MotionMetrics m = rig.metrics();
  CHECK(m.max_rotation_deviation == Approx(0.4).epsilon(1e-4));
  CHECK(m.mean_rotation_deviation == Approx((0.1 + 0.2 + 0.3 + 0.4) / 10).epsilon(1e-4));
}

TEST_CASE("leg over-extension and bone-length change", "[runtime][metrics]") {
  // Hip, knee 0.5 below, ankle 0.4 below the knee: reach 0.9.
  Skeleton s = chain({Vec3(0, 1, 0), Vec3(0, -0.5f, 0), Vec3(0, -0.4f, 0)});
  const int n = 3;
  std::vector<float> times = frame_times(n, 30.0f);
  std::vector<Transform> frames = rest_frames(s, n);
  // Frame 1: knee bent 90 degrees. Frame 2: shin stretched to 0.5 m.
  at(frames, s, 1, 1).rotation = Quat(Eigen::AngleAxisf(1.57079632679f, Vec3::UnitX()));
  MotionMetricsInput input;
  input.skeleton = &s;
  input.frames = frames;
  input.times = times;
  input.legs = {{0, 1, 2}};

  SECTION("straight at rest, bent, stretched") {
    at(frames, s, 2, 2).translation = Vec3(0, -0.5f, 0);
    const MotionMetrics m = run(input);
    CHECK(m.max_leg_extension == Approx(1.0 / 0.9).epsilon(1e-5));
    CHECK(m.max_leg_extension_frame == 2);
    CHECK(m.max_bone_length_change == Approx(0.25).epsilon(1e-5));
    CHECK(m.max_bone_length_change_joint == 2);
  }
  SECTION("no stretch: a straight leg is 1, rotations keep lengths") {
    const MotionMetrics m = run(input);
    CHECK(m.max_leg_extension == Approx(1.0).epsilon(1e-5));
    CHECK(m.max_leg_extension_frame == 0);
    CHECK(m.max_bone_length_change == Approx(0.0).margin(1e-5));
  }
  SECTION("bent only") {
    for (int f = 0; f < n; ++f)
      at(frames, s, f, 1).rotation = Quat(Eigen::AngleAxisf(1.57079632679f, Vec3::UnitX()));
    const MotionMetrics m = run(input);
    CHECK(m.max_leg_extension == Approx(std::sqrt(0.25 + 0.16) / 0.9).epsilon(1e-5));
  }
  SECTION("a shrunk bone counts too (relative change 0.5); scale of the parent stretches") {
    at(frames, s, 2, 2).translation = Vec3(0, -0.2f, 0);
    CHECK(run(input).max_bone_length_change == Approx(0.5).epsilon(1e-5));
    at(frames, s, 2, 2).translation = Vec3(0, -0.4f, 0);
    at(frames, s, 2, 1).scale = Vec3(1.0f, 1.5f, 1.0f);
    CHECK(run(input).max_bone_length_change == Approx(0.5).epsilon(1e-5));
  }
}

TEST_CASE("motion metrics are deterministic and reject bad input", "[runtime][metrics]") {
  FootRig rig(6);
  for (int f = 0; f < rig.n; ++f) rig.place_foot(f, Vec3(0.01f * static_cast<float>(f * f), -0.01f, 0));
  rig.input.contacts = {{0, 0, 5}};
  const MotionMetrics a = rig.metrics();
  const MotionMetrics b = rig.metrics();
  CHECK(a.total_skate == b.total_skate);
  CHECK(a.max_penetration == b.max_penetration);

  MotionMetricsInput& in = rig.input;
  in.frames = rig.frames;
  in.times = rig.times;
  auto fails = [&](const char* what) {
    auto r = compute_motion_metrics(in);
    INFO(what);
    CHECK_FALSE(r.ok());
  };
  {
    auto saved = in.contacts;
    in.contacts = {{0, 3, 2}};
    fails("last < first");
    in.contacts = {{1, 0, 2}};
    fails("bad foot");
    in.contacts = {{0, 0, 6}};
    fails("past the end");
    in.contacts = saved;
  }
  in.frames = std::span<const Transform>(rig.frames).first(5);
  fails("frame count");
  in.frames = rig.frames;
  std::vector<float> bad_times = rig.times;
  bad_times[3] = bad_times[2];
  in.times = bad_times;
  fails("times not increasing");
  in.times = rig.times;
  in.ground.normal = Vec3::Zero();
  fails("zero normal");
  in.ground.normal = Vec3::UnitY();
  in.legs = {{0, 1, 7}};
  fails("bad leg joint");
  in.legs.clear();
  std::vector<Transform> short_source(3);
  in.source_frames = short_source;
  fails("source size");
  in.source_frames = {};
  CHECK(compute_motion_metrics(in).ok());
}
