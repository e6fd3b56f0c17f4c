#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "ik_test_helpers.h"
#include "ikg/ik/two_bone_ik.h"

namespace {

using namespace ikg;
using namespace ikg::ik;
using namespace ikg::ik::test;

// A three-joint limb: the job's chain fields plus the same joints as a list for FK.
struct Limb {
  std::vector<LocalTransform> locals;  // root, mid, tip
  float l1 = 0.0f, l2 = 0.0f;          // root-space bone lengths
};

Limb random_limb(std::mt19937& rng) {
  Limb limb;
  limb.locals = random_chain(rng, 3, 0.3f, 1.0f, 1.2f);
  // Uniform scales inside the limb are allowed; give the root one.
  limb.locals[0].scale = Vec3::Constant(uniform(rng, 0.7f, 1.3f));
  const auto fk = chain_fk(Mat4::Identity(), limb.locals);
  limb.l1 = (position(fk[1]) - position(fk[0])).norm();
  limb.l2 = (position(fk[2]) - position(fk[1])).norm();
  return limb;
}

TwoBoneIK make_job(const Mat4& parent, const Limb& limb) {
  TwoBoneIK job;
  job.root_parent_ms = parent;
  job.root_local = limb.locals[0];
  job.mid_in_root = limb.locals[1];
  job.tip_in_mid = limb.locals[2];
  return job;
}

std::vector<LocalTransform> apply(const TwoBoneIK& job, const TwoBoneIKOutput& out) {
  std::vector<LocalTransform> l = {job.root_local, job.mid_in_root, job.tip_in_mid};
  l = corrected(l, {out.root_correction, out.mid_correction, out.tip_correction});
  l[1].translation *= out.stretch_scale;
  l[2].translation *= out.stretch_scale;
  return l;
}

Vec3 to_root_space(const Mat4& parent, const Vec3& p_ms) {
  return parent.topLeftCorner<3, 3>().inverse() * (p_ms - parent.topRightCorner<3, 1>());
}

// Model-space chain length of the input pose.
float length_ms(const Mat4& parent, const std::vector<LocalTransform>& locals) {
  const auto fk = chain_fk(parent, locals);
  return (position(fk[1]) - position(fk[0])).norm() + (position(fk[2]) - position(fk[1])).norm();
}

// A reachable target (root space) at a random direction and a distance inside the limb's range.
Vec3 random_reachable(std::mt19937& rng, const Limb& limb) {
  const float lo = std::abs(limb.l1 - limb.l2) + 0.05f * (limb.l1 + limb.l2);
  const float hi = 0.95f * (limb.l1 + limb.l2);
  return limb.locals[0].translation + random_unit(rng) * uniform(rng, lo, hi);
}

Vec3 transform_point(const Mat4& m, const Vec3& p) { return m.topLeftCorner<3, 3>() * p + m.topRightCorner<3, 1>(); }

}  // namespace

TEST_CASE("two-bone IK reaches reachable targets and keeps bone lengths", "[ik][two_bone]") {
  for (const RootCase& rc : root_cases()) {
    SECTION(rc.name) {
      std::mt19937 rng(1234);
      for (int trial = 0; trial < 300; ++trial) {
        const Limb limb = random_limb(rng);
        TwoBoneIK job = make_job(rc.matrix, limb);
        job.target_ms = transform_point(rc.matrix, random_reachable(rng, limb));
        job.bend_source = trial % 2 ? BendSource::pole_vector : BendSource::incoming;
        job.pole_ms = random_unit(rng);
        TwoBoneIKOutput out;
        REQUIRE(job.run(out).ok());
        const auto fk = chain_fk(rc.matrix, apply(job, out));
        const float len = length_ms(rc.matrix, limb.locals);
        const float err = (position(fk[2]) - job.target_ms).norm();
        INFO("trial " << trial << " error " << err << " length " << len);
        CHECK(err <= 1e-5f * len);
        CHECK(out.reached);
        CHECK(out.distance_ms == Approx(err).margin(1e-5f * len));
        // Bone lengths in root space (the local metric; a non-uniformly scaled parent changes
        // model-space lengths with orientation, as it does for the animation itself).
        const Vec3 a = to_root_space(rc.matrix, position(fk[0]));
        const Vec3 b = to_root_space(rc.matrix, position(fk[1]));
        const Vec3 c = to_root_space(rc.matrix, position(fk[2]));
        CHECK((b - a).norm() == Approx(limb.l1).margin(1e-5f));
        CHECK((c - b).norm() == Approx(limb.l2).margin(1e-5f));
        // The root stays where it was.
        CHECK((a - limb.locals[0].translation).norm() < 1e-5f);
      }
    }
  }
}

