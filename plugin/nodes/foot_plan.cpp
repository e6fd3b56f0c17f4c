#include "foot_plan.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "ikg/runtime/forward_kinematics.h"
#include "ikg/runtime/sampling.h"
#include "node_util.h"

namespace ikg::ik::nodes {
namespace {

std::size_t idx(int i) {
  return static_cast<std::size_t>(i);
}

// Seconds from a forwards to b, wrapping over the seam of a loop of `period` seconds.
float forward(float a, float b, float period, bool looping) {
  float d = b - a;
  if (looping && period > 0.0f) {
    d = std::fmod(d, period);
    if (d < 0.0f) d += period;
  }
  return d;
}

bool inside(const PlannedContact& c, float t) {
  return c.end >= c.start ? (t >= c.start && t <= c.end) : (t >= c.start || t <= c.end);
}

// The clip sampled at its key rate: frame times and the local transforms of every frame.
struct SampledClip {
  std::vector<float> times;
  std::vector<Transform> frames;  // times.size() x joints
};

SampledClip sample_frames(const Skeleton& skeleton, const Clip& clip) {
  const int joints = skeleton.joint_count();
  const float rate = key_rate(clip);
  SampledClip out;
  out.times = frame_times(clip, rate > 0.0f ? rate : 30.0f);
  if (out.times.size() < 2) {
    out.times = {0.0f, 1.0f / 30.0f};  // a single pose: one still frame
  }
  out.frames.resize(out.times.size() * idx(joints));
  SamplingCache cache;
  for (std::size_t f = 0; f < out.times.size(); ++f)
    sample(clip, skeleton, out.times[f], cache,
           std::span<Transform>(out.frames).subspan(f * idx(joints), idx(joints)));
  return out;
}

}  // namespace

Vec3 knee_hinge(const Skeleton& skeleton, const Clip& clip, int hip, int knee, int ankle) {
  const SampledClip sampled = sample_frames(skeleton, clip);
  const std::size_t joints = idx(skeleton.joint_count());
  std::vector<Mat4> model(joints);
  Vec3 sum = Vec3::Zero();
  for (std::size_t f = 0; f < sampled.times.size(); ++f) {
    local_to_model(skeleton, std::span<const Transform>(sampled.frames).subspan(f * joints, joints),
                   model);
    const Vec3 h = model[idx(hip)].col(3).head<3>();
    const Vec3 k = model[idx(knee)].col(3).head<3>();
    const Vec3 a = model[idx(ankle)].col(3).head<3>();
    // The plane's normal unnormalised: its length is l1 l2 sin(bend), so frames with a straight
    // knee, whose plane is noise, weigh least.
    const Vec3 normal = (k - h).cross(a - k);
    sum += Transform::from_matrix(model[idx(knee)]).rotation.conjugate() * normal;
  }
  const float n = sum.norm();
  return n > 0.0f && std::isfinite(n) ? Vec3(sum / n) : Vec3(Vec3::Zero());
}

Result<FootPlan> plan_feet(const Skeleton& skeleton, const Clip& clip, std::span<const int> feet,
                           std::span<const GivenContact> given, const FootPlanSettings& settings) {
  const int joints = skeleton.joint_count();
  const SampledClip sampled = sample_frames(skeleton, clip);
  const std::vector<float>& times = sampled.times;
  const std::vector<Transform>& frames = sampled.frames;
  const int n = static_cast<int>(times.size());
  const float rate = key_rate(clip);

  FootPlan plan;
  plan.start_time = times.front();
  plan.period = times.back() - times.front();
  const ClipLoop loop = clip_loop(skeleton, frames, settings.ground);
  plan.looping = loop.looping;
  plan.loop_travel = loop.travel;

  ContactDetectionInput in;
  in.skeleton = &skeleton;
  in.frames = frames;
  in.times = times;
  in.looping = plan.looping;
  in.loop_travel = plan.loop_travel;
  in.ground.height = settings.source_ground;
  in.settings = settings.detection;
  for (int joint : feet) in.feet.push_back(MetricsFoot{{BonePoint{joint, Vec3::Zero()}}});

  switch (settings.motion) {
    case GroundMotion::automatic: {
      auto v = estimate_ground_velocity(in);
      if (!v) return v.error();
      plan.velocity = *v;
      break;
    }
    case GroundMotion::none:
      break;
    case GroundMotion::given:
      plan.velocity = Vec3(settings.velocity.x(), 0.0f, settings.velocity.z());
      break;
  }
  in.ground.velocity = plan.velocity;

  std::vector<DetectedContact> detected;
  auto found = detect_foot_contacts(in);
  if (!found) return found.error();
  // Feet with contacts written in the graph take those instead.
  for (const DetectedContact& c : *found) {
    const bool written = std::any_of(given.begin(), given.end(),
                                     [&](const GivenContact& g) { return g.foot == c.foot; });
    if (!written) detected.push_back(c);
  }

  // Contact point of every foot at every analysed frame, model space.
  std::vector<Mat4> model(idx(joints));
  std::vector<std::vector<Vec3>> points(feet.size(), std::vector<Vec3>(idx(n)));
  for (int f = 0; f < n; ++f) {
    local_to_model(skeleton,
                   std::span<const Transform>(frames).subspan(idx(f) * idx(joints), idx(joints)),
                   model);
    for (std::size_t k = 0; k < feet.size(); ++k)
      points[k][idx(f)] = model[idx(feet[k])].col(3).head<3>();
  }
  // The source at time t by linear interpolation between analysed frames (given contacts need
  // not fall on frames).
  const auto point_at = [&](std::size_t k, float t) {
    if (t <= times.front()) return points[k].front();
    if (t >= times.back()) return points[k].back();
    const auto it = std::upper_bound(times.begin(), times.end(), t);
    const int b = static_cast<int>(it - times.begin());
    const int a = b - 1;
    const float u = (t - times[idx(a)]) / (times[idx(b)] - times[idx(a)]);
    return Vec3((1.0f - u) * points[k][idx(a)] + u * points[k][idx(b)]);
  };

  for (const auto& p : points) {
    plan.first_position.push_back(p.front());
    plan.last_position.push_back(Vec3(p.back() - plan.velocity * (times.back() - times.front())));
  }

  plan.contacts.assign(feet.size(), {});
  for (const DetectedContact& c : detected)
    plan.contacts[idx(c.foot)].push_back(
        PlannedContact{.start = times[idx(c.first)], .end = times[idx(c.last)]});
  const float period = plan.period;
  const bool looping = plan.looping;
  for (const GivenContact& g : given) {
    PlannedContact c{.start = g.start, .end = g.end, .written_start = g.start};
    // A contact written while the source foot still swings (no source contact holds its start)
    // is held from where the source foot first lands inside it. Brought to a stop earlier, in
    // the ease-in, a foot swinging at up to 2.5 m/s popped the knee (the walker's right foot
    // written from 0.53 s against its landing at 0.6 s: 1.59x the source's); and a foot landed
    // earlier along the source's path falls short of the ground ahead of the hip (1.37x).
    const float length = forward(c.start, c.end, period, looping && c.end < c.start);
    float delay = -1.0f;
    for (const DetectedContact& d : *found) {
      if (d.foot != g.foot) continue;
      const PlannedContact source{.start = times[idx(d.first)], .end = times[idx(d.last)]};
      if (inside(source, c.start)) {
        delay = -1.0f;
        break;
      }
      const float after = forward(c.start, source.start, period, looping);
      if (after > 0.0f && after < length && (delay < 0.0f || after < delay)) delay = after;
    }
    if (delay > 0.0f) {
      c.start += delay;
      if (looping && period > 0.0f && c.start > times.back()) c.start -= period;
    }
    plan.contacts[idx(g.foot)].push_back(c);
  }
  for (std::size_t k = 0; k < feet.size(); ++k) {
    auto& list = plan.contacts[k];
    std::sort(list.begin(), list.end(),
              [](const PlannedContact& a, const PlannedContact& b) { return a.start < b.start; });
    for (std::size_t i = 0; i < list.size(); ++i) {
      PlannedContact& c = list[i];
      // The source's contact point in the ground frame at time t of this contact (unwrapped).
      const auto ground_point = [&](float t_unwrapped) {
        float t = t_unwrapped;
        bool wrapped = false;
        if (looping && period > 0.0f && t > times.back()) {
          t -= period;
          wrapped = true;
        }
        Vec3 p = point_at(k, t);
        // One loop on, a travelling loop stands its travel further.
        if (wrapped && plan.loop_travel != Vec3::Zero()) p += plan.loop_travel;
        return Vec3(p - plan.velocity * (t_unwrapped - plan.start_time));
      };
      const float length = forward(c.start, c.end, period, looping && c.end < c.start);
      if (settings.plant_at == PlantAt::start || length <= 0.0f) {
        c.ground_position = ground_point(c.start);
      } else {
        // The mean over the contact, sampled at the analysis rate.
        const int steps = std::max(1, static_cast<int>(std::ceil(length * std::max(rate, 30.0f))));
        Vec3 sum = Vec3::Zero();
        for (int s = 0; s <= steps; ++s)
          sum += ground_point(c.start + length * static_cast<float>(s) / static_cast<float>(steps));
        c.ground_position = sum / static_cast<float>(steps + 1);
      }
      c.arrival_offset = c.ground_position - ground_point(c.start);
      c.departure_offset = c.ground_position - ground_point(c.start + length);
      // Ease windows: the blend time, at most half the gap to the neighbouring contacts.
      const bool has_prev = looping ? list.size() > 1 : i > 0;
      const bool has_next = looping ? list.size() > 1 : i + 1 < list.size();
      float gap_before = 1e9f;
      float gap_after = 1e9f;
      if (has_prev) {
        const PlannedContact& p = list[(i + list.size() - 1) % list.size()];
        gap_before = forward(p.end, c.start, period, looping);
      } else if (looping) {
        // The only contact of a loop: the gap is the rest of the cycle.
        gap_before = period - length;
      }
      if (has_next) {
        const PlannedContact& q = list[(i + 1) % list.size()];
        gap_after = forward(c.end, q.start, period, looping);
      } else if (looping) {
        gap_after = period - length;
      }
      c.ease_in = std::max(0.0f, std::min(settings.blend_time, 0.5f * gap_before));
      c.ease_out = std::max(0.0f, std::min(settings.blend_time, 0.5f * gap_after));
    }
  }
  return plan;
}

void keep_departures_toward_hips(FootPlan& plan, const Skeleton& skeleton, const Clip& clip,
                                 std::span<const int> feet, std::span<const int> hips) {
  std::vector<Transform> local(idx(skeleton.joint_count()));
  std::vector<Mat4> model(idx(skeleton.joint_count()));
  SamplingCache cache;
  for (std::size_t k = 0; k < feet.size() && k < hips.size() && k < plan.contacts.size(); ++k)
    for (PlannedContact& c : plan.contacts[k]) {
      sample(clip, skeleton, std::clamp(c.end, plan.start_time, plan.start_time + plan.period),
             cache, local);
      local_to_model(skeleton, local, model);
      Vec3 toward =
          Vec3(model[idx(hips[k])].col(3).head<3>()) - Vec3(model[idx(feet[k])].col(3).head<3>());
      toward.y() = 0.0f;
      if (!(toward.norm() > 1e-6f)) continue;
      toward.normalize();
      const float along = c.departure_offset.dot(toward);
      if (along < 0.0f) c.departure_offset -= toward * along;
    }
}

FootAtTime foot_at(const FootPlan& plan, int foot, float t) noexcept {
  FootAtTime out;
  const auto& list = plan.contacts[idx(foot)];
  if (list.empty()) return out;
  const bool looping = plan.looping && plan.period > 0.0f;
  const float period = plan.period;
  const float end_time = plan.start_time + period;
  if (looping && (t < plan.start_time || t > end_time)) {
    t = plan.start_time + std::fmod(t - plan.start_time, period);
    if (t < plan.start_time) t += period;
  }
  const int count = static_cast<int>(list.size());
  // The contact whose eased span [start - ease_in, end + ease_out] holds t; spans never overlap.
  float best = 0.0f;
  for (int i = 0; i < count; ++i) {
    const PlannedContact& c = list[idx(i)];
    const float from = c.start - c.ease_in;
    const float span = forward(c.start, c.end, period, looping) + c.ease_in + c.ease_out;
    float d = forward(from, t, period, looping);
    if (!looping) d = t - from;
    if (d < 0.0f || d > span) continue;
    float w = 1.0f;
    if (d < c.ease_in)
      w = smoothstep01(d / c.ease_in);
    else if (d > span - c.ease_out)
      w = smoothstep01((span - d) / c.ease_out);
    if (inside(c, t)) w = 1.0f;
    if (w > best || out.contact < 0) {
      best = w;
      out.contact = i;
      out.weight = w;
      out.planted = inside(c, t);
      out.contact_time = from + d;  // continuous through the seam
    }
  }
  if (looping && out.contact >= 0)
    out.contact_cycle = static_cast<int>(std::lround((out.contact_time - t) / period));
  if (out.contact >= 0 && out.weight <= 0.0f && !out.planted) out.contact = -1;

  // Neighbours for the swing: the last contact ending before t and the first starting after it.
  float since = 1e30f;
  float until = 1e30f;
  for (int i = 0; i < count; ++i) {
    const PlannedContact& c = list[idx(i)];
    if (inside(c, t)) {
      out.previous = out.next = i;
      since = until = 0.0f;
      break;
    }
    const float a = looping ? forward(c.end, t, period, true) : t - c.end;
    const float b = looping ? forward(t, c.start, period, true) : c.start - t;
    if (a >= 0.0f && a < since) {
      since = a;
      out.previous = i;
    }
    if (b >= 0.0f && b < until) {
      until = b;
      out.next = i;
    }
  }
  if (looping && since > 0.0f) {
    // A neighbour reached across the seam lies in the loop before or after this one.
    const PlannedContact& p = list[idx(out.previous)];
    const PlannedContact& q = list[idx(out.next)];
    out.previous_cycle = (p.end >= p.start ? p.end : p.end + period) > t + 1e-6f ? -1 : 0;
    out.next_cycle = q.start < t - 1e-6f ? 1 : 0;
  }
  if (!looping) {
    if (out.previous < 0) since = std::max(0.0f, t - plan.start_time);
    if (out.next < 0) until = std::max(0.0f, end_time - t);
  }
  out.swing = since + until > 0.0f ? smoothstep01(since / (since + until)) : 0.0f;
  return out;
}

Vec3 swing_from(const FootPlan& plan, int foot, const FootAtTime& at) {
  if (at.previous < 0) return plan.first_position[idx(foot)];
  Vec3 p = plan.contacts[idx(foot)][idx(at.previous)].ground_position -
           plan.velocity * (plan.period * static_cast<float>(at.previous_cycle));
  if (at.previous_cycle != 0 && plan.loop_travel != Vec3::Zero())
    p += plan.loop_travel * static_cast<float>(at.previous_cycle);
  return p;
}

Vec3 swing_to(const FootPlan& plan, int foot, const FootAtTime& at) {
  if (at.next < 0) return plan.last_position[idx(foot)];
  Vec3 p = plan.contacts[idx(foot)][idx(at.next)].ground_position -
           plan.velocity * (plan.period * static_cast<float>(at.next_cycle));
  if (at.next_cycle != 0 && plan.loop_travel != Vec3::Zero())
    p += plan.loop_travel * static_cast<float>(at.next_cycle);
  return p;
}

float rise_from(const FootPlan& plan, int foot, const FootAtTime& at) {
  return at.previous < 0 ? 0.0f : plan.contacts[idx(foot)][idx(at.previous)].rise;
}

float rise_to(const FootPlan& plan, int foot, const FootAtTime& at) {
  return at.next < 0 ? 0.0f : plan.contacts[idx(foot)][idx(at.next)].rise;
}

Vec3 swing_offset(const FootPlan& plan, int foot, const FootAtTime& at) {
  const auto& list = plan.contacts[idx(foot)];
  const Vec3 from = at.previous < 0 ? Vec3(Vec3::Zero()) : list[idx(at.previous)].departure_offset;
  const Vec3 to = at.next < 0 ? Vec3(Vec3::Zero()) : list[idx(at.next)].arrival_offset;
  return from + (to - from) * at.swing;
}

void plan_terrain_rise(FootPlan& plan, const Skeleton& skeleton, const Clip& clip,
                       std::span<const FootBones> feet, const Ground& ground,
                       const TerrainRiseSettings& settings) {
  const std::size_t joints = idx(skeleton.joint_count());
  std::vector<Transform> local(joints);
  std::vector<Mat4> model(joints);
  SamplingCache cache;
  const float rate = 2.0f * std::max(key_rate(clip), 30.0f);
  const float period = plan.period;
  const Vec3 up = Vec3::UnitY();
  const float aligns[2] = {settings.align_min, settings.align_max};
  // The contact's frames: the contact point, the ankle and the toe (the ankle where none).
  struct Sampled {
    Vec3 point, ankle, toe;
    bool planted;  // inside the contact, not in its ease windows
    float weight;  // the plant weight there
    float offset;  // seconds before the contact's start (< 0) or after its end (> 0)
  };
  std::vector<Sampled> sampled;
  for (std::size_t k = 0; k < feet.size() && k < plan.contacts.size(); ++k) {
    const FootBones& foot = feet[k];
    for (PlannedContact& c : plan.contacts[k]) {
      c.rise = 0.0f;
      const float length = forward(c.start, c.end, period, plan.looping && c.end < c.start);
      const int steps = std::max(1, static_cast<int>(std::ceil(length * rate)));
      // The ease windows too, for the tread shift: a sole moved to just short of an edge must
      // not reach over it as the foot eases out (the last guard would lift it there, a pop).
      const int before = static_cast<int>(std::ceil(c.ease_in * rate));
      const int after = static_cast<int>(std::ceil(c.ease_out * rate));
      sampled.clear();
      for (int i = -before; i <= steps + after; ++i) {
        float t = c.start + length * static_cast<float>(i) / static_cast<float>(steps);
        if (i < 0) t = c.start - c.ease_in * static_cast<float>(-i) / static_cast<float>(before);
        if (i > steps)
          t = c.start + length +
              c.ease_out * static_cast<float>(i - steps) / static_cast<float>(after);
        int loops = 0;  // the loop t was in, from the contact's start
        if (plan.looping && period > 0.0f) {
          if (t > plan.start_time + period) {
            t -= period;
            loops = 1;
          }
          if (t < plan.start_time) {
            t += period;
            loops = -1;
          }
        }
        t = std::clamp(t, plan.start_time, plan.start_time + period);
        sample(clip, skeleton, t, cache, local);
        local_to_model(skeleton, local, model);
        // A travelling loop's next loop stands its travel further: the contact's frames are
        // unwrapped with it.
        const Vec3 shift = loops != 0 && plan.loop_travel != Vec3::Zero()
                               ? Vec3(plan.loop_travel * static_cast<float>(loops))
                               : Vec3(Vec3::Zero());
        const Vec3 ankle = Vec3(model[idx(foot.ankle)].col(3).head<3>()) + shift;
        sampled.push_back(
            {Vec3(model[idx(foot.contact)].col(3).head<3>()) + shift, ankle,
             foot.toe >= 0 ? Vec3(Vec3(model[idx(foot.toe)].col(3).head<3>()) + shift) : ankle,
             i >= 0 && i <= steps,
             i < 0 ? smoothstep01(1.0f + static_cast<float>(i) / static_cast<float>(before))
             : i > steps
                 ? smoothstep01(1.0f - static_cast<float>(i - steps) / static_cast<float>(after))
                 : 1.0f,
             i < 0       ? -c.ease_in * static_cast<float>(-i) / static_cast<float>(before)
             : i > steps ? c.ease_out * static_cast<float>(i - steps) / static_cast<float>(after)
                         : 0.0f});
      }
      // In an ease window the foot is pulled from the planted position toward the source's, which
      // a sliding source has carried on: by (1 - weight) times the source's travel in the ground
      // frame from the contact's nearer end.
      const Vec3 start_point = sampled[idx(before)].point;
      const Vec3 end_point = sampled[idx(before + steps)].point;
      const auto eased_off = [&](const Sampled& f) {
        if (f.planted) return Vec3(Vec3::Zero());
        const Vec3 from = f.offset < 0.0f ? start_point : end_point;
        Vec3 d = f.point - from - plan.velocity * f.offset;
        d.y() = 0.0f;
        return Vec3(d * (1.0f - f.weight));
      };
      // The least rise with the foot planted over g: where FootPlant puts the contact point, over
      // g at the source's height above its flat ground (or the planted one's), on the terrain
      // there, the ankle and the toe turned to the slope as the leg will turn them.
      const auto rise_over = [&](const Vec3& g, bool with_ease) {
        const float ground_here = ground.height_at(g.x(), g.z());
        Quat slope = Quat::FromTwoVectors(up, ground.normal_at(g.x(), g.z()));
        if (!slope.coeffs().allFinite()) slope = Quat::Identity();
        slope.normalize();
        float rise = 0.0f;
        for (const Sampled& f : sampled) {
          if (!f.planted && !with_ease) continue;
          const float above = (settings.hold_height ? g.y() : f.point.y()) - settings.source_ground;
          const Vec3 planted = Vec3(g.x(), ground_here + above, g.z()) + eased_off(f);
          const Vec3 moved_ankle = planted + (f.ankle - f.point);
          for (const float align : aligns) {
            const Quat tilt = Quat::Identity().slerp(std::clamp(align, 0.0f, 1.0f), slope);
            for (const Vec3& bone : {f.ankle, f.toe}) {
              const Vec3 p = moved_ankle + tilt * (bone - f.ankle);
              const float below = ground.height_at(p.x(), p.z()) - p.y();
              if (std::isfinite(below)) rise = std::max(rise, below);
            }
          }
        }
        return rise;
      };
      c.rise = rise_over(c.ground_position, false);
      // A sole over two treads: moved along the foot by at most max_tread_shift, the whole sole
      // may rest on one tread at the source's height above it, as an animator would place it,
      // instead of the foot standing on the higher tread's edge. The least move that needs no
      // rise wins, in 1 mm steps.
      const Vec3 along = sampled[idx(before)].toe - sampled[idx(before)].ankle;
      const Vec3 forward_dir = Vec3(along.x(), 0.0f, along.z());
      if (c.rise > settings.rise_tolerance && settings.max_tread_shift > 0.0f &&
          forward_dir.norm() > 1e-6f) {
        const Vec3 dir = forward_dir.normalized();
        const float unit = 1e-3f;  // one millimetre
        const int count = static_cast<int>(std::floor(settings.max_tread_shift / unit));
        for (int i = 1; i <= count; ++i) {
          bool found = false;
          for (const float sign : {-1.0f, 1.0f}) {
            const Vec3 g = c.ground_position + dir * (sign * unit * static_cast<float>(i));
            if (rise_over(g, true) <= settings.rise_tolerance) {
              c.ground_position = g;
              c.rise = rise_over(g, false);
              c.tread_shift = sign * unit * static_cast<float>(i);
              found = true;
              break;
            }
          }
          if (found) break;
        }
      }
    }
  }
}

std::vector<PinDesc> plan_params() {
  return {
      {.name = "clip",
       .type = PinType::string,
       .default_value = std::string(),
       .doc = "the clip whose contacts are planned (a name or an index); default: the clip baked"},
      {.name = "max_height",
       .type = PinType::float_,
       .default_value = 0.04f,
       .min = 1e-4f,
       .max = 10.0f,
       .units = model_length_units,
       .doc = "a foot is planted when its contact point is at most this above its lowest height "
              "in the clip..."},
      {.name = "max_speed",
       .type = PinType::float_,
       .default_value = 0.35f,
       .min = 1e-4f,
       .max = 100.0f,
       .units = model_speed_units,
       .doc = "...and moves at most this fast horizontally in the ground frame"},
      {.name = "hysteresis",
       .type = PinType::float_,
       .default_value = 0.5f,
       .min = 0.0f,
       .max = 10.0f,
       .units = "1",
       .doc = "a contact ends only beyond (1 + hysteresis) x the thresholds"},
      {.name = "min_duration",
       .type = PinType::float_,
       .default_value = 0.1f,
       .min = 0.0f,
       .max = 100.0f,
       .units = "s",
       .doc = "shorter contacts are ignored"},
      {.name = "max_gap",
       .type = PinType::float_,
       .default_value = 0.05f,
       .min = 0.0f,
       .max = 100.0f,
       .units = "s",
       .doc = "a shorter lift between two contacts of a foot is closed"},
      {.name = "blend_time",
       .type = PinType::float_,
       .default_value = 0.15f,
       .min = 0.0f,
       .max = 10.0f,
       .units = "s",
       .doc = "easing from the source into a plant before it starts and back after it ends"},
      {.name = "plant_at",
       .type = PinType::enum_,
       .default_value = std::string("start"),
       .doc = "where the foot is held: where the contact starts, or the contact's mean position",
       .enum_values = {"start", "mean"}},
      {.name = "ground_motion",
       .type = PinType::enum_,
       .default_value = std::string("auto"),
       .doc = "the ground frame's velocity: estimated from the stance feet (auto: zero for "
              "root-motion clips, the walking speed for in-place clips), none, or ground_velocity",
       .enum_values = {"auto", "none", "given"}},
      {.name = "ground_velocity",
       .type = PinType::vec3,
       .default_value = Vec3(Vec3::Zero()),
       .units = model_speed_units,
       .doc = "with ground_motion given: how the ground moves under an in-place clip, component "
              "space (the stance feet's velocity; backwards for a forward walk)"},
      {.name = "source_ground",
       .type = PinType::float_,
       .default_value = 0.0f,
       .units = model_length_units,
       .doc = "height of the flat ground the source clip walks on"},
  };
}

PinDesc given_contacts_param() {
  return {.name = "contacts",
          .type = PinType::list,
          .doc = "contacts written by hand, clip seconds: a foot listed here is not detected",
          .fields = {
              {.name = "foot",
               .type = PinType::int_,
               .min = 0.0f,
               .max = 1000.0f,
               .doc = "index into feet, from 0"},
              {.name = "start", .type = PinType::float_, .units = "s", .doc = "clip time"},
              {.name = "end",
               .type = PinType::float_,
               .units = "s",
               .doc = "clip time; before start: the contact wraps over the end of a loop"},
          }};
}

FootPlanSettings compile_plan_settings(NodeCompileContext& ctx) {
  FootPlanSettings s;
  s.detection.max_height = ctx.param<PinType::float_>("max_height");
  s.detection.max_speed = ctx.param<PinType::float_>("max_speed");
  s.detection.hysteresis = ctx.param<PinType::float_>("hysteresis");
  s.detection.min_duration = ctx.param<PinType::float_>("min_duration");
  s.detection.max_gap = ctx.param<PinType::float_>("max_gap");
  s.blend_time = ctx.param<PinType::float_>("blend_time");
  s.plant_at = static_cast<PlantAt>(ctx.param<PinType::enum_>("plant_at"));
  s.motion = static_cast<GroundMotion>(ctx.param<PinType::enum_>("ground_motion"));
  s.velocity = ctx.param<PinType::vec3>("ground_velocity");
  s.source_ground = ctx.param<PinType::float_>("source_ground");
  return s;
}

std::vector<GivenContact> compile_given_contacts(NodeCompileContext& ctx, int foot_count,
                                                 const Clip* clip) {
  std::vector<GivenContact> out;
  for (const Record& r : ctx.records("contacts")) {
    const std::string at = "contacts[" + std::to_string(r.index) + "]";
    GivenContact c{field<PinType::int_>(r, "foot"), field<PinType::float_>(r, "start"),
                   field<PinType::float_>(r, "end")};
    if (c.foot >= foot_count) {
      ctx.error(at + ".foot", "foot " + std::to_string(c.foot) + " is not one of the " +
                                  std::to_string(foot_count) + " feet (0.." +
                                  std::to_string(foot_count - 1) + ")");
      continue;
    }
    if (clip && (c.start < -1e-4f || c.start > clip->end + 1e-4f || c.end < -1e-4f ||
                 c.end > clip->end + 1e-4f)) {
      ctx.error(at, "the contact " + std::to_string(c.start) + ".." + std::to_string(c.end) +
                        " s lies outside the clip's 0.." + std::to_string(clip->end) + " s");
      continue;
    }
    out.push_back(c);
  }
  return out;
}

const Clip* compile_plan_clip(NodeCompileContext& ctx) {
  const std::string name = ctx.param<PinType::string>("clip");
  const std::span<const Clip> clips = ctx.clips();
  if (name.empty()) {
    if (ctx.main_clip() == nullptr) ctx.error("clip", "the target has no clips to plan from");
    return ctx.main_clip();
  }
  for (const Clip& c : clips)
    if (c.name == name) return &c;
  const bool digits = name.find_first_not_of("0123456789") == std::string::npos;
  if (digits && name.size() < 9 && std::stoi(name) < static_cast<int>(clips.size()))
    return &clips[idx(std::stoi(name))];
  std::string names;
  for (const Clip& c : clips) names += (names.empty() ? "\"" : ", \"") + c.name + "\"";
  ctx.error("clip", "clip \"" + name + "\" not found (the target has " +
                        (names.empty() ? std::string("no clips") : names) + ")");
  return nullptr;
}

std::vector<float> smooth_envelope(const std::vector<float>& need, int w, bool looping) {
  const int steps = static_cast<int>(need.size()) - 1;
  if (steps <= 0 || w <= 0) return need;
  const int count = looping ? steps : steps + 1;  // distinct samples: a loop's last is its first
  const auto at = [&](const std::vector<float>& values, int i) {
    if (looping) return values[static_cast<std::size_t>(((i % count) + count) % count)];
    return values[static_cast<std::size_t>(std::clamp(i, 0, count - 1))];
  };
  std::vector<float> widened(static_cast<std::size_t>(count), 0.0f);
  for (int i = 0; i < count; ++i)
    for (int j = -w; j <= w; ++j)
      widened[static_cast<std::size_t>(i)] =
          std::max(widened[static_cast<std::size_t>(i)], at(need, i + j));
  std::vector<float> kernel(static_cast<std::size_t>(2 * w + 1));
  float sum = 0.0f;
  for (int j = -w; j <= w; ++j) {
    const float x = static_cast<float>(j + w + 1) / static_cast<float>(2 * w + 2);
    kernel[static_cast<std::size_t>(j + w)] = x * x * (1.0f - x) * (1.0f - x);
    sum += kernel[static_cast<std::size_t>(j + w)];
  }
  std::vector<float> out(need.size(), 0.0f);
  for (int i = 0; i <= steps; ++i) {
    float eased = 0.0f;
    for (int j = -w; j <= w; ++j)
      eased += kernel[static_cast<std::size_t>(j + w)] / sum * at(widened, i + j);
    // Rounding must not take the curve below the need it covers.
    out[static_cast<std::size_t>(i)] = std::max(eased, need[static_cast<std::size_t>(i)]);
  }
  return out;
}

float sample_curve(std::span<const float> curve, float start, float step, bool looping,
                   float t) noexcept {
  if (curve.empty()) return 0.0f;
  if (step <= 0.0f || curve.size() < 2) return curve.front();
  const float last = static_cast<float>(curve.size() - 1);
  float u = (t - start) / step;
  if (looping) {
    u = std::fmod(u, last);
    if (u < 0.0f) u += last;
  }
  u = std::clamp(u, 0.0f, last);
  const std::size_t i = std::min(static_cast<std::size_t>(u), curve.size() - 2);
  const float f = u - static_cast<float>(i);
  return curve[i] + (curve[i + 1] - curve[i]) * f;
}

}  // namespace ikg::ik::nodes
