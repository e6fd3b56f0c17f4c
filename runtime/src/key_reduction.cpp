#include "ikg/runtime/key_reduction.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>

#include "ikg/runtime/forward_kinematics.h"

namespace ikg {
namespace {

constexpr int kPaths = 3;  // TrackPath: translation, rotation, scale
// The estimate pass aims at this fraction of each tolerance: the channels along a chain share the
// budget, and the exact check adds keys wherever the estimate was too generous.
constexpr float kEstimateShare = 0.5f;
// Float resolution of model-space positions, relative to the model's extent.
constexpr float kResolution = 1e-6f;
constexpr float kNone = -std::numeric_limits<float>::infinity();

std::size_t idx(int i) {
  return static_cast<std::size_t>(i);
}

Error error(const std::string& message) {
  return Error{"key reduction: " + message};
}

// A point fixed to a joint: its origin, or an end joint's axis point.
struct Point {
  int joint = 0;
  Vec3 offset = Vec3::Zero();
};

Vec3 position(const Mat4& m, const Vec3& offset) {
  return m.block<3, 3>(0, 0) * offset + m.block<3, 1>(0, 3);
}

Vec3 apply(const Transform& t, const Vec3& p) {
  return t.translation + t.rotation * t.scale.cwiseProduct(p);
}

// As sampling.cpp blends LINEAR keys, so that re-sampled translations and scales are the same bits.
Vec3 lerp(const Vec3& a, const Vec3& b, float u) {
  const float w = 1.0f - u;
  return {w * a.x() + u * b.x(), w * a.y() + u * b.y(), w * a.z() + u * b.z()};
}

// The rotation's chord: 2 sin(angle / 2), the displacement of a point at unit distance.
float chord(const Quat& a, const Quat& b) {
  const double d = std::min(1.0, std::abs(static_cast<double>(a.dot(b))));
  return static_cast<float>(2.0 * std::sqrt(std::max(0.0, 1.0 - d * d)));
}

float max_column_norm(const Mat4& m) {
  return std::max(
      {m.col(0).head<3>().norm(), m.col(1).head<3>().norm(), m.col(2).head<3>().norm()});
}

class Reducer {
 public:
  Reducer(const KeyReductionInput& in)
      : skel_(*in.skeleton),
        times_(in.times),
        joints_(in.skeleton->joint_count()),
        frames_(static_cast<int>(in.times.size())) {
    orig_.assign(in.frames.begin(), in.frames.end());
    for (Transform& t : orig_) t.rotation.normalize();
    orig_model_.resize(orig_.size());
    for (int f = 0; f < frames_; ++f) local_to_model(skel_, frame(orig_, f), frame(orig_model_, f));

    float extent = 0.0f;
    for (const Mat4& m : orig_model_) extent = std::max(extent, m.block<3, 1>(0, 3).norm());
    const float resolution = kResolution * extent;
    joint_tol_ = std::max(in.joint_tolerance - resolution, resolution);
    contact_tol_ = std::max(in.contact_tolerance - resolution, resolution);

    std::vector<int> children(idx(joints_), 0);
    for (int j = 0; j < joints_; ++j)
      if (skel_.parents[idx(j)] >= 0) ++children[idx(skel_.parents[idx(j)])];
    std::vector<Mat4> rest_model(idx(joints_));
    local_to_model(skel_, skel_.rest, rest_model);
    for (int j = 0; j < joints_; ++j) {
      points_.push_back({j, Vec3::Zero()});
      const int p = skel_.parents[idx(j)];
      if (children[idx(j)] > 0 || p < 0) continue;
      const float length =
          (rest_model[idx(j)].block<3, 1>(0, 3) - rest_model[idx(p)].block<3, 1>(0, 3)).norm();
      const float scale = max_column_norm(rest_model[idx(j)]);
      if (!(length > 0.0f) || !(scale > 0.0f)) continue;
      for (int axis = 0; axis < 3; ++axis)
        points_.push_back({j, Vec3::Unit(axis) * (length / scale)});
    }
    orig_pos_.resize(idx(frames_) * points_.size());
    for (int f = 0; f < frames_; ++f)
      for (std::size_t p = 0; p < points_.size(); ++p)
        orig_pos_[idx(f) * points_.size() + p] =
            position(orig_model_[idx(f * joints_ + points_[p].joint)], points_[p].offset);

    active_.assign(idx(frames_ * joints_), 0);
    for (const ReductionContact& c : in.contacts) {
      for (int f = 0; f < frames_; ++f) {
        const bool inside =
            c.first <= c.last ? (f >= c.first && f <= c.last) : (f >= c.first || f <= c.last);
        if (inside) active_[idx(f * joints_ + c.joint)] = 1;
      }
      if (std::find(contact_joints_.begin(), contact_joints_.end(), c.joint) ==
          contact_joints_.end())
        contact_joints_.push_back(c.joint);
    }
    std::sort(contact_joints_.begin(), contact_joints_.end());
    key_.assign(idx(joints_ * kPaths * frames_), 0);
  }