TEST_CASE("two-bone IK puts the knee in the pole plane, on the pole's side", "[ik][two_bone]") {
  for (const RootCase& rc : root_cases()) {
    SECTION(rc.name) {
      std::mt19937 rng(99);
      int checked = 0;
      for (int trial = 0; trial < 300; ++trial) {
        const Limb limb = random_limb(rng);
        TwoBoneIK job = make_job(rc.matrix, limb);
        const Vec3 t_root = random_reachable(rng, limb);
        job.target_ms = transform_point(rc.matrix, t_root);
        const bool joint_target = trial % 2 == 1;
        job.bend_source = joint_target ? BendSource::joint_target : BendSource::pole_vector;
        job.flip_guard = false;  // the pole's side, not the continuous one
        const Vec3 root_ms = position(chain_fk(rc.matrix, limb.locals)[0]);
        const Vec3 pole_dir = random_unit(rng);
        job.pole_ms = joint_target ? Vec3(root_ms + pole_dir * 0.7f) : pole_dir;
        const Vec3 d = (job.target_ms - root_ms).normalized();
        const Vec3 p = (job.pole_ms - (joint_target ? root_ms : Vec3::Zero())).normalized();
        if (d.cross(p).norm() < 0.3f) continue;  // near the pole line the pole fades out by design
        TwoBoneIKOutput out;
        REQUIRE(job.run(out).ok());
        const auto fk = chain_fk(rc.matrix, apply(job, out));
        const Vec3 knee = position(fk[1]) - root_ms;
        const Vec3 normal = d.cross(p).normalized();
        const float len = length_ms(rc.matrix, limb.locals);
        INFO("trial " << trial);
        CHECK(std::abs(knee.dot(normal)) <= 2e-5f * len);
        const Vec3 pole_side = p - d * p.dot(d);
        CHECK(knee.dot(pole_side) > 0.0f);
        ++checked;
      }
      CHECK(checked > 100);
    }
  }
}

TEST_CASE("two-bone IK honours the tip rotation modes and weights", "[ik][two_bone]") {
  for (const RootCase& rc : root_cases()) {
    SECTION(rc.name) {
      std::mt19937 rng(7);
      for (int trial = 0; trial < 100; ++trial) {
        const Limb limb = random_limb(rng);
        TwoBoneIK job = make_job(rc.matrix, limb);
        job.target_ms = transform_point(rc.matrix, random_reachable(rng, limb));
        job.bend_source = BendSource::pole_vector;
        job.pole_ms = random_unit(rng);
        const auto fk_in = chain_fk(rc.matrix, limb.locals);
        TwoBoneIKOutput out;

        job.tip_rotation = TipRotation::keep_local;
        REQUIRE(job.run(out).ok());
        CHECK(out.tip_correction.coeffs() == Quat::Identity().coeffs());

        job.tip_rotation = TipRotation::keep_model;
        REQUIRE(job.run(out).ok());
        {
          const auto fk = chain_fk(rc.matrix, apply(job, out));
          // The whole linear part of the tip's model matrix is unchanged, so its rotation too.
          CHECK((fk[2].topLeftCorner<3, 3>() - fk_in[2].topLeftCorner<3, 3>()).cwiseAbs().maxCoeff() < 2e-5f);
        }

        // Taking the target's rotation is defined by the tip's model frame's rotation; under a
        // non-uniformly scaled parent that frame is sheared and the rotation is a convention.
        if (rc.name != "non-uniform scale") {
          job.tip_rotation = TipRotation::match_target;
          job.target_rotation_ms = random_rotation(rng);
          REQUIRE(job.run(out).ok());
          const auto fk = chain_fk(rc.matrix, apply(job, out));
          CHECK(angle_between(model_rotation(fk[2]), job.target_rotation_ms) < 1e-3);
          // Half the rotation weight lands half-way (in angle) between keep_local and the target.
          job.rotation_weight = 0.5f;
          REQUIRE(job.run(out).ok());
          const auto fk_half = chain_fk(rc.matrix, apply(job, out));
          job.tip_rotation = TipRotation::keep_local;
          REQUIRE(job.run(out).ok());
          const auto fk_local = chain_fk(rc.matrix, apply(job, out));
          const double full = angle_between(model_rotation(fk_local[2]), job.target_rotation_ms);
          CHECK(angle_between(model_rotation(fk_half[2]), job.target_rotation_ms) ==
                Approx(full * 0.5).margin(2e-3));
          job.rotation_weight = 1.0f;
        }

        // Weight 0 gives the input pose exactly: identity corrections, no stretch.
        job.tip_rotation = TipRotation::match_target;
        job.position_weight = 0.0f;
        job.rotation_weight = 0.0f;
        job.stretch = true;
        REQUIRE(job.run(out).ok());
        CHECK(out.root_correction.coeffs() == Quat::Identity().coeffs());
        CHECK(out.mid_correction.coeffs() == Quat::Identity().coeffs());
        CHECK(out.tip_correction.coeffs() == Quat::Identity().coeffs());
        CHECK(out.stretch_scale == 1.0f);
      }
    }
  }
}

