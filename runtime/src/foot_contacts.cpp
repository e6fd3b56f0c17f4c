#include "ikg/runtime/foot_contacts.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>

#include "ikg/runtime/forward_kinematics.h"

namespace ikg {
namespace {

Error error(const std::string& message) {
  return Error{"foot contacts: " + message};
}

std::size_t idx(int i) {
  return static_cast<std::size_t>(i);
}

// The plane, its unit normal and the horizontal part of the ground-frame velocity.
struct Plane {
  Vec3 normal = Vec3::UnitY();
  float height = 0.0f;
  Vec3 velocity = Vec3::Zero();

  float above(const Vec3& p) const { return normal.dot(p) - height; }
  Vec3 horizontal(const Vec3& v) const { return v - normal * normal.dot(v); }
};

// Everything the detector and the speed estimate read: checked input, and the contact point of
// every foot at every frame in model space.
struct Track {
  Plane plane;
  int frames = 0;
  std::vector<std::vector<Vec3>> points;  // [foot][frame]: the foot's contact point
};

Result<Track> track(const ContactDetectionInput& in) {
  if (!in.skeleton) return error("no skeleton");
  const Skeleton& skel = *in.skeleton;
  const int joints = skel.joint_count();
  const int n = static_cast<int>(in.times.size());
  if (n < 2) return error("times has " + std::to_string(n) + " frames, at least 2 are needed");
  if (in.frames.size() != idx(n) * idx(joints))
    return error("frames has " + std::to_string(in.frames.size()) + " transforms, expected " +
                 std::to_string(n) + " frames x " + std::to_string(joints) + " joints");
  for (int f = 0; f < n; ++f)
    if (!std::isfinite(in.times[idx(f)]) || (f > 0 && !(in.times[idx(f)] > in.times[idx(f - 1)])))
      return error("times not finite and strictly increasing at frame " + std::to_string(f));
  const float norm = in.ground.normal.norm();
  if (!(norm > 0.0f) || !std::isfinite(norm)) return error("ground normal is zero or not finite");
  if (!std::isfinite(in.ground.height) || !in.ground.velocity.allFinite())
    return error("ground height or velocity not finite");
  const ContactDetectionSettings& s = in.settings;
  const auto positive = [](float v) { return std::isfinite(v) && v > 0.0f; };
  const auto non_negative = [](float v) { return std::isfinite(v) && v >= 0.0f; };
  if (!positive(s.max_height)) return error("settings.max_height must be > 0");
  if (!positive(s.max_speed)) return error("settings.max_speed must be > 0");
  if (!non_negative(s.hysteresis)) return error("settings.hysteresis must be >= 0");
  if (!non_negative(s.min_duration)) return error("settings.min_duration must be >= 0");
  if (!non_negative(s.max_gap)) return error("settings.max_gap must be >= 0");
  for (std::size_t i = 0; i < in.feet.size(); ++i) {
    if (in.feet[i].points.empty()) return error("feet[" + std::to_string(i) + "] has no points");
    for (const BonePoint& p : in.feet[i].points)
      if (p.joint < 0 || p.joint >= joints || !p.offset.allFinite())
        return error("feet[" + std::to_string(i) + "]: joint " + std::to_string(p.joint) +
                     " is not a joint of the skeleton");
  }

  Track t;
  t.frames = n;
  t.plane.normal = in.ground.normal / norm;
  t.plane.height = in.ground.height;
  t.plane.velocity = t.plane.horizontal(in.ground.velocity);
  t.points.assign(in.feet.size(), std::vector<Vec3>(idx(n)));
  std::vector<Mat4> model(idx(joints));
  for (int f = 0; f < n; ++f) {
    local_to_model(skel, in.frames.subspan(idx(f) * idx(joints), idx(joints)), model);
    for (std::size_t i = 0; i < in.feet.size(); ++i) {
      const BonePoint& p = in.feet[i].points.front();
      t.points[i][idx(f)] = (model[idx(p.joint)] * p.offset.homogeneous()).head<3>();
    }
  }
  return t;
}

// Horizontal velocity of a point track at every frame, in a frame moving at `velocity`: central
// differences; a looping clip wraps around its seam (frame n-1 repeats frame 0), otherwise the
// end frames take one-sided differences.
std::vector<Vec3> horizontal_velocity(const Plane& plane, const std::vector<Vec3>& p,
                                      std::span<const float> times, bool looping,
                                      const Vec3& velocity, const Vec3& travel) {
  const int n = static_cast<int>(p.size());
  const float period = times[idx(n - 1)] - times[0];
  std::vector<Vec3> v(idx(n));
  for (int f = 0; f < n; ++f) {
    int a = std::max(f - 1, 0);
    int b = std::min(f + 1, n - 1);
    float ta = times[idx(a)];
    float tb = times[idx(b)];
    Vec3 pa = p[idx(a)];
    Vec3 pb = p[idx(b)];
    if (looping && n > 2 && (f == 0 || f == n - 1)) {
      // Around the seam: frame n-2 one period earlier before frame 0, frame 1 after frame n-1.
      pa = p[idx(n - 2)];
      ta = times[idx(n - 2)] - period;
      pb = p[1];
      tb = times[1];
      if (f == n - 1) {
        ta += period;
        tb += period;
      }
      // A loop with root motion: the frame reached across the seam is a loop's travel away.
      if (travel != Vec3::Zero()) {
        if (f == 0)
          pa -= travel;
        else
          pb += travel;
      }
    }
    const float dt = tb - ta;
    v[idx(f)] = dt > 0.0f ? Vec3(plane.horizontal(pb - pa) / dt - velocity) : Vec3::Zero();
  }
  return v;
}

// A run of equal flags over frames first..last (cyclic when looping: last < first wraps).
struct Run {
  int first = 0;
  int last = 0;
  bool value = false;
  bool whole = false;    // every frame
  bool bounded = false;  // the frames on both sides have the other value (always when looping)
};

int prev(int f, int m) {
  return (f + m - 1) % m;
}
int next(int f, int m) {
  return (f + 1) % m;
}

std::vector<Run> runs(const std::vector<char>& flags, bool cyclic) {
  const int m = static_cast<int>(flags.size());
  std::vector<Run> out;
  int begin = 0;
  if (cyclic) {
    begin = -1;
    for (int f = 0; f < m && begin < 0; ++f)
      if (flags[idx(f)] != flags[idx(prev(f, m))]) begin = f;
    if (begin < 0) {
      out.push_back({0, m - 1, flags[0] != 0, true, false});
      return out;
    }
  }
  for (int k = 0; k < m;) {
    const int first = (begin + k) % m;
    int len = 1;
    while (k + len < m && flags[idx((begin + k + len) % m)] == flags[idx(first)]) ++len;
    Run r{first, (first + len - 1) % m, flags[idx(first)] != 0, len == m, false};
    r.bounded = cyclic ? !r.whole : (k > 0 && k + len < m);
    out.push_back(r);
    k += len;
  }
  return out;
}

void fill(std::vector<char>& flags, const Run& r, char value) {
  const int m = static_cast<int>(flags.size());
  for (int f = r.first;; f = next(f, m)) {
    flags[idx(f)] = value;
    if (f == r.last) break;
  }
}

// Seconds from frame a to frame b, going forwards; when b < a it wraps over the seam of a
// looping clip (frame n-1 = frame 0 one period later).
float elapsed(std::span<const float> times, int a, int b) {
  if (b >= a) return times[idx(b)] - times[idx(a)];
  return (times.back() - times[idx(a)]) + (times[idx(b)] - times[0]);
}

}  // namespace

Result<std::vector<DetectedContact>> detect_foot_contacts(const ContactDetectionInput& in) {
  auto tracked = track(in);
  if (!tracked) return tracked.error();
  const Track& t = *tracked;
  const ContactDetectionSettings& s = in.settings;
  const int n = t.frames;
  // A looping clip has n-1 distinct frames; the last one repeats frame 0.
  const bool looping = in.looping && n > 2;
  const int m = looping ? n - 1 : n;

  std::vector<DetectedContact> out;
  for (std::size_t foot = 0; foot < in.feet.size(); ++foot) {
    const std::vector<Vec3>& p = t.points[foot];
    const std::vector<Vec3> v =
        horizontal_velocity(t.plane, p, in.times, looping, t.plane.velocity, in.loop_travel);
    float lowest = t.plane.above(p[0]);
    for (int f = 1; f < n; ++f) lowest = std::min(lowest, t.plane.above(p[idx(f)]));
    const auto enters = [&](int f) {
      return t.plane.above(p[idx(f)]) - lowest <= s.max_height && v[idx(f)].norm() <= s.max_speed;
    };
    const float release = 1.0f + s.hysteresis;
    const auto stays = [&](int f) {
      return t.plane.above(p[idx(f)]) - lowest <= s.max_height * release &&
             v[idx(f)].norm() <= s.max_speed * release;
    };

    // The hysteresis machine over the distinct frames. A looping clip starts where the foot is
    // surely in the air, so that a contact over the seam is seen whole.
    std::vector<char> planted(idx(m), 0);
    int start = 0;
    if (looping) {
      start = -1;
      for (int f = 0; f < m && start < 0; ++f)
        if (!stays(f)) start = f;
    }
    if (start < 0) {
      out.push_back({static_cast<int>(foot), 0, n - 1});  // never leaves the ground
      continue;
    }
    bool on = false;
    for (int k = 0; k < m; ++k) {
      const int f = (start + k) % m;
      on = on ? stays(f) : enters(f);
      planted[idx(f)] = on ? 1 : 0;
    }

    // Close short gaps between two contacts, then drop short contacts.
    for (const Run& r : runs(planted, looping))
      if (!r.value && r.bounded &&
          elapsed(in.times, prev(r.first, m), next(r.last, m)) <= s.max_gap)
        fill(planted, r, 1);
    // A contact cut by the start or the end of a clip that does not loop may last longer than
    // what is seen of it: it is kept.
    for (const Run& r : runs(planted, looping))
      if (r.value && !r.whole && elapsed(in.times, r.first, r.last) + 1e-6f < s.min_duration &&
          (looping || (r.first > 0 && r.last < m - 1)))
        fill(planted, r, 0);

    for (const Run& r : runs(planted, looping)) {
      if (!r.value) continue;
      if (r.whole) {
        out.push_back({static_cast<int>(foot), 0, n - 1});
        continue;
      }
      // On a looping clip frame n-1 repeats frame 0: a contact on the last distinct frame that
      // does not wrap ends there.
      const int last = looping && r.last == m - 1 ? n - 1 : r.last;
      out.push_back({static_cast<int>(foot), r.first, last});
    }
  }
  std::stable_sort(out.begin(), out.end(), [](const DetectedContact& a, const DetectedContact& b) {
    return a.foot != b.foot ? a.foot < b.foot : a.first < b.first;
  });
  return out;
}

Result<Vec3> estimate_ground_velocity(const ContactDetectionInput& in) {
  ContactDetectionInput still = in;
  still.ground.velocity = Vec3::Zero();
  auto tracked = track(still);
  if (!tracked) return tracked.error();
  const Track& t = *tracked;
  if (t.points.empty()) return Vec3(Vec3::Zero());
  const int n = t.frames;
  const bool looping = in.looping && n > 2;

  std::vector<std::vector<Vec3>> velocity;
  std::vector<float> lowest;
  for (const auto& p : t.points) {
    velocity.push_back(
        horizontal_velocity(t.plane, p, in.times, looping, Vec3::Zero(), in.loop_travel));
    float low = t.plane.above(p[0]);
    for (const Vec3& q : p) low = std::min(low, t.plane.above(q));
    lowest.push_back(low);
  }
  // Two horizontal axes of the plane, for a component-wise median.
  const Vec3 n0 = t.plane.normal;
  const Vec3 e1 = (std::abs(n0.x()) < 0.9f ? Vec3::UnitX() : Vec3::UnitZ()).cross(n0).normalized();
  const Vec3 e2 = n0.cross(e1);
  std::vector<float> a;
  std::vector<float> b;
  const int m = looping ? n - 1 : n;
  for (int f = 0; f < m; ++f) {
    std::size_t best = 0;
    float best_height = t.plane.above(t.points[0][idx(f)]) - lowest[0];
    for (std::size_t k = 1; k < t.points.size(); ++k) {
      const float h = t.plane.above(t.points[k][idx(f)]) - lowest[k];
      if (h < best_height) {
        best_height = h;
        best = k;
      }
    }
    a.push_back(velocity[best][idx(f)].dot(e1));
    b.push_back(velocity[best][idx(f)].dot(e2));
  }
  const auto median = [](std::vector<float>& x) {
    std::sort(x.begin(), x.end());
    const std::size_t h = x.size() / 2;
    return x.size() % 2 ? x[h] : 0.5f * (x[h - 1] + x[h]);
  };
  const Vec3 stance = median(a) * e1 + median(b) * e2;
  // The feet's mean travel over the clip is the body's: a walk in place has none, a root-motion
  // walk travels at its walking speed while its stance feet stand (or slide a little).
  Vec3 travel = Vec3::Zero();
  const float duration = in.times[idx(n - 1)] - in.times[0];
  for (const auto& p : t.points) travel += t.plane.horizontal(p.back() - p.front());
  travel /= static_cast<float>(t.points.size()) * duration;
  if (travel.norm() >= 0.5f * (stance - travel).norm()) return Vec3(Vec3::Zero());
  return stance;
}

std::vector<FootContact> metrics_contacts(std::span<const DetectedContact> contacts,
                                          int frame_count) {
  std::vector<FootContact> out;
  for (const DetectedContact& c : contacts) {
    if (c.last >= c.first) {
      out.push_back({c.foot, c.first, c.last});
    } else {
      out.push_back({c.foot, c.first, frame_count - 1});
      out.push_back({c.foot, 0, c.last});
    }
  }
  return out;
}

bool frames_loop(std::span<const Transform> frames, int joint_count) {
  const std::size_t j = idx(joint_count);
  if (joint_count <= 0 || frames.size() < 2 * j || frames.size() % j != 0) return false;
  const std::span<const Transform> first = frames.first(j);
  const std::span<const Transform> last = frames.last(j);
  for (std::size_t i = 0; i < j; ++i) {
    const Transform& a = first[i];
    const Transform& b = last[i];
    const float size = std::max(a.translation.norm(), b.translation.norm());
    if (a.rotation.angularDistance(b.rotation) > 1e-4f ||
        (a.translation - b.translation).norm() > 1e-5f + 1e-5f * size ||
        (a.scale - b.scale).cwiseAbs().maxCoeff() > 1e-5f)
      return false;
  }
  return true;
}

ClipLoop clip_loop(const Skeleton& skeleton, std::span<const Transform> frames,
                   const Ground* ground) {
  const int joint_count = skeleton.joint_count();
  ClipLoop out;
  if (frames_loop(frames, joint_count)) {
    out.looping = true;
    return out;
  }
  const std::size_t joints = idx(joint_count);
  if (joint_count <= 0 || frames.size() < 2 * joints || frames.size() % joints != 0) return out;
  std::vector<Mat4> a(joints);
  std::vector<Mat4> b(joints);
  local_to_model(skeleton, frames.first(joints), a);
  local_to_model(skeleton, frames.last(joints), b);
  // The travel is the largest move: a joint that moves at all must move by it.
  Vec3 d = Vec3::Zero();
  for (std::size_t j = 0; j < joints; ++j) {
    const Vec3 step = b[j].col(3).head<3>() - a[j].col(3).head<3>();
    if (step.norm() > d.norm()) d = step;
  }
  if (d.norm() <= 1e-4f || std::abs(d.y()) > 1e-5f + 1e-5f * d.norm()) return out;
  const std::span<const Transform> first = frames.first(joints);
  const std::span<const Transform> last = frames.last(joints);
  std::vector<char> moved(joints, 0);
  for (std::size_t j = 0; j < joints; ++j) {
    const Vec3 p = a[j].col(3).head<3>();
    const Vec3 q = b[j].col(3).head<3>();
    const float tolerance = 1e-5f + 1e-5f * std::max(p.norm(), q.norm());
    const bool stays = (q - p).norm() <= tolerance;
    moved[j] = !stays;
    // A joint left behind while its parent travels has another local pose: no loop.
    const int parent = skeleton.parents[j];
    const bool parent_moved = parent >= 0 && moved[idx(parent)];
    if ((stays && parent_moved) || (!stays && (q - p - d).norm() > tolerance)) return out;
    if (Transform::from_matrix(a[j]).rotation.angularDistance(
            Transform::from_matrix(b[j]).rotation) > 1e-4f ||
        (first[j].scale - last[j].scale).cwiseAbs().maxCoeff() > 1e-5f)
      return out;
  }
  const Vec3 travel(d.x(), 0.0f, d.z());
  if (ground) {
    if (ground->kind() == Ground::Kind::heightfield) return out;
    const float rise = ground->height_at(travel.x(), travel.z()) - ground->height_at(0.0f, 0.0f);
    if (!(std::abs(rise) <= 1e-5f + 1e-5f * travel.norm())) return out;
  }
  out.looping = true;
  out.travel = travel;
  return out;
}

std::vector<GuessedLeg> guess_legs(const Skeleton& skeleton) {
  const int joints = skeleton.joint_count();
  std::vector<GuessedLeg> legs;
  if (joints == 0) return legs;
  std::vector<Mat4> model(idx(joints));
  local_to_model(skeleton, skeleton.rest, model);
  std::vector<int> children(idx(joints), 0);
  for (int j = 0; j < joints; ++j)
    if (skeleton.parents[idx(j)] >= 0) ++children[idx(skeleton.parents[idx(j)])];
  float low = model[0](1, 3);
  float high = low;
  for (const Mat4& m : model) {
    low = std::min(low, m(1, 3));
    high = std::max(high, m(1, 3));
  }
  const float limit = low + 0.15f * (high - low);
  for (int leaf = 0; leaf < joints; ++leaf) {
    if (children[idx(leaf)] != 0 || model[idx(leaf)](1, 3) > limit) continue;
    // Up from the leaf to the joint below the first branching ancestor.
    std::vector<int> chain{leaf};
    int j = skeleton.parents[idx(leaf)];
    while (j >= 0 && children[idx(j)] == 1) {
      chain.push_back(j);
      j = skeleton.parents[idx(j)];
    }
    if (j < 0 || chain.size() < 3) continue;  // no branch: the skeleton is one chain
    GuessedLeg leg;
    if (chain.size() >= 4) {
      leg.toe = chain[0];
      leg.ankle = chain[1];
      leg.knee = chain[2];
      leg.hip = chain[3];
    } else {
      leg.ankle = chain[0];
      leg.knee = chain[1];
      leg.hip = chain[2];
    }
    legs.push_back(leg);
  }
  std::sort(legs.begin(), legs.end(),
            [](const GuessedLeg& a, const GuessedLeg& b) { return a.ankle < b.ankle; });
  return legs;
}

}  // namespace ikg