  KeyReduction run() {
    estimate_pass();
    check_and_fix();
    prune();
    KeyReduction out;
    out.kept.resize(idx(joints_ * kPaths));
    for (int c = 0; c < joints_ * kPaths; ++c) {
      for (int f = 0; f < frames_; ++f)
        if (is_key(c, f)) out.kept[idx(c)].push_back(f);
      out.keys_after += out.kept[idx(c)].size();
    }
    out.keys_before = idx(joints_ * kPaths) * idx(frames_);
    for (int f = 0; f < frames_; ++f) {
      out.joint_error = std::max(out.joint_error, joint_error_[idx(f)]);
      out.contact_error = std::max(out.contact_error, contact_error_[idx(f)]);
    }
    return out;
  }

 private:
  template <class T>
  std::span<T> frame(std::vector<T>& v, int f) {
    return std::span<T>(v).subspan(idx(f * joints_), idx(joints_));
  }
  bool is_key(int c, int f) const { return key_[idx(c * frames_ + f)] != 0; }
  void set_key(int c, int f) { key_[idx(c * frames_ + f)] = 1; }
  const Transform& orig(int f, int j) const { return orig_[idx(f * joints_ + j)]; }

  // Channel c of `out` at frame f, re-sampled between keys a <= f <= b.
  void resample(int c, int a, int f, int b, Transform& out) const {
    const int j = c / kPaths, path = c % kPaths;
    const Transform& ta = orig(a, j);
    if (f == a || f == b) {
      const Transform& t = orig(f, j);
      if (path == 0) out.translation = t.translation;
      if (path == 1) out.rotation = t.rotation;
      if (path == 2) out.scale = t.scale;
      return;
    }
    const Transform& tb = orig(b, j);
    const float u = (times_[idx(f)] - times_[idx(a)]) / (times_[idx(b)] - times_[idx(a)]);
    if (path == 0) out.translation = lerp(ta.translation, tb.translation, u);
    if (path == 1) out.rotation = slerp_shortest(ta.rotation, tb.rotation, u);
    if (path == 2) out.scale = lerp(ta.scale, tb.scale, u);
  }