TEST_CASE("two-bone IK: unreachable targets, stretch, soften and the extension cap", "[ik][two_bone]") {
  for (const RootCase& rc : root_cases()) {
    SECTION(rc.name) {
      std::mt19937 rng(31);
      for (int trial = 0; trial < 100; ++trial) {
        const Limb limb = random_limb(rng);
        TwoBoneIK job = make_job(rc.matrix, limb);
        const Vec3 dir = random_unit(rng);
        const float reach = limb.l1 + limb.l2;
        const Vec3 a = limb.locals[0].translation;
        job.target_ms = transform_point(rc.matrix, a + dir * reach * 1.5f);
        TwoBoneIKOutput out;
        REQUIRE(job.run(out).ok());
        auto fk = chain_fk(rc.matrix, apply(job, out));
        // Straight toward the target, full length.
        Vec3 tip = to_root_space(rc.matrix, position(fk[2]));
        CHECK((tip - (a + dir * reach)).norm() < 1e-4f * reach);
        CHECK_FALSE(out.reached);

        // Stretch to the target when within the max scale.
        job.stretch = true;
        job.stretch_max_scale = 2.0f;
        REQUIRE(job.run(out).ok());
        CHECK(out.stretch_acted);
        CHECK(out.stretch_scale == Approx(1.5f).epsilon(1e-4));
        fk = chain_fk(rc.matrix, apply(job, out));
        CHECK((position(fk[2]) - job.target_ms).norm() < 1e-4f * length_ms(rc.matrix, limb.locals));
        job.stretch = false;

        // Soften: short of full extension, reported.
        job.soften = 0.95f;
        REQUIRE(job.run(out).ok());
        CHECK(out.soften_acted);
        fk = chain_fk(rc.matrix, apply(job, out));
        tip = to_root_space(rc.matrix, position(fk[2]));
        const float d = (tip - a).norm();
        CHECK(d < reach);
        CHECK(d > 0.95f * reach);
        job.soften = 1.0f;

        // The cap keeps the incoming extension.
        job.cap_at_input_extension = true;
        REQUIRE(job.run(out).ok());
        fk = chain_fk(rc.matrix, apply(job, out));
        tip = to_root_space(rc.matrix, position(fk[2]));
        const auto fk_in = chain_fk(Mat4::Identity(), limb.locals);
        CHECK((tip - a).norm() == Approx((position(fk_in[2]) - a).norm()).margin(1e-4f));
      }
    }
  }
}

