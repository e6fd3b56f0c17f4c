#include "ikg/runtime/sampling.h"
#include "cpu_dispatch.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace ikg {

namespace {

// sin(x) / x by its Taylor series through x^10. On [0, pi/2] (the shortest arc) the first omitted
// term is below 4e-8, under half a float ulp of the result, which lies in [2/pi, 1]. The float
// version serves floats and f4 alike, so the per-track and packed paths agree bit for bit.
template <class T>
inline T sinc(T x) {
  const T x2 = x * x;
  return 1.0f + x2 * (-1.0f / 6 +
                      x2 * (1.0f / 120 +
                            x2 * (-1.0f / 5040 + x2 * (1.0f / 362880 + x2 * (-1.0f / 39916800)))));
}

inline double sinc(double x) {
  const double x2 = x * x;
  return 1.0 +
         x2 * (-1.0 / 6 + x2 * (1.0 / 120 +
                                x2 * (-1.0 / 5040 + x2 * (1.0 / 362880 + x2 * (-1.0 / 39916800)))));
}

struct SlerpInterval {
  float theta;  // angle between the keys as 4-vectors; negative: negate the second key
  float scale;  // theta / sin(theta)
};

SlerpInterval slerp_interval(const float* a, const float* b) {
  double dot = 0.0;
  for (int c = 0; c < 4; ++c) dot += static_cast<double>(a[c]) * b[c];
  const double sign = dot < 0.0 ? -1.0 : 1.0;
  double diff = 0.0, sum = 0.0;
  for (int c = 0; c < 4; ++c) {
    const double d = a[c] - sign * b[c];
    const double s = a[c] + sign * b[c];
    diff += d * d;
    sum += s * s;
  }
  // atan2 of the chords rather than acos(dot), which loses half its digits near 0.
  const double theta = 2.0 * std::atan2(std::sqrt(diff), std::sqrt(sum));
  return {static_cast<float>(sign * theta), static_cast<float>(1.0 / sinc(theta))};
}

// How each track is sampled; `skip` for tracks that target no joint or whose arrays disagree.
enum Kind : std::uint8_t {
  skip,
  vec3_step,
  vec3_linear,
  vec3_cubic,
  quat_step,
  quat_linear,
  quat_cubic
};

bool consistent(const Track& track, const std::vector<std::vector<float>>& timelines) {
  if (track.timeline < 0 || track.timeline >= static_cast<int>(timelines.size())) return false;
  const std::size_t keys = timelines[static_cast<std::size_t>(track.timeline)].size();
  const std::size_t width = static_cast<std::size_t>(track.width());
  const bool cubic = track.interpolation == Interpolation::cubic_spline;
  return keys > 0 && track.values.size() == keys * width * (cubic ? 3 : 1);
}

Kind kind_of(const Track& track, const std::vector<std::vector<float>>& timelines) {
  if (track.joint < 0) return skip;
  if (!consistent(track, timelines)) {
    assert(!"track values do not match its timeline");
    return skip;
  }
  const bool rotation = track.path == TrackPath::rotation;
  switch (track.interpolation) {
    case Interpolation::step:
      return rotation ? quat_step : vec3_step;
    case Interpolation::linear:
      return rotation ? quat_linear : vec3_linear;
    case Interpolation::cubic_spline:
      return rotation ? quat_cubic : vec3_cubic;
  }
  return skip;
}

constexpr std::size_t round_up4(std::size_t n) {
  return (n + 3) & ~std::size_t{3};
}

// The key interval holding t: key k at or before t and the fraction u towards key k + 1.
// u = 0 exactly at a key, and before the first or after the last key (clamping), so those return
// the key's value unchanged. The cursor is checked first, then its neighbours, and only a jump
// binary-searches; the result depends on t alone, never on the cursor's history.
inline void locate(const std::vector<float>& times, float t, int& k, float& u) {
  const int n = static_cast<int>(times.size());
  const float* tk = times.data();
  if (n < 2 || !(t > tk[0])) {  // also NaN
    k = 0;
    u = 0.0f;
    return;
  }
  if (t >= tk[n - 1]) {
    k = n - 1;
    u = 0.0f;
    return;
  }
  // Now tk[0] < t < tk[n - 1], so the interval is one of 0 .. n - 2.
  int c = std::min(k, n - 2);
  if (c < 0) c = 0;
  if (t >= tk[c]) {
    if (t >= tk[c + 1]) {
      ++c;  // c + 1 <= n - 2 because t < tk[n - 1]
      if (t >= tk[c + 1]) c = static_cast<int>(std::upper_bound(tk, tk + n, t) - tk) - 1;
    }
  } else if (c > 0 && t >= tk[c - 1]) {
    --c;
  } else {
    c = static_cast<int>(std::upper_bound(tk, tk + n, t) - tk) - 1;
  }
  k = c;
  u = (t - tk[c]) / (tk[c + 1] - tk[c]);
}

inline float wrap(float t, float end) {
  if (t >= 0.0f && t <= end) return t;  // the last key stays the last pose (root motion)
  if (!(end > 0.0f) || !std::isfinite(t)) return 0.0f;
  float w = std::fmod(t, end);
  if (w < 0.0f) w += end;
  if (w >= end) w = 0.0f;  // -tiny + end rounds to end
  return w;
}

inline void store3(float* dst, const float* src) {
  dst[0] = src[0];
  dst[1] = src[1];
  dst[2] = src[2];
}

inline void lerp3(float* dst, const float* a, const float* b, float u) {
  const float w = 1.0f - u;
  dst[0] = w * a[0] + u * b[0];
  dst[1] = w * a[1] + u * b[1];
  dst[2] = w * a[2] + u * b[2];
}

// Weights as in sample_slerp_tracks(), one track at a time.
inline void slerp4(Quat& dst, const float* a, const float* b, float u, SlerpInterval s) {
  const float w = 1.0f - u;
  const float wa = w * sinc(w * s.theta) * s.scale;
  const float wb = std::copysign(u * sinc(u * s.theta) * s.scale, s.theta);
  dst.coeffs() = Eigen::Map<const Vec4>(a) * wa + Eigen::Map<const Vec4>(b) * wb;
}

struct Hermite {
  float h00, h10, h01, h11;
};

// glTF's cubic spline: tangents scale by the key interval.
inline Hermite hermite(float u, float dt) {
  const float u2 = u * u;
  const float u3 = u2 * u;
  return {2.0f * u3 - 3.0f * u2 + 1.0f, (u3 - 2.0f * u2 + u) * dt, -2.0f * u3 + 3.0f * u2,
          (u3 - u2) * dt};
}

// Key k's value in a CUBICSPLINE array laid out as (in-tangent, value, out-tangent) per key.
template <int W>
inline void cubic(float* dst, const float* v, int k, float u, float dt) {
  const float* p0 = v + (3 * k + 1) * W;
  if (u == 0.0f) {
    for (int c = 0; c < W; ++c) dst[c] = p0[c];
    return;
  }
  const float* m0 = v + (3 * k + 2) * W;  // out-tangent of k
  const float* m1 = v + (3 * k + 3) * W;  // in-tangent of k + 1
  const float* p1 = v + (3 * k + 4) * W;
  const Hermite h = hermite(u, dt);
  for (int c = 0; c < W; ++c)
    dst[c] = h.h00 * p0[c] + h.h10 * m0[c] + h.h01 * p1[c] + h.h11 * m1[c];
}

// Four floats for the packed path. GCC/Clang vector extensions: SSE on x86-64, NEON on ARM,
// plain code elsewhere, without intrinsics.
typedef float f4 __attribute__((vector_size(16)));
typedef std::int32_t i4 __attribute__((vector_size(16)));

inline f4 load4(const float* p) {
  f4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

inline void store4(char* p, f4 v) {
  std::memcpy(p, &v, sizeof v);
}
typedef float f2 __attribute__((vector_size(8)));

// x and y as one 8-byte store, then z: no round trip through the stack.
inline void store3(char* p, f4 v) {
  const f2 xy = {v[0], v[1]};
  const float z = v[2];
  std::memcpy(p, &xy, sizeof xy);
  std::memcpy(p + sizeof xy, &z, sizeof z);
}

inline f4 copysign4(f4 magnitude, f4 sign) {
  const i4 mask = {INT32_MIN, INT32_MIN, INT32_MIN, INT32_MIN};
  return reinterpret_cast<f4>((reinterpret_cast<i4>(magnitude) & ~mask) |
                              (reinterpret_cast<i4>(sign) & mask));
}

// Byte offsets of a Transform's channels, for the packed path's stores into a pose.
struct ChannelOffsets {
  std::uint32_t translation, rotation, scale;
};

ChannelOffsets channel_offsets() {
  const Transform t;
  const auto base = reinterpret_cast<const char*>(&t);
  return {
      static_cast<std::uint32_t>(reinterpret_cast<const char*>(t.translation.data()) - base),
      static_cast<std::uint32_t>(reinterpret_cast<const char*>(t.rotation.coeffs().data()) - base),
      static_cast<std::uint32_t>(reinterpret_cast<const char*>(t.scale.data()) - base)};
}

}  // namespace

void prepare(Clip& clip) {
  clip.packed.assign(clip.timelines.size(), {});
  for (std::size_t i = 0; i < clip.tracks.size(); ++i) {
    const Track& track = clip.tracks[i];
    if (track.interpolation != Interpolation::linear || !consistent(track, clip.timelines))
      continue;
    PackedTimeline& p = clip.packed[static_cast<std::size_t>(track.timeline)];
    (track.path == TrackPath::rotation ? p.quat_tracks : p.vec3_tracks)
        .push_back(static_cast<std::uint32_t>(i));
  }
  for (std::size_t tl = 0; tl < clip.timelines.size(); ++tl) {
    PackedTimeline& p = clip.packed[tl];
    const std::size_t keys = clip.timelines[tl].size();
    const std::size_t vec3 = p.vec3_tracks.size(), quat = p.quat_tracks.size();
    const std::size_t slots = vec3 + quat;
    p.keys.assign(keys * slots * 4, 0.0f);
    p.slerp.clear();
    if (slots == 0) continue;
    for (std::size_t k = 0; k < keys; ++k) {
      float* slot = p.keys.data() + k * slots * 4;
      for (const std::uint32_t i : p.vec3_tracks) {
        std::copy_n(&clip.tracks[i].values[k * 3], 3, slot);
        slot += 4;
      }
      for (const std::uint32_t i : p.quat_tracks) {
        std::copy_n(&clip.tracks[i].values[k * 4], 4, slot);
        slot += 4;
      }
    }
    if (quat == 0 || keys < 2) continue;
    const std::size_t lanes = round_up4(quat);
    p.slerp.resize((keys - 1) * 2 * lanes);
    for (std::size_t k = 0; k + 1 < keys; ++k) {
      float* theta = &p.slerp[k * 2 * lanes];
      float* scale = theta + lanes;
      for (std::size_t r = 0; r < lanes; ++r) {
        if (r >= quat) {  // padding lanes: weights 1 and 0
          theta[r] = 0.0f;
          scale[r] = 1.0f;
          continue;
        }
        const std::vector<float>& v = clip.tracks[p.quat_tracks[r]].values;
        const SlerpInterval s = slerp_interval(&v[k * 4], &v[(k + 1) * 4]);
        theta[r] = s.theta;
        scale[r] = s.scale;
      }
    }
  }
}

void SamplingCache::reset(const Clip& c) {
  clip = &c;
  cursor.assign(c.timelines.size(), 0);
  fraction.assign(c.timelines.size(), 0.0f);
  track_count = c.tracks.size();
  packed_count = c.packed.size();
  kinds.resize(c.tracks.size());

  std::vector<int> animated;
  for (std::size_t i = 0; i < c.tracks.size(); ++i) {
    const Track& track = c.tracks[i];
    kinds[i] = kind_of(track, c.timelines);
    if (kinds[i] == skip) continue;
    const auto joint = static_cast<std::size_t>(track.joint);
    if (animated.size() <= joint) animated.resize(joint + 1, 0);
    animated[joint] |= 1 << static_cast<int>(track.path);
  }
  first_rest_joint = static_cast<int>(animated.size());
  partial_joints.clear();
  for (int j = 0; j < first_rest_joint; ++j)
    if (animated[static_cast<std::size_t>(j)] != 7)
      partial_joints.emplace_back(j, animated[static_cast<std::size_t>(j)]);

  // The packed data is used only when it matches the tracks exactly: each LINEAR track once, on
  // its own timeline, with arrays of the right size.
  const ChannelOffsets channels = channel_offsets();
  std::vector<std::uint8_t> packed(c.tracks.size(), 0);
  packed_offsets.clear();
  packed_begin.clear();
  use_packed = c.packed.size() == c.timelines.size();
  for (std::size_t tl = 0; use_packed && tl < c.packed.size(); ++tl) {
    const PackedTimeline& p = c.packed[tl];
    const std::size_t keys = c.timelines[tl].size();
    const std::size_t quat = p.quat_tracks.size();
    const std::size_t slots = p.vec3_tracks.size() + quat;
    use_packed = p.keys.size() == keys * slots * 4 &&
                 p.slerp.size() == (quat == 0 || keys < 2 ? 0 : (keys - 1) * 2 * round_up4(quat));
    packed_begin.push_back(static_cast<std::uint32_t>(packed_offsets.size()));
    for (const bool rotation : {false, true}) {
      for (const std::uint32_t i : rotation ? p.quat_tracks : p.vec3_tracks) {
        if (!use_packed) break;
        const Kind expected = rotation ? quat_linear : vec3_linear;
        use_packed = i < c.tracks.size() && kinds[i] == expected && !packed[i] &&
                     c.tracks[i].timeline == static_cast<int>(tl);
        if (!use_packed) break;
        packed[i] = 1;
        const Track& track = c.tracks[i];
        const std::uint32_t field = track.path == TrackPath::translation ? channels.translation
                                    : track.path == TrackPath::rotation  ? channels.rotation
                                                                         : channels.scale;
        packed_offsets.push_back(static_cast<std::uint32_t>(track.joint) *
                                     static_cast<std::uint32_t>(sizeof(Transform)) +
                                 field);
      }
    }
  }
  for (std::size_t i = 0; use_packed && i < c.tracks.size(); ++i)
    if (kinds[i] == vec3_linear || kinds[i] == quat_linear) use_packed = packed[i] != 0;

  track_order.clear();
  for (std::size_t i = 0; i < c.tracks.size(); ++i)
    if (kinds[i] != skip && !(use_packed && packed[i]))
      track_order.push_back(static_cast<std::uint32_t>(i));
  if (!use_packed) {
    packed_offsets.clear();
    packed_begin.clear();
  }
}

namespace {

// One timeline's LINEAR tracks from the packed keys: a lerp per vec3 slot and, four rotations at
// a time, the slerp weights sin((1-u)θ)/sin θ = (1-u) · sinc((1-u)θ) · θ/sin θ and likewise for u,
// without division, and exactly the lerp weights when two keys coincide (θ = 0). As in forward
// kinematics, an AVX2 clone without FMA: fewer register copies, the same results.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
IKG_AVX2_CLONES
#endif
void sample_packed(const PackedTimeline& p, int k, float u, const std::uint32_t* offsets,
                   char* out) {
  const std::size_t vec3 = p.vec3_tracks.size(), quat = p.quat_tracks.size();
  const std::size_t slots = vec3 + quat;
  const float* a = p.keys.data() + static_cast<std::size_t>(k) * slots * 4;
  if (u == 0.0f) {  // at a key, or clamped: the key itself
    for (std::size_t s = 0; s < vec3; ++s) store3(out + offsets[s], load4(a + 4 * s));
    for (std::size_t s = vec3; s < slots; ++s) store4(out + offsets[s], load4(a + 4 * s));
    return;
  }
  const float* b = a + slots * 4;
  const float w = 1.0f - u;
  for (std::size_t s = 0; s < vec3; ++s)
    store3(out + offsets[s], w * load4(a + 4 * s) + u * load4(b + 4 * s));

  const std::size_t lanes = round_up4(quat);
  const float* theta = p.slerp.data() + static_cast<std::size_t>(k) * 2 * lanes;
  const float* scale = theta + lanes;
  a += 4 * vec3;
  b += 4 * vec3;
  offsets += vec3;
  for (std::size_t g = 0; g < quat; g += 4) {
    const f4 th = load4(theta + g);
    const f4 sc = load4(scale + g);
    const f4 wa = w * sinc(w * th) * sc;
    const f4 wb = copysign4(u * sinc(u * th) * sc, th);
    const std::size_t n = std::min<std::size_t>(4, quat - g);
    for (std::size_t l = 0; l < n; ++l) {
      const std::size_t s = g + l;
      store4(out + offsets[s], wa[l] * load4(a + 4 * s) + wb[l] * load4(b + 4 * s));
    }
  }
}

// One track from its own values: STEP, CUBICSPLINE, and LINEAR when the clip is not prepared.
void sample_track(const Clip& clip, const Track& track, Kind kind, int k, float u, Transform& out) {
  const float* v = track.values.data();
  float* vec3 = track.path == TrackPath::scale ? out.scale.data() : out.translation.data();
  switch (kind) {
    case vec3_step:
      store3(vec3, v + 3 * k);
      break;
    case vec3_linear:
      if (u == 0.0f)
        store3(vec3, v + 3 * k);
      else
        lerp3(vec3, v + 3 * k, v + 3 * k + 3, u);
      break;
    case quat_step:
      out.rotation.coeffs() = Eigen::Map<const Vec4>(v + 4 * k);
      break;
    case quat_linear:
      if (u == 0.0f)
        out.rotation.coeffs() = Eigen::Map<const Vec4>(v + 4 * k);
      else
        slerp4(out.rotation, v + 4 * k, v + 4 * k + 4, u, slerp_interval(v + 4 * k, v + 4 * k + 4));
      break;
    case vec3_cubic:
    case quat_cubic: {
      const std::vector<float>& times = clip.timelines[static_cast<std::size_t>(track.timeline)];
      const float dt = u == 0.0f ? 0.0f : times[k + 1] - times[k];
      if (kind == vec3_cubic) {
        cubic<3>(vec3, v, k, u, dt);
      } else {
        cubic<4>(out.rotation.coeffs().data(), v, k, u, dt);
        // The spline leaves the unit sphere between keys, and cubic keys are not normalised.
        const float norm = out.rotation.norm();
        if (norm > 0.0f)
          out.rotation.coeffs() /= norm;
        else
          out.rotation = Quat::Identity();
      }
      break;
    }
    case skip:
      break;
  }
}

}  // namespace

namespace {

// The packed data still has the shape reset() saw (a clip prepared again, or cleared, since): the
// packed path reads it without bounds checks.
bool packed_unchanged(const Clip& clip, const SamplingCache& cache) {
  if (clip.packed.size() != clip.timelines.size()) return false;
  for (std::size_t i = 0; i < clip.packed.size(); ++i) {
    const PackedTimeline& p = clip.packed[i];
    const std::size_t quat = p.quat_tracks.size(), slots = p.vec3_tracks.size() + quat;
    const std::size_t keys = clip.timelines[i].size();
    const std::size_t end =
        i + 1 < cache.packed_begin.size() ? cache.packed_begin[i + 1] : cache.packed_offsets.size();
    if (end - cache.packed_begin[i] != slots || p.keys.size() != keys * slots * 4 ||
        p.slerp.size() != (quat == 0 || keys < 2 ? 0 : (keys - 1) * 2 * round_up4(quat)))
      return false;
  }
  return true;
}

}  // namespace

void sample(const Clip& clip, const Skeleton& skeleton, float t, SamplingCache& cache,
            std::span<Transform> output, SampleOptions options) {
  assert(output.size() == skeleton.rest.size());
  if (cache.clip != &clip || cache.cursor.size() != clip.timelines.size() ||
      cache.track_count != clip.tracks.size() || cache.packed_count != clip.packed.size() ||
      (cache.use_packed && !packed_unchanged(clip, cache)))
    cache.reset(clip);
  if (options.loop) t = wrap(t, clip.end);

  for (std::size_t i = 0; i < clip.timelines.size(); ++i)
    locate(clip.timelines[i], t, cache.cursor[i], cache.fraction[i]);

  const std::size_t joints = std::min(output.size(), skeleton.rest.size());
  for (const auto& [joint, mask] : cache.partial_joints) {
    if (static_cast<std::size_t>(joint) >= joints) break;
    const Transform& rest = skeleton.rest[static_cast<std::size_t>(joint)];
    Transform& out = output[static_cast<std::size_t>(joint)];
    if (!(mask & 1)) out.translation = rest.translation;
    if (!(mask & 2)) out.rotation = rest.rotation;
    if (!(mask & 4)) out.scale = rest.scale;
  }
  for (auto j = static_cast<std::size_t>(cache.first_rest_joint); j < joints; ++j)
    output[j] = skeleton.rest[j];

  // The packed path writes without bounds checks: only when every joint it targets exists.
  if (cache.use_packed && static_cast<std::size_t>(cache.first_rest_joint) <= joints) {
    char* out = reinterpret_cast<char*>(output.data());
    for (std::size_t i = 0; i < clip.timelines.size(); ++i)
      sample_packed(clip.packed[i], cache.cursor[i], cache.fraction[i],
                    cache.packed_offsets.data() + cache.packed_begin[i], out);
    for (const std::uint32_t i : cache.track_order) {
      const Track& track = clip.tracks[i];
      const auto tl = static_cast<std::size_t>(track.timeline);
      sample_track(clip, track, static_cast<Kind>(cache.kinds[i]), cache.cursor[tl],
                   cache.fraction[tl], output[static_cast<std::size_t>(track.joint)]);
    }
    return;
  }
  for (std::size_t i = 0; i < clip.tracks.size(); ++i) {
    const Track& track = clip.tracks[i];
    const auto kind = static_cast<Kind>(cache.kinds[i]);
    if (kind == skip || static_cast<std::size_t>(track.joint) >= joints) continue;
    const auto tl = static_cast<std::size_t>(track.timeline);
    sample_track(clip, track, kind, cache.cursor[tl], cache.fraction[tl],
                 output[static_cast<std::size_t>(track.joint)]);
  }
}

}  // namespace ikg