  // Pass 1: per channel, Douglas–Peucker against the estimated model-space displacement.
  void estimate_pass() {
    // Per frame and joint: the distance to its farthest point below (bounded through the parent
    // chain), to its farthest planted contact joint below (-1: none), and its parent's scale.
    reach_.assign(idx(frames_ * joints_), 0.0f);
    contact_reach_.assign(idx(frames_ * joints_), -1.0f);
    parent_scale_.assign(idx(frames_ * joints_), 1.0f);
    for (int f = 0; f < frames_; ++f) {
      const std::size_t base = idx(f * joints_);
      for (const Point& p : points_) {
        float& r = reach_[base + idx(p.joint)];
        r = std::max(r, (orig_model_[base + idx(p.joint)].block<3, 3>(0, 0) * p.offset).norm());
      }
      for (int j = joints_ - 1; j >= 0; --j) {
        const int p = skel_.parents[idx(j)];
        if (p < 0) continue;
        const float bone = (orig_model_[base + idx(j)].block<3, 1>(0, 3) -
                            orig_model_[base + idx(p)].block<3, 1>(0, 3))
                               .norm();
        reach_[base + idx(p)] = std::max(reach_[base + idx(p)], reach_[base + idx(j)] + bone);
        parent_scale_[base + idx(j)] = max_column_norm(orig_model_[base + idx(p)]);
      }
      for (int c : contact_joints_) {
        if (!active_[base + idx(c)]) continue;
        for (int a = c; a >= 0; a = skel_.parents[idx(a)]) {
          const float d = (orig_model_[base + idx(c)].block<3, 1>(0, 3) -
                           orig_model_[base + idx(a)].block<3, 1>(0, 3))
                              .norm();
          contact_reach_[base + idx(a)] = std::max(contact_reach_[base + idx(a)], d);
        }
      }
    }
    for (int c = 0; c < joints_ * kPaths; ++c) {
      set_key(c, 0);
      set_key(c, frames_ - 1);
      std::vector<std::pair<int, int>> segments{{0, frames_ - 1}};
      while (!segments.empty()) {
        const auto [a, b] = segments.back();
        segments.pop_back();
        int worst = -1;
        float worst_excess = 0.0f;
        for (int f = a + 1; f < b; ++f) {
          const float e = estimated_excess(c, a, f, b);
          if (e > worst_excess) {
            worst_excess = e;
            worst = f;
          }
        }
        if (worst < 0) continue;
        set_key(c, worst);
        segments.push_back({worst, b});
        segments.push_back({a, worst});
      }
    }
  }

  float estimated_excess(int c, int a, int f, int b) const {
    const int j = c / kPaths, path = c % kPaths;
    Transform v = orig(f, j);
    resample(c, a, f, b, v);
    const Transform& o = orig(f, j);
    const std::size_t at = idx(f * joints_ + j);
    float displacement = 0.0f;  // per unit reach, except for translation
    bool uniform = false;       // the whole subtree moves by `displacement`
    if (path == 0) {
      displacement = (v.translation - o.translation).norm() * parent_scale_[at];
      uniform = true;
    } else if (path == 1) {
      displacement = chord(v.rotation, o.rotation);
    } else {
      const Vec3 d = (v.scale - o.scale).cwiseAbs();
      const Vec3 s = o.scale.cwiseAbs().cwiseMax(1e-12f);
      displacement = d.cwiseQuotient(s).maxCoeff();
    }
    const float joint_d = uniform ? displacement : displacement * reach_[at];
    float excess = joint_d - kEstimateShare * joint_tol_;
    if (contact_reach_[at] >= 0.0f) {
      const float contact_d = uniform ? displacement : displacement * contact_reach_[at];
      excess = std::max(excess, contact_d - kEstimateShare * contact_tol_);
    }
    return excess;
  }

  // Pass 2: the exact error at every frame, and keys added where it exceeds a tolerance.
  void check_and_fix() {
    red_ = orig_;
    for (int c = 0; c < joints_ * kPaths; ++c) {
      int a = 0;
      for (int b = 1; b < frames_; ++b) {
        if (!is_key(c, b)) continue;
        for (int f = a + 1; f < b; ++f) resample(c, a, f, b, red_[idx(f * joints_ + c / kPaths)]);
        a = b;
      }
    }
    red_model_.resize(red_.size());
    excess_.assign(idx(frames_), kNone);
    worst_.assign(idx(frames_), Point{});
    joint_error_.assign(idx(frames_), 0.0f);
    contact_error_.assign(idx(frames_), 0.0f);
    for (int f = 0; f < frames_; ++f) {
      local_to_model(skel_, frame(red_, f), frame(red_model_, f));
      evaluate(f);
    }
    for (;;) {
      int f = -1;
      float most = 0.0f;
      for (int g = 0; g < frames_; ++g) {
        if (excess_[idx(g)] > most) {
          most = excess_[idx(g)];
          f = g;
        }
      }
      if (f < 0) return;
      const int c = best_channel(f, worst_[idx(f)]);
      if (c < 0) {
        excess_[idx(f)] = kNone;  // unreachable: every channel above the point is a key here
        continue;
      }
      add_key(c, f);
    }
  }