TEST_CASE("two-bone IK never produces NaN on degenerate input", "[ik][two_bone]") {
  std::vector<Limb> limbs;
  Limb straight;
  straight.locals.resize(3);
  straight.locals[1].translation = Vec3(0, -0.5f, 0);
  straight.locals[2].translation = Vec3(0, -0.5f, 0);
  limbs.push_back(straight);
  Limb folded = straight;
  folded.locals[2].translation = Vec3(0, 0.5f, 0);  // tip back on the root
  limbs.push_back(folded);
  Limb zero_upper = straight;
  zero_upper.locals[1].translation = Vec3::Zero();
  limbs.push_back(zero_upper);
  Limb zero_lower = straight;
  zero_lower.locals[2].translation = Vec3::Zero();
  limbs.push_back(zero_lower);
  Limb zero_both = straight;
  zero_both.locals[1].translation = Vec3::Zero();
  zero_both.locals[2].translation = Vec3::Zero();
  limbs.push_back(zero_both);
  Limb bent = straight;
  bent.locals[2].translation = Vec3(0, -0.3f, 0.4f);
  limbs.push_back(bent);
  Limb unequal = bent;
  unequal.locals[2].translation = Vec3(0, -0.1f, 0.05f);
  limbs.push_back(unequal);

  const std::vector<Vec3> targets = {Vec3::Zero(),          Vec3(0, -1.0f, 0),   Vec3(0, -1e-7f, 0),
                                     Vec3(0, 1e6f, 0),      Vec3(0, -0.5f, 0),   Vec3(1e-20f, 0, 0),
                                     Vec3(0.3f, 0.2f, 0.1f), Vec3(0, 0, 5.0f)};
  const std::vector<Vec3> poles = {Vec3(0, -1, 0), Vec3(0, 1, 0), Vec3::Zero(), Vec3(0, 0, 1), Vec3(1e-30f, 0, 0)};
  int runs = 0;
  for (const RootCase& rc : root_cases()) {
    for (const Limb& limb : limbs) {
      for (const Vec3& t : targets) {
        for (const Vec3& p : poles) {
          for (int mode = 0; mode < 3; ++mode) {
            TwoBoneIK job = make_job(rc.matrix, limb);
            job.target_ms = transform_point(rc.matrix, t);
            job.pole_ms = p;
            job.bend_source = static_cast<BendSource>(mode);
            job.tip_rotation = static_cast<TipRotation>(mode);
            job.soften = mode == 1 ? 0.97f : 1.0f;
            job.stretch = mode == 2;
            job.cap_at_input_extension = mode == 1;
            job.twist_angle = mode * 0.3f;
            const Vec3 prev(0, 0, 1);
            job.previous_bend_ms = mode == 2 ? &prev : nullptr;
            TwoBoneIKOutput out;
            REQUIRE(job.run(out).ok());
            const bool finite = all_finite(out.root_correction) && all_finite(out.mid_correction) &&
                                all_finite(out.tip_correction) && std::isfinite(out.stretch_scale) &&
                                std::isfinite(out.distance_ms) && out.bend_direction_ms.allFinite();
            INFO(rc.name << " target " << t.transpose() << " pole " << p.transpose() << " mode " << mode);
            CHECK(finite);
            CHECK(std::abs(out.root_correction.norm() - 1.0f) < 1e-4f);
            CHECK(std::abs(out.mid_correction.norm() - 1.0f) < 1e-4f);
            ++runs;
          }
        }
      }
    }
  }
  CHECK(runs > 1000);
}

TEST_CASE("two-bone IK validate() names the rule that failed", "[ik][two_bone]") {
  TwoBoneIK job;
  job.mid_in_root.translation = Vec3(0, -0.5f, 0);
  job.tip_in_mid.translation = Vec3(0, -0.5f, 0);
  CHECK(job.validate().ok());
  TwoBoneIKOutput out;

  TwoBoneIK bad = job;
  bad.target_ms.x() = std::numeric_limits<float>::quiet_NaN();
  CHECK(bad.validate().error == IkError::non_finite_input);
  CHECK(bad.run(out).error == IkError::non_finite_input);
  CHECK(out.root_correction.coeffs() == Quat::Identity().coeffs());

  bad = job;
  bad.root_parent_ms = Mat4::Zero();
  bad.root_parent_ms(3, 3) = 1.0f;
  CHECK(bad.validate().error == IkError::root_parent_singular);

  bad = job;
  bad.root_local.rotation = Quat(2, 0, 0, 0);
  CHECK(bad.validate().error == IkError::not_unit_rotation);

  bad = job;
  bad.position_weight = 1.5f;
  CHECK(bad.validate().error == IkError::bad_weight);

  bad = job;
  bad.soften = 0.0f;
  CHECK(bad.validate().error == IkError::bad_setting);
  bad = job;
  bad.stretch_max_scale = 0.5f;
  CHECK(bad.validate().error == IkError::bad_setting);
  CHECK(std::string(bad.validate().message).find("stretch_max_scale") != std::string::npos);
}

