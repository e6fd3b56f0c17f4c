#include "ikg/runtime/motion_metrics.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "ikg/runtime/forward_kinematics.h"

namespace ikg {
namespace {

Error error(const std::string& message) { return Error{"motion metrics: " + message}; }

std::size_t idx(int i) { return static_cast<std::size_t>(i); }

// Rotation vector (axis * angle, angle in [0, pi]) of a unit quaternion, shortest arc.
Vec3 rotation_vector(Quat q) {
  if (q.w() < 0.0f) q.coeffs() = -q.coeffs();
  const Vec3 v = q.vec();
  const float s = v.norm();
  if (s < 1e-7f) return 2.0f * v;
  return v * (2.0f * std::atan2(s, q.w()) / s);
}

// Angle between two unit rotations, [0, pi].
float rotation_angle(const Quat& a, const Quat& b) {
  const float d = std::min(1.0f, std::abs(a.normalized().dot(b.normalized())));
  return 2.0f * std::acos(d);
}

bool bad_joint(const Skeleton& s, int joint) { return joint < 0 || joint >= s.joint_count(); }

}  // namespace

Result<MotionMetrics> compute_motion_metrics(const MotionMetricsInput& in) {
  if (!in.skeleton) return error("no skeleton");
  const Skeleton& skel = *in.skeleton;
  const int joints = skel.joint_count();
  const int n = static_cast<int>(in.times.size());
  if (in.frames.size() != idx(n) * idx(joints))
    return error("frames has " + std::to_string(in.frames.size()) + " transforms, expected " +
                 std::to_string(n) + " frames x " + std::to_string(joints) + " joints");
  for (int f = 1; f < n; ++f)
    if (!(in.times[idx(f)] > in.times[idx(f - 1)]))
      return error("times not strictly increasing at frame " + std::to_string(f));
  if (!in.source_frames.empty() && in.source_frames.size() != in.frames.size())
    return error("source_frames has " + std::to_string(in.source_frames.size()) +
                 " transforms, expected " + std::to_string(in.frames.size()));
  const float normal_norm = in.ground.normal.norm();
  if (!in.surface && (!(normal_norm > 0.0f) || !std::isfinite(normal_norm)))
    return error("ground normal is zero");
  // On a surface, up is +Y and heights are vertical, as Ground::height_above measures them.
  const Vec3 normal = in.surface ? Vec3::UnitY() : Vec3(in.ground.normal / normal_norm);
  for (std::size_t i = 0; i < in.feet.size(); ++i) {
    if (in.feet[i].points.empty()) return error("feet[" + std::to_string(i) + "] has no points");
    for (const BonePoint& p : in.feet[i].points)
      if (bad_joint(skel, p.joint)) return error("feet[" + std::to_string(i) + "]: bad joint");
  }
  for (std::size_t i = 0; i < in.contacts.size(); ++i) {
    const FootContact& c = in.contacts[i];
    if (c.foot < 0 || idx(c.foot) >= in.feet.size() || c.first < 0 || c.last < c.first ||
        c.last >= n)
      return error("contacts[" + std::to_string(i) + "]: bad foot or frame range");
  }
  for (std::size_t i = 0; i < in.legs.size(); ++i) {
    const MetricsLeg& l = in.legs[i];
    if (bad_joint(skel, l.hip) || bad_joint(skel, l.knee) || bad_joint(skel, l.ankle))
      return error("legs[" + std::to_string(i) + "]: bad joint");
  }
  for (std::size_t i = 0; i < in.targets.size(); ++i) {
    const MetricsTarget& t = in.targets[i];
    if (bad_joint(skel, t.point.joint)) return error("targets[" + std::to_string(i) + "]: bad joint");
    if (!t.positions.empty() && t.positions.size() != idx(n))
      return error("targets[" + std::to_string(i) + "]: positions is neither empty nor one per frame");
  }

  MotionMetrics out;

  // Model matrices of every frame, and of the rest pose.
  std::vector<Mat4> model(idx(n) * idx(joints));
  for (int f = 0; f < n; ++f)
    local_to_model(skel, in.frames.subspan(idx(f) * idx(joints), idx(joints)),
                   std::span<Mat4>(model).subspan(idx(f) * idx(joints), idx(joints)));
  std::vector<Mat4> rest_model(idx(joints));
  local_to_model(skel, skel.rest, rest_model);
  auto point_at = [&](int f, const BonePoint& p) -> Vec3 {
    const Mat4& m = model[idx(f) * idx(joints) + idx(p.joint)];
    return (m * p.offset.homogeneous()).head<3>();
  };
  auto origin = [&](int f, int joint) -> Vec3 {
    return model[idx(f) * idx(joints) + idx(joint)].block<3, 1>(0, 3);
  };
  const float t0 = n > 0 ? in.times[0] : 0.0f;
  // Ground-frame position, horizontal part only (the component along the normal is removed).
  auto ground_horizontal = [&](int f, const Vec3& p) -> Vec3 {
    const Vec3 g = p - in.ground.velocity * (in.times[idx(f)] - t0);
    return g - normal * normal.dot(g);
  };
  // Height above the ground at frame f. A surface is sampled below the ground-frame position;
  // the ground frame moves along the ground only (the velocity's Y is not a rising treadmill).
  auto height = [&](int f, const Vec3& p) {
    if (!in.surface) return normal.dot(p) - in.ground.height;
    const Vec3 g = ground_horizontal(f, p);
    return p.y() - in.surface->height_at(g.x(), g.z());
  };

  // Contacts: merge a looping contact's two parts, then skate and float.
  std::vector<int> second_part(in.contacts.size(), -1);  // contact index merged into i
  std::vector<char> absorbed(in.contacts.size(), 0);
  if (in.looping && n >= 2) {
    for (std::size_t i = 0; i < in.contacts.size(); ++i) {
      const FootContact& a = in.contacts[i];
      if (a.last != n - 1 || a.first == 0 || absorbed[i]) continue;
      for (std::size_t j = 0; j < in.contacts.size(); ++j) {
        const FootContact& b = in.contacts[j];
        if (j == i || absorbed[j] || second_part[j] >= 0 || b.foot != a.foot || b.first != 0 ||
            b.last == n - 1)
          continue;
        second_part[i] = static_cast<int>(j);
        absorbed[j] = 1;
        break;
      }
    }
  }
  auto measure = [&](const FootContact& c, ContactMetrics& m) {
    const BonePoint& p = in.feet[idx(c.foot)].points[0];
    Vec3 previous = ground_horizontal(c.first, point_at(c.first, p));
    for (int f = c.first; f <= c.last; ++f) {
      const Vec3 pos = point_at(f, p);
      m.max_float = std::max(m.max_float, height(f, pos));
      const Vec3 g = ground_horizontal(f, pos);
      if (f > c.first) m.skate += (g - previous).norm();
      previous = g;
    }
  };
  for (std::size_t i = 0; i < in.contacts.size(); ++i) {
    if (absorbed[i]) continue;
    const FootContact& c = in.contacts[i];
    ContactMetrics m;
    m.foot = c.foot;
    m.first = c.first;
    m.last = c.last;
    measure(c, m);
    if (second_part[i] >= 0) {
      const FootContact& b = in.contacts[idx(second_part[i])];
      measure(b, m);
      m.last = b.last;
    }
    out.total_skate += m.skate;
    out.max_float = std::max(out.max_float, m.max_float);
    out.contacts.push_back(m);
  }

  // Penetration: every point of every foot, every frame.
  for (int f = 0; f < n; ++f)
    for (const MetricsFoot& foot : in.feet)
      for (const BonePoint& p : foot.points) {
        const float depth = -height(f, point_at(f, p));
        if (depth > out.max_penetration) {
          out.max_penetration = depth;
          out.max_penetration_frame = f;
        }
      }

  // Target error.
  double error_sum = 0.0;
  long error_count = 0;
  for (const MetricsTarget& t : in.targets)
    for (int f = 0; f < static_cast<int>(t.positions.size()); ++f) {
      const Vec3& goal = t.positions[idx(f)];
      if (!goal.allFinite()) continue;
      const float e = (point_at(f, t.point) - goal).norm();
      out.max_target_error = std::max(out.max_target_error, e);
      error_sum += e;
      ++error_count;
    }
  if (error_count > 0) out.mean_target_error = static_cast<float>(error_sum / error_count);

  // Pops: second differences of local rotations over frame times.
  auto rotation = [&](int f, int j) -> const Quat& {
    return in.frames[idx(f) * idx(joints) + idx(j)].rotation;
  };
  auto acceleration = [&](int j, int prev, int mid_a, int mid_b, int next) {
    // Pairs (prev, mid_a) and (mid_b, next); mid_a and mid_b are the same pose.
    const float dt0 = in.times[idx(mid_a)] - in.times[idx(prev)];
    const float dt1 = in.times[idx(next)] - in.times[idx(mid_b)];
    const Vec3 w0 = rotation_vector(rotation(mid_a, j) * rotation(prev, j).conjugate()) / dt0;
    const Vec3 w1 = rotation_vector(rotation(next, j) * rotation(mid_b, j).conjugate()) / dt1;
    return (w1 - w0).norm() / (0.5f * (dt0 + dt1));
  };
  for (int j = 0; j < joints; ++j) {
    auto consider = [&](float a, int f) {
      if (a > out.peak_angular_acceleration) {
        out.peak_angular_acceleration = a;
        out.peak_acceleration_joint = j;
        out.peak_acceleration_frame = f;
      }
    };
    if (in.looping && n >= 3) consider(acceleration(j, n - 2, n - 1, 0, 1), 0);
    for (int f = 1; f + 1 < n; ++f) consider(acceleration(j, f - 1, f, f, f + 1), f);
  }

  // Deviation from the source.
  if (!in.source_frames.empty() && !in.frames.empty()) {
    double sum = 0.0;
    for (std::size_t i = 0; i < in.frames.size(); ++i) {
      const float a = rotation_angle(in.frames[i].rotation, in.source_frames[i].rotation);
      sum += a;
      out.max_rotation_deviation = std::max(out.max_rotation_deviation, a);
    }
    out.mean_rotation_deviation = static_cast<float>(sum / static_cast<double>(in.frames.size()));
  }

  // Leg over-extension.
  for (const MetricsLeg& l : in.legs) {
    auto rest_origin = [&](int j) -> Vec3 { return rest_model[idx(j)].block<3, 1>(0, 3); };
    const float reach = (rest_origin(l.knee) - rest_origin(l.hip)).norm() +
                        (rest_origin(l.ankle) - rest_origin(l.knee)).norm();
    if (!(reach > 0.0f)) continue;
    for (int f = 0; f < n; ++f) {
      const float ratio = (origin(f, l.ankle) - origin(f, l.hip)).norm() / reach;
      if (ratio > out.max_leg_extension) {
        out.max_leg_extension = ratio;
        out.max_leg_extension_frame = f;
      }
    }
  }

  // Bone-length change.
  for (int j = 0; j < joints; ++j) {
    const int parent = skel.parents[idx(j)];
    if (parent < 0) continue;
    const float rest_length =
        (rest_model[idx(j)].block<3, 1>(0, 3) - rest_model[idx(parent)].block<3, 1>(0, 3)).norm();
    if (rest_length < in.min_bone_length) continue;
    for (int f = 0; f < n; ++f) {
      const float change = std::abs((origin(f, j) - origin(f, parent)).norm() / rest_length - 1.0f);
      if (change > out.max_bone_length_change) {
        out.max_bone_length_change = change;
        out.max_bone_length_change_joint = j;
      }
    }
  }
  return out;
}

}  // namespace ikg