  // The frame's largest excess over its tolerance and where it is: a point (joint tolerance) or a
  // contact joint's origin (contact tolerance).
  void evaluate(int f) {
    const std::size_t base = idx(f * joints_);
    float most = kNone, joint_d = 0.0f, contact_d = 0.0f;
    Point where;
    for (std::size_t p = 0; p < points_.size(); ++p) {
      const Point& point = points_[p];
      const float d = (position(red_model_[base + idx(point.joint)], point.offset) -
                       orig_pos_[idx(f) * points_.size() + p])
                          .norm();
      joint_d = std::max(joint_d, d);
      if (d - joint_tol_ > most) {
        most = d - joint_tol_;
        where = point;
      }
    }
    for (int j : contact_joints_) {
      if (!active_[base + idx(j)]) continue;
      const float d = (red_model_[base + idx(j)].block<3, 1>(0, 3) -
                       orig_model_[base + idx(j)].block<3, 1>(0, 3))
                          .norm();
      contact_d = std::max(contact_d, d);
      if (d - contact_tol_ > most) {
        most = d - contact_tol_;
        where = {j, Vec3::Zero()};
      }
    }
    excess_[idx(f)] = most;
    worst_[idx(f)] = where;
    joint_error_[idx(f)] = joint_d;
    contact_error_[idx(f)] = contact_d;
  }

  // The channel on the point's chain that, made exact at frame f, leaves the point closest to its
  // baked position; -1 when every one is a key at f.
  int best_channel(int f, const Point& point) const {
    std::vector<int> chain;
    for (int a = point.joint; a >= 0; a = skel_.parents[idx(a)]) chain.push_back(a);
    std::reverse(chain.begin(), chain.end());
    // below[i]: the point in the frame of chain[i]'s parent side, i.e. before chain[i]'s transform.
    std::vector<Vec3> below(chain.size());
    below.back() = point.offset;
    for (std::size_t i = chain.size() - 1; i > 0; --i)
      below[i - 1] = apply(red_[idx(f * joints_ + chain[i])], below[i]);
    const Vec3 target = position(orig_model_[idx(f * joints_ + point.joint)], point.offset);
    int best = -1;
    float best_d = std::numeric_limits<float>::infinity();
    for (std::size_t i = 0; i < chain.size(); ++i) {
      const int j = chain[i];
      const int parent = skel_.parents[idx(j)];
      for (int path = 0; path < kPaths; ++path) {
        const int c = j * kPaths + path;
        if (is_key(c, f)) continue;
        Transform local = red_[idx(f * joints_ + j)];
        resample(c, f, f, f, local);
        const Vec3 in_parent = apply(local, below[i]);
        const Vec3 p =
            parent < 0 ? in_parent : position(red_model_[idx(f * joints_ + parent)], in_parent);
        const float d = (p - target).norm();
        if (d < best_d) {
          best_d = d;
          best = c;
        }
      }
    }
    return best;
  }

  void add_key(int c, int f) {
    set_key(c, f);
    update_around(c, f);
  }

  // Re-samples channel c, and updates the frames, between the keys on either side of frame f.
  void update_around(int c, int f) {
    int a = f, b = f;
    while (a > 0 && (a == f || !is_key(c, a))) --a;
    while (b < frames_ - 1 && (b == f || !is_key(c, b))) ++b;
    const int j = c / kPaths;
    for (int g = a + 1; g < b; ++g) {
      int before = g, after = g;
      while (!is_key(c, before)) --before;
      while (!is_key(c, after)) ++after;
      resample(c, before, g, after, red_[idx(g * joints_ + j)]);
      local_to_model_subtree(skel_, j, frame(red_, g), frame(red_model_, g));
      evaluate(g);
    }
  }