namespace {

// Largest per-frame change of the root's and mid's model rotations along a target path.
struct SweepResult {
  double max_step = 0.0;
  bool guard_acted = false;
  float max_error_reachable = 0.0f;
};

SweepResult sweep(const Mat4& parent, bool guard, bool fade, float soften, float lateral) {
  // A leg: hip at the origin, thigh down, shin down and forward (knee bent forward, +z).
  Limb limb;
  limb.locals.resize(3);
  limb.locals[1].translation = Vec3(0, -0.5f, 0);
  limb.locals[1].rotation = Quat(Eigen::AngleAxisf(-0.4f, Vec3::UnitX()));
  limb.locals[2].translation = Vec3(0, -0.5f, 0);
  TwoBoneIK job = make_job(parent, limb);
  job.bend_source = BendSource::pole_vector;
  job.pole_ms = parent.topLeftCorner<3, 3>() * Vec3::UnitZ();  // pole line: the root's +z axis
  job.flip_guard = guard;
  job.pole_fade_angle = fade ? 0.15f : 0.0f;
  job.soften = soften;
  SweepResult r;
  Vec3 prev_bend;
  std::vector<Quat> last;
  const int frames = 2000;
  for (int f = 0; f <= frames; ++f) {
    // Through (lateral, 0, 0.5) on the pole line, out to 1.6x the reach.
    const float s = -0.6f + 1.8f * static_cast<float>(f) / frames;
    const Vec3 t_root = Vec3(lateral, 0.0f, 0.5f) + s * Vec3(0.0f, 1.0f, 0.5f);
    job.target_ms = transform_point(parent, t_root);
    job.previous_bend_ms = f > 0 ? &prev_bend : nullptr;
    TwoBoneIKOutput out;
    REQUIRE(job.run(out).ok());
    prev_bend = out.bend_direction_ms;
    r.guard_acted = r.guard_acted || out.flip_guard_acted;
    const auto fk = chain_fk(parent, apply(job, out));
    std::vector<Quat> now = {model_rotation(fk[0]), model_rotation(fk[1])};
    if (!last.empty())
      for (int j = 0; j < 2; ++j) r.max_step = std::max(r.max_step, angle_between(now[j], last[j]));
    last = now;
    if (t_root.norm() < 0.95f && soften == 1.0f)
      r.max_error_reachable = std::max(r.max_error_reachable, out.distance_ms);
  }
  return r;
}

}  // namespace

TEST_CASE("two-bone IK: a target swept through the pole line and past full extension moves the pose continuously",
          "[ik][two_bone]") {
  // The target moves 0.0011 (reach 1) per frame; a continuous pose turns a few hundredths of a
  // radian per frame at most, a flip turns about pi in one frame.
  for (const RootCase& rc : root_cases()) {
    SECTION(rc.name) {
      for (float lateral : {0.0f, 0.004f, -0.03f}) {
        INFO("lateral offset " << lateral);
        const SweepResult guarded = sweep(rc.matrix, true, true, 0.97f, lateral);
        CHECK(guarded.max_step < 0.1);
        const SweepResult hard = sweep(rc.matrix, true, true, 1.0f, lateral);
        CHECK(hard.max_error_reachable < 1e-4f);
        // Without soften the knee straightens as sqrt(reach - d): still no flip.
        CHECK(hard.max_step < 0.15);
        if (lateral == 0.0f) {
          CHECK(guarded.guard_acted);
          // Without the guard and the fade the knee flips to the other side of the pole line.
          const SweepResult naive = sweep(rc.matrix, false, false, 0.97f, lateral);
          CHECK(naive.max_step > 2.0);
        }
      }
    }
  }
}

namespace {

// The incoming limb's hinge (upper x lower bone) in the mid's own frame, for a root parent at I.
Vec3 incoming_hinge_in_mid(const Limb& limb) {
  const auto fk = chain_fk(Mat4::Identity(), limb.locals);
  const Vec3 n = (position(fk[1]) - position(fk[0])).cross(position(fk[2]) - position(fk[1]));
  return (model_rotation(fk[1]).conjugate() * n).normalized();
}

}  // namespace

TEST_CASE("two-bone IK with a mid hinge: the incoming plane's own normal gives the triangle's solve",
          "[ik][two_bone]") {
  for (const RootCase& rc : root_cases()) {
    SECTION(rc.name) {
      std::mt19937 rng(77);
      for (int trial = 0; trial < 200; ++trial) {
        const Limb limb = random_limb(rng);
        TwoBoneIK job = make_job(rc.matrix, limb);
        job.target_ms = transform_point(rc.matrix, random_reachable(rng, limb));
        job.bend_source = trial % 2 ? BendSource::pole_vector : BendSource::incoming;
        job.pole_ms = random_unit(rng);
        TwoBoneIKOutput plain, hinged;
        REQUIRE(job.run(plain).ok());
        const Vec3 hinge = incoming_hinge_in_mid(limb);
        job.mid_hinge = &hinge;
        REQUIRE(job.run(hinged).ok());
        INFO("trial " << trial);
        // Equal to rounding (chords of unit quaternions, both with w >= 0: acos near 1 would
        // magnify the last bits).
        CHECK((plain.root_correction.coeffs() - hinged.root_correction.coeffs()).norm() < 1e-4f);
        CHECK((plain.mid_correction.coeffs() - hinged.mid_correction.coeffs()).norm() < 1e-4f);
        CHECK(hinged.reached);
      }
    }
  }
}

TEST_CASE("two-bone IK with a mid hinge reaches its targets turning the mid about the hinge only",
          "[ik][two_bone]") {
  for (const RootCase& rc : root_cases()) {
    SECTION(rc.name) {
      std::mt19937 rng(4321);
      int solved = 0;
      for (int trial = 0; trial < 300; ++trial) {
        const Limb limb = random_limb(rng);
        TwoBoneIK job = make_job(rc.matrix, limb);
        // Any hinge: the solver makes it perpendicular to the upper bone (in the mid's frame,
        // the upper bone points back along the mid's translation).
        const Vec3 hinge = random_unit(rng);
        const Quat q_mid = limb.locals[1].rotation;
        const Vec3 upper = limb.locals[1].translation.normalized();
        const Vec3 h_root = q_mid * hinge;
        const Vec3 h_perp_root = (h_root - upper * h_root.dot(upper)).normalized();
        if ((h_root - upper * h_root.dot(upper)).norm() < 0.1f) continue;
        const Vec3 axis_in_mid = q_mid.conjugate() * h_perp_root;
        // The reach on the cone: the lower bone's part across the hinge turns.
        const Vec3 lower = q_mid * (limb.locals[2].translation.cwiseProduct(limb.locals[1].scale));
        const float l1 = limb.l1, l2 = limb.l2;
        const float m = (lower - h_perp_root * lower.dot(h_perp_root)).norm() * limb.locals[0].scale.x();
        if (m < 0.2f * l2) continue;
        const float far = std::sqrt(l1 * l1 + l2 * l2 + 2.0f * l1 * m);
        const float near = std::sqrt(std::max(0.0f, l1 * l1 + l2 * l2 - 2.0f * l1 * m));
        const Vec3 t_root =
            limb.locals[0].translation + random_unit(rng) * uniform(rng, near + 0.05f * (far - near), 0.95f * far);
        job.target_ms = transform_point(rc.matrix, t_root);
        job.mid_hinge = &hinge;
        TwoBoneIKOutput out;
        REQUIRE(job.run(out).ok());
        const auto fk = chain_fk(rc.matrix, apply(job, out));
        const float len = length_ms(rc.matrix, limb.locals);
        const float err = (position(fk[2]) - job.target_ms).norm();
        INFO("trial " << trial << " error " << err << " length " << len);
        CHECK(err <= 1e-5f * len);
        CHECK(out.reached);
        // The mid's correction leaves the hinge where it was: a turn about it and nothing else.
        CHECK((out.mid_correction * axis_in_mid - axis_in_mid).norm() < 1e-5f);
        const Vec3 a = to_root_space(rc.matrix, position(fk[0]));
        const Vec3 b = to_root_space(rc.matrix, position(fk[1]));
        const Vec3 c = to_root_space(rc.matrix, position(fk[2]));
        CHECK((b - a).norm() == Approx(limb.l1).margin(1e-5f));
        CHECK((c - b).norm() == Approx(limb.l2).margin(1e-5f));
        ++solved;
      }
      CHECK(solved > 100);
    }
  }
}