  // Pass 3: the fix-up adds keys one at a time, so some become redundant once later keys are in.
  // Each interior key, channel by channel, is dropped if every frame stays within tolerance.
  void prune() {
    for (int c = 0; c < joints_ * kPaths; ++c) {
      for (int f = 1; f < frames_ - 1; ++f) {
        if (!is_key(c, f)) continue;
        key_[idx(c * frames_ + f)] = 0;
        update_around(c, f);
        int a = f, b = f;
        while (!is_key(c, a)) --a;
        while (!is_key(c, b)) ++b;
        bool within = true;
        for (int g = a + 1; g < b && within; ++g) within = !(excess_[idx(g)] > 0.0f);
        if (!within) add_key(c, f);
      }
    }
  }

  const Skeleton& skel_;
  std::span<const float> times_;
  int joints_;
  int frames_;
  float joint_tol_ = 0.0f;
  float contact_tol_ = 0.0f;
  std::vector<Transform> orig_;   // frames × joints, unit rotations
  std::vector<Mat4> orig_model_;  // frames × joints
  std::vector<Point> points_;
  std::vector<Vec3> orig_pos_;        // frames × points
  std::vector<std::uint8_t> active_;  // frames × joints: a contact joint planted at that frame
  std::vector<int> contact_joints_;   // increasing
  std::vector<std::uint8_t> key_;     // channels × frames
  std::vector<float> reach_, contact_reach_, parent_scale_;  // frames × joints (pass 1)
  std::vector<Transform> red_;  // frames × joints: the reduced clip re-sampled
  std::vector<Mat4> red_model_;
  std::vector<float> excess_;  // per frame (pass 2)
  std::vector<Point> worst_;
  std::vector<float> joint_error_, contact_error_;
};

}  // namespace

Result<KeyReduction> reduce_keys(const KeyReductionInput& in) {
  if (!in.skeleton) return error("no skeleton");
  const int joints = in.skeleton->joint_count();
  const std::size_t frames = in.times.size();
  if (joints == 0) return error("the skeleton has no joints");
  if (frames == 0) return error("times: empty");
  for (std::size_t f = 0; f < frames; ++f)
    if (!std::isfinite(in.times[f]) || (f > 0 && !(in.times[f] > in.times[f - 1])))
      return error("times: not finite and strictly increasing at frame " + std::to_string(f));
  if (in.frames.size() != frames * idx(joints))
    return error("frames: " + std::to_string(in.frames.size()) + " transforms, expected " +
                 std::to_string(frames) + " frames x " + std::to_string(joints) + " joints");
  for (std::size_t i = 0; i < in.frames.size(); ++i) {
    const Transform& t = in.frames[i];
    if (!t.translation.allFinite() || !t.rotation.coeffs().allFinite() || !t.scale.allFinite() ||
        !(t.rotation.norm() > 1e-6f))
      return error("frames: non-finite transform or zero rotation at frame " +
                   std::to_string(i / idx(joints)) + ", joint " + std::to_string(i % idx(joints)));
  }
  const auto bad_tolerance = [](float t) { return !(t >= 0.0f) || !std::isfinite(t); };
  if (bad_tolerance(in.joint_tolerance))
    return error("joint_tolerance: " + std::to_string(in.joint_tolerance) +
                 " is not a finite distance >= 0");
  if (bad_tolerance(in.contact_tolerance))
    return error("contact_tolerance: " + std::to_string(in.contact_tolerance) +
                 " is not a finite distance >= 0");
  for (std::size_t i = 0; i < in.contacts.size(); ++i) {
    const ReductionContact& c = in.contacts[i];
    const int n = static_cast<int>(frames);
    if (c.joint < 0 || c.joint >= joints || c.first < 0 || c.first >= n || c.last < 0 ||
        c.last >= n)
      return error("contacts[" + std::to_string(i) + "]: joint " + std::to_string(c.joint) +
                   ", frames " + std::to_string(c.first) + ".." + std::to_string(c.last) +
                   " out of range (" + std::to_string(joints) + " joints, " +
                   std::to_string(frames) + " frames)");
  }
  return Reducer(in).run();
}

}  // namespace ikg