TEST_CASE("two-bone IK with a mid hinge: a nearly straight, noisy incoming knee gives a smooth solve",
          "[ik][two_bone]") {
  // A knee hinged about x whose incoming angle passes through straight, with 1 mrad of noise about
  // random axes each frame: the incoming triangle's plane then spins, the hinge does not.
  const Vec3 hinge = Vec3::UnitX();
  Limb limb;
  limb.locals.resize(3);
  limb.locals[1].translation = Vec3(0, -0.5f, 0);
  limb.locals[2].translation = Vec3(0, -0.5f, 0);
  const auto largest_step = [&](bool use_hinge) {
    std::mt19937 noise(99);
    double largest = 0.0;
    Quat previous = Quat::Identity();
    Vec3 bend;
    bool have_bend = false;
    for (int f = 0; f <= 120; ++f) {
      const float angle = 0.03f * std::sin(0.05f * static_cast<float>(f));
      const Quat jitter(Eigen::AngleAxisf(1e-3f, random_unit(noise)));
      limb.locals[1].rotation = (Quat(Eigen::AngleAxisf(angle, hinge)) * jitter).normalized();
      TwoBoneIK job = make_job(Mat4::Identity(), limb);
      job.target_ms = Vec3(0, -0.8f, 0.1f);
      job.mid_hinge = use_hinge ? &hinge : nullptr;
      job.previous_bend_ms = have_bend ? &bend : nullptr;
      TwoBoneIKOutput out;
      REQUIRE(job.run(out).ok());
      bend = out.bend_direction_ms;
      have_bend = true;
      const Quat knee = limb.locals[1].rotation * out.mid_correction;
      if (f > 0) largest = std::max(largest, angle_between(previous, knee));
      previous = knee;
    }
    return largest;
  };
  const double hinged = largest_step(true);
  const double plane = largest_step(false);
  INFO("largest per-frame knee turn: hinge " << hinged << " rad, incoming plane " << plane << " rad");
  // The incoming angle moves by at most 1.5 mrad a frame, the noise by 2 mrad.
  CHECK(hinged < 0.01);
  CHECK(plane > 0.1);  // what the hinge is for
}

TEST_CASE("two-bone IK with a degenerate mid hinge falls back to the triangle, never NaN", "[ik][two_bone]") {
  Limb straight;
  straight.locals.resize(3);
  straight.locals[1].translation = Vec3(0, -0.5f, 0);
  straight.locals[2].translation = Vec3(0, -0.5f, 0);
  Limb bent = straight;
  bent.locals[2].translation = Vec3(0, -0.3f, 0.4f);
  const std::vector<Vec3> hinges = {Vec3::Zero(), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(1, 0, 0),
                                    Vec3(0, -0.6f, 0.8f), Vec3(1e-30f, 0, 0), Vec3(1e20f, 0, 0)};
  const std::vector<Vec3> targets = {Vec3::Zero(), Vec3(0, -1.0f, 0), Vec3(0, 1e6f, 0), Vec3(0, -0.5f, 0),
                                     Vec3(0.3f, 0.2f, 0.1f)};
  for (const RootCase& rc : root_cases())
    for (const Limb* limb : {&straight, &bent})
      for (const Vec3& h : hinges)
        for (const Vec3& t : targets)
          for (int mode = 0; mode < 3; ++mode) {
            TwoBoneIK job = make_job(rc.matrix, *limb);
            job.target_ms = transform_point(rc.matrix, t);
            job.mid_hinge = &h;
            job.bend_source = static_cast<BendSource>(mode);
            job.soften = mode == 1 ? 0.97f : 1.0f;
            job.stretch = mode == 2;
            TwoBoneIKOutput out;
            REQUIRE(job.run(out).ok());
            INFO(rc.name << " hinge " << h.transpose() << " target " << t.transpose() << " mode " << mode);
            CHECK((all_finite(out.root_correction) && all_finite(out.mid_correction) &&
                   std::isfinite(out.distance_ms) && out.bend_direction_ms.allFinite()));
            CHECK(std::abs(out.mid_correction.norm() - 1.0f) < 1e-4f);
          }
  TwoBoneIK job;
  const Vec3 nan(std::numeric_limits<float>::quiet_NaN(), 0, 0);
  job.mid_hinge = &nan;
  CHECK(job.validate().error == IkError::non_finite_input);
}

namespace {

bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_bits(const Quat& a, const Quat& b) { return std::memcmp(a.coeffs().data(), b.coeffs().data(), 16) == 0; }
bool same_bits(const Vec3& a, const Vec3& b) { return std::memcmp(a.data(), b.data(), 12) == 0; }

}  // namespace

TEST_CASE("two-bone IK's common-case path gives the general path's bits", "[ik][two_bone]") {
  // run() solves the common case on a path of its own; run_reference() takes the general one.
  // Jobs drawn around the common case, with each setting that sends run() to the general path
  // switched on now and then, so both kinds of job are compared.
  int common = 0;
  for (const RootCase& rc : root_cases()) {
    SECTION(rc.name) {
      std::mt19937 rng(4711);
      for (int trial = 0; trial < 2000; ++trial) {
        const Limb limb = random_limb(rng);
        TwoBoneIK job = make_job(rc.matrix, limb);
        const float reach = limb.l1 + limb.l2;
        // Mostly reachable, sometimes past full extension or close to the root.
        const Vec3 t_root = limb.locals[0].translation + random_unit(rng) * uniform(rng, 0.02f, 1.3f) * reach;
        job.target_ms = transform_point(rc.matrix, t_root);
        const int bend = trial % 3;
        job.bend_source = bend == 0 ? BendSource::incoming : bend == 1 ? BendSource::pole_vector : BendSource::joint_target;
        job.pole_ms = bend == 2 ? transform_point(rc.matrix, limb.locals[0].translation + random_unit(rng) * 0.5f)
                                : Vec3(random_unit(rng));
        const Vec3 previous = random_unit(rng);
        job.previous_bend_ms = trial % 4 == 0 ? nullptr : &previous;
        job.flip_guard = trial % 5 != 0;
        job.stretch = trial % 7 == 0;
        job.stretch_start = 0.9f;
        job.soften = trial % 6 == 0 ? 0.97f : 1.0f;
        // The settings that always take the general path.
        const Vec3 hinge = random_unit(rng);
        const int rare = static_cast<int>(rng() % 16);
        if (rare == 0) job.mid_hinge = &hinge;
        if (rare == 1) job.cap_at_input_extension = true;
        if (rare == 2) job.position_weight = 0.6f;
        if (rare == 3) job.twist_angle = 0.4f;
        if (rare == 4) job.tip_rotation = TipRotation::keep_model;
        if (rare == 5) job.pole_weight = 0.5f;
        if (rare == 6) job.pole_weight = 0.0f;

        TwoBoneIKOutput fast, general;
        const IkStatus a = job.run(fast);
        const IkStatus b = job.run_reference(general);
        REQUIRE(a.ok() == b.ok());
        INFO("trial " << trial);
        CHECK(same_bits(fast.root_correction, general.root_correction));
        CHECK(same_bits(fast.mid_correction, general.mid_correction));
        CHECK(same_bits(fast.tip_correction, general.tip_correction));
        CHECK(same_bits(fast.stretch_scale, general.stretch_scale));
        CHECK(same_bits(fast.bend_direction_ms, general.bend_direction_ms));
        CHECK(same_bits(fast.distance_ms, general.distance_ms));
        CHECK(fast.reached == general.reached);
        CHECK(fast.flip_guard_acted == general.flip_guard_acted);
        CHECK(fast.soften_acted == general.soften_acted);
        CHECK(fast.stretch_acted == general.stretch_acted);
        common += rare > 6 ? 1 : 0;
      }
      CHECK(common > 1000);
    }
  }
}

TEST_CASE("two-bone IK: finite targets and poles far beyond float's comfort never give NaN", "[ik][two_bone]") {
  // Squares of coordinates past ~1e19 overflow float: the solve then fails with identity
  // corrections (IkError::overflow), on both of run()'s paths, instead of returning infinities.
  std::mt19937 rng(31337);
  int overflowed = 0;
  for (const RootCase& rc : root_cases()) {
    for (int trial = 0; trial < 400; ++trial) {
      const Limb limb = random_limb(rng);
      TwoBoneIK job = make_job(rc.matrix, limb);
      const float far = std::pow(10.0f, uniform(rng, 15.0f, 38.0f));
      job.target_ms = random_unit(rng) * far;
      if (trial % 3 == 0) job.target_ms = Vec3::Constant(far);
      job.bend_source = trial % 2 ? BendSource::pole_vector : BendSource::joint_target;
      job.pole_ms = trial % 4 == 0 ? Vec3(random_unit(rng) * far) : Vec3(random_unit(rng));
      job.stretch = trial % 5 == 0;
      if (trial % 7 == 0) job.mid_hinge = &job.pole_ms;  // any finite direction
      for (auto run : {&TwoBoneIK::run, &TwoBoneIK::run_reference}) {
        TwoBoneIKOutput out;
        const IkStatus status = (job.*run)(out);
        INFO("trial " << trial << " far " << far);
        CHECK((status.ok() || status.error == IkError::overflow));
        CHECK(out.root_correction.coeffs().allFinite());
        CHECK(out.mid_correction.coeffs().allFinite());
        CHECK(out.tip_correction.coeffs().allFinite());
        CHECK(out.bend_direction_ms.allFinite());
        CHECK(std::isfinite(out.stretch_scale));
        CHECK(std::isfinite(out.distance_ms));
        if (!status.ok()) {
          CHECK(out.root_correction.coeffs() == Quat::Identity().coeffs());
          ++overflowed;
        }
      }
    }
  }
  CHECK(overflowed > 100);  // the case is exercised
}
