#include "ikg/ik/two_bone_ik.h"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

#include "solver_math.h"

namespace ikg::ik {

using detail::finite;

namespace {

// run() does its 3D math on 4-lane vectors whose last lane is 0: adds, scales and dot products
// are then single SSE instructions where Vec3 code is three scalar lanes each (about half the
// instructions of the solve). Quaternions are already 4 lanes (x, y, z, w). The few operations
// Eigen does not vectorise for Vector4f in this version (cross3, loading a Vec3, a lane
// broadcast) are written with SSE below: Eigen's scalar versions store lanes one by one and read
// them back as a vector, which stalls the store forwarding and made the solve twice as slow.
using V4 = Eigen::Vector4f;

#if defined(__SSE__) || defined(_M_X64)
using Lanes = __m128;  // a V4 as a register value
__m128 sse(const V4& v) {
  return _mm_load_ps(v.data());
}
V4 eigen(__m128 m) {
  V4 v;
  _mm_store_ps(v.data(), m);
  return v;
}
// (x, y, z, 0) from a Vec3 in memory: an 8-byte and a 4-byte load, no lane-by-lane assembly.
V4 v4(const Vec3& v) {
  const __m128 xy = _mm_loadl_pi(_mm_setzero_ps(), reinterpret_cast<const __m64*>(v.data()));
  return eigen(_mm_movelh_ps(xy, _mm_load_ss(v.data() + 2)));
}
V4 cross(const V4& a, const V4& b) {
  const __m128 pa = sse(a), pb = sse(b);
  const __m128 a_yzx = _mm_shuffle_ps(pa, pa, _MM_SHUFFLE(3, 0, 2, 1));
  const __m128 b_yzx = _mm_shuffle_ps(pb, pb, _MM_SHUFFLE(3, 0, 2, 1));
  const __m128 c_zxy = _mm_sub_ps(_mm_mul_ps(pa, b_yzx), _mm_mul_ps(a_yzx, pb));  // w lane: 0
  return eigen(_mm_shuffle_ps(c_zxy, c_zxy, _MM_SHUFFLE(3, 0, 2, 1)));
}
// c0 * v.x + c1 * v.y + c2 * v.z: a 3x3 matrix (columns c0..c2) times v.
V4 combine(const V4& c0, const V4& c1, const V4& c2, const V4& v) {
  const __m128 p = sse(v);
  return eigen(
      _mm_add_ps(_mm_add_ps(_mm_mul_ps(sse(c0), _mm_shuffle_ps(p, p, _MM_SHUFFLE(0, 0, 0, 0))),
                            _mm_mul_ps(sse(c1), _mm_shuffle_ps(p, p, _MM_SHUFFLE(1, 1, 1, 1)))),
                 _mm_mul_ps(sse(c2), _mm_shuffle_ps(p, p, _MM_SHUFFLE(2, 2, 2, 2)))));
}
// The 3x3 transpose of rows (r0, r1, r2) as columns, w lanes 0.
void transpose3(const V4& r0, const V4& r1, const V4& r2, V4& c0, V4& c1, V4& c2) {
  __m128 a = sse(r0), b = sse(r1), c = sse(r2), d = _mm_setzero_ps();
  _MM_TRANSPOSE4_PS(a, b, c, d);
  c0 = eigen(a);
  c1 = eigen(b);
  c2 = eigen(c);
}
// (|a|^2, |b|^2, |c|^2, |d|^2): four products, one transpose and three adds for four horizontal
// sums.
V4 squared_norms(const V4& a, const V4& b, const V4& c, const V4& d) {
  __m128 pa = sse(a), pb = sse(b), pc = sse(c), pd = sse(d);
  pa = _mm_mul_ps(pa, pa);
  pb = _mm_mul_ps(pb, pb);
  pc = _mm_mul_ps(pc, pc);
  pd = _mm_mul_ps(pd, pd);
  _MM_TRANSPOSE4_PS(pa, pb, pc, pd);
  return eigen(_mm_add_ps(_mm_add_ps(pa, pb), _mm_add_ps(pc, pd)));
}
// Correctly rounded square roots of the four lanes (Eigen's may take the rsqrt estimate).
V4 sqrt4(const V4& v) {
  return eigen(_mm_sqrt_ps(sse(v)));
}
#else
using Lanes = V4;
const V4& sse(const V4& v) {
  return v;
}
const V4& eigen(const V4& v) {
  return v;
}
V4 sqrt4(const V4& v) {
  return v.cwiseSqrt();
}
V4 squared_norms(const V4& a, const V4& b, const V4& c, const V4& d) {
  return V4(a.squaredNorm(), b.squaredNorm(), c.squaredNorm(), d.squaredNorm());
}
V4 v4(const Vec3& v) {
  return V4(v.x(), v.y(), v.z(), 0.0f);
}
V4 cross(const V4& a, const V4& b) {
  return V4(a.y() * b.z() - a.z() * b.y(), a.z() * b.x() - a.x() * b.z(),
            a.x() * b.y() - a.y() * b.x(), 0.0f);
}
V4 combine(const V4& c0, const V4& c1, const V4& c2, const V4& v) {
  return c0 * v.x() + c1 * v.y() + c2 * v.z();
}
void transpose3(const V4& r0, const V4& r1, const V4& r2, V4& c0, V4& c1, V4& c2) {
  c0 = V4(r0.x(), r1.x(), r2.x(), 0.0f);
  c1 = V4(r0.y(), r1.y(), r2.y(), 0.0f);
  c2 = V4(r0.z(), r1.z(), r2.z(), 0.0f);
}
#endif

Vec3 v3(const V4& v) {
  return v.head<3>();
}
const V4 xyz_mask(1.0f, 1.0f, 1.0f, 0.0f);
// q's vector part as a V4 (w lane cleared).
V4 vec_of(const Quat& q) {
  return q.coeffs().cwiseProduct(xyz_mask);
}
// The quaternion (axis_s, w) for a V4 axis_s (its w lane 0).
Quat make_quat(float w, const V4& axis_s) {
  Quat q;
#if defined(__SSE__) || defined(_M_X64)
  const __m128 w0 = _mm_set_ss(w);  // (w, 0, 0, 0) -> (0, 0, 0, w): Eigen would multiply by Unit(3)
  q.coeffs() = eigen(_mm_add_ps(sse(axis_s), _mm_shuffle_ps(w0, w0, _MM_SHUFFLE(0, 1, 1, 1))));
#else
  q.coeffs() = axis_s + V4::Unit(3) * w;
#endif
  return q;
}
// v turned by the unit quaternion q: Eigen's two-cross form (v + w t + q.vec x t, t = 2 q.vec x v).
V4 rotate(const Quat& q, const V4& v) {
  const V4 qv = vec_of(q);
  const V4 t = 2.0f * cross(qv, v);
  return v + q.w() * t + cross(qv, t);
}
// v turned by the inverse of q (its conjugate (w, -q.vec) in the same form, the signs folded in).
V4 rotate_inverse(const Quat& q, const V4& v) {
  const V4 qv = vec_of(q);
  const V4 t = 2.0f * cross(qv, v);
  return v - q.w() * t + cross(qv, t);
}

// The part of v perpendicular to the unit axis d, normalised; false when that part is shorter
// than min_sine * |v| (v too close to the axis to give a direction).
bool perpendicular_unit(const V4& v, const V4& d, float min_sine, V4& out) {
  const V4 p = v - d * v.dot(d);
  const float pn2 = p.squaredNorm();
  if (!(pn2 > min_sine * min_sine * v.squaredNorm()) || !(pn2 > 0.0f)) return false;
  out = p * detail::inv_sqrt(pn2);
  return true;
}

// v with its sign flipped when s is negative (or -0), by the sign bit: GCC compiles
// `v *= s < 0 ? -1 : 1` as a branch, mispredicted half the time on which side a pole lies.
V4 flip_sign(const V4& v, float s) {
#if defined(__SSE__) || defined(_M_X64)
  const __m128 sign = _mm_and_ps(_mm_set1_ps(s), _mm_set1_ps(-0.0f));
  return eigen(_mm_xor_ps(sse(v), sign));
#else
  return std::signbit(s) ? V4(-v) : v;
#endif
}

V4 any_perpendicular(const V4& v) {
  return v4(detail::any_perpendicular(v3(v)));
}

float smoothstep01(float x) {
  x = detail::clamp01(x);
  return x * x * (3.0f - 2.0f * x);
}

// Rotation about unit axis h by the angle whose cosine and sine are c / rho and s / rho (rho > 0:
// the pair need not be on the unit circle, only on one of radius rho). The half-way identity
// gives two proportional forms, q ~ (1 + cos, sin h) ~ (sin, (1 - cos) h): the first loses
// precision near half a turn, the second near no turn. Their sum with the second's sign made to
// agree, (1 + cos + |sin|, (sin + sign(sin) (1 - cos)) h), is a positive multiple of both with
// |q| >= 1 at every angle: exact everywhere, w >= 0, and no branch for the data to mispredict.
Quat turn_about_axis(const V4& h, float rho, float c, float s) {
  const float w = rho + c + std::abs(s);
  const float x = s + std::copysign(rho - c, s);
  const float r = detail::inv_sqrt(w * w + x * x);
  return make_quat(w * r, h * (x * r));
}

// a0 x b0 + a1 x b1 + a2 x b2: each cross product's closing shuffle is shared.
V4 cross_sum(const V4& a0, const V4& b0, const V4& a1, const V4& b1, const V4& a2, const V4& b2) {
#if defined(__SSE__) || defined(_M_X64)
  auto zxy = [](const V4& a, const V4& b) {  // (a x b) with its lanes in z, x, y order
    const __m128 pa = sse(a), pb = sse(b);
    return _mm_sub_ps(_mm_mul_ps(pa, _mm_shuffle_ps(pb, pb, _MM_SHUFFLE(3, 0, 2, 1))),
                      _mm_mul_ps(_mm_shuffle_ps(pa, pa, _MM_SHUFFLE(3, 0, 2, 1)), pb));
  };
  const __m128 c = _mm_add_ps(_mm_add_ps(zxy(a0, b0), zxy(a1, b1)), zxy(a2, b2));
  return eigen(_mm_shuffle_ps(c, c, _MM_SHUFFLE(3, 0, 2, 1)));
#else
  return cross(a0, b0) + cross(a1, b1) + cross(a2, b2);
#endif
}

// The rotation taking the orthonormal frame (x0, y0, z0) onto (x1, y1, z1), w >= 0. For
// R = x1 x0^T + y1 y0^T + z1 z0^T the quaternion is proportional to (1 + trace R, vee(R - R^T)),
// and both need only the frames' dots and crosses, no matrix. That form loses precision as the
// turn nears half a turn (1 + trace -> 0; 7% of random turns are past 174 degrees, where the
// error would grow past ~5 ulps): there the largest of the other three proportional forms is taken
// (Shepperd's method).
// Shepperd's fallback of frame_to_frame() below, for turns near half a turn. Out of line, so that
// the common turn's caller keeps its registers; the frames come as register arguments (an Eigen
// vector would be passed in memory, and the caller would store all seven on every turn).
[[gnu::noinline, gnu::cold]] V4 near_half_turn(Lanes x0_, Lanes y0_, Lanes z0_, Lanes x1_,
                                               Lanes y1_, Lanes z1_, Lanes vee_) {
  const V4 x0 = eigen(x0_), y0 = eigen(y0_), z0 = eigen(z0_), x1 = eigen(x1_), y1 = eigen(y1_),
           z1 = eigen(z1_), vee = eigen(vee_);
  // Columns of R: R e_j = x1 x0_j + y1 y0_j + z1 z0_j.
  const V4 m0 = x1 * x0.x() + y1 * y0.x() + z1 * z0.x();
  const V4 m1 = x1 * x0.y() + y1 * y0.y() + z1 * z0.y();
  const V4 m2 = x1 * x0.z() + y1 * y0.z() + z1 * z0.z();
  // 4 q_i q for the largest of x, y, z (diagonal terms 1 + 2 R_ii - trace R).
  const float dx = m0.x() - m1.y() - m2.z(), dy = m1.y() - m0.x() - m2.z(),
              dz = m2.z() - m0.x() - m1.y();
  V4 q;
  if (dx >= dy && dx >= dz) {
    q = V4(1.0f + dx, m0.y() + m1.x(), m2.x() + m0.z(), vee.x());
  } else if (dy >= dz) {
    q = V4(m0.y() + m1.x(), 1.0f + dy, m1.z() + m2.y(), vee.y());
  } else {
    q = V4(m2.x() + m0.z(), m1.z() + m2.y(), 1.0f + dz, vee.z());
  }
  if (q.w() < 0.0f) q = -q;
  return q;
}

// The rotation taking the orthonormal frame (x0, y0, z0) onto (x1, y1, z1), w >= 0. For
// R = x1 x0^T + y1 y0^T + z1 z0^T the quaternion is proportional to (1 + trace R, vee(R - R^T)),
// and both need only the frames' dots and crosses, no matrix. That form loses precision as the
// turn nears half a turn (1 + trace -> 0; 7% of random turns are past 174 degrees, where the
// error would grow past ~5 ulps): there the largest of the other three proportional forms is taken
// (Shepperd's method).
inline Quat frame_to_frame(const V4& x0, const V4& y0, const V4& z0, const V4& x1, const V4& y1,
                           const V4& z1) {
  const float w = 1.0f + (x0.cwiseProduct(x1) + y0.cwiseProduct(y1) + z0.cwiseProduct(z1))
                             .sum();  // 4 cos^2(angle / 2)
  const V4 vee = cross_sum(x0, x1, y0, y1, z0, z1);
  // Turns up to ~174 degrees: |q| = 2 sqrt(w), rounding amplified at most ~5x.
  const V4 q = w > 0.01f
                   ? make_quat(w, vee).coeffs()  // (x, y, z, w)
                   : near_half_turn(sse(x0), sse(y0), sse(z0), sse(x1), sse(y1), sse(z1), sse(vee));
  Quat r;
  r.coeffs() = q * detail::inv_sqrt(q.squaredNorm());
  return r;
}

// Cosine and sine of the triangle angles the limb needs, from the side lengths. The sines come
// from Heron's area formula, whose factors are differences of the sides: accurate near full
// extension, where sqrt(1 - cos^2) would lose half the digits and the knee would miss the target.
struct Triangle {
  float cos_bend, sin_bend;  // bend at the mid: angle between the bone directions (0 = straight)
  float cos_root, sin_root;  // angle at the root between root -> target and the upper bone
};

[[gnu::always_inline]] inline Triangle solve_triangle(float l1, float l2, float d) {
  const float s1 = d + l1 + l2;
  const float s2 = std::max(0.0f, l1 + l2 - d);
  const float s3 = std::max(0.0f, d - l1 + l2);
  const float s4 = std::max(0.0f, d + l1 - l2);
  const float area4 = std::sqrt(s1 * s2 * s3 * s4);  // 4 x area
  // The law of cosines gives cos_bend = (d^2 - l1^2 - l2^2) / (2 l1 l2) and sin_bend = area4 /
  // (2 l1 l2), the root angle the same over 2 l1 d: one reciprocal of 2 l1 l2 d serves both. Each
  // value is accurate to a few ulps (no cancellation at either limit of the triangle), so a pair
  // is on the unit circle to rounding; the rotations built from them are normalised anyway. The
  // numerators are taken in units of the reach (after the differences above, which must see the
  // clamped distance exactly) so that their squares cannot underflow for tiny limbs.
  const float unit = 1.0f / (l1 + l2);
  const float a = l1 * unit, b = l2 * unit, c = d * unit;
  const float inv = 0.5f / (a * b * c);
  const float inv_bend = inv * c, inv_root = inv * b;
  const float sn = area4 * unit * unit;
  return {(c * c - a * a - b * b) * inv_bend, sn * inv_bend, (a * a + c * c - b * b) * inv_root,
          sn * inv_root};
}

// The same triangle from the sides in units of the reach, a and b, the squared third side c2 and
// 1 / c (run() has both from the target's squared distance and its reciprocal square root, so the
// triangle does not wait for a square root of the distance). Heron's product in squares,
// ((a + b)^2 - c^2) (c^2 - (a - b)^2), keeps the sines accurate near either limit: each factor is
// a difference of nearby squares, as accurate as the differences of the sides.
[[gnu::always_inline]] inline Triangle solve_triangle_squared(float a, float b, float c2,
                                                              float inv_c) {
  const float sum = a + b, diff = a - b;
  c2 = std::max(c2, std::max(diff * diff, 1e-12f));
  const float area4 = std::sqrt(std::max(0.0f, sum * sum - c2) * (c2 - diff * diff));  // 4 x area
  const float inv_bend = 0.5f / (a * b);
  const float inv_root = (0.5f / a) * inv_c;
  return {(c2 - a * a - b * b) * inv_bend, area4 * inv_bend, (a * a + c2 - b * b) * inv_root,
          area4 * inv_root};
}

// Rotates unit n (perpendicular to unit axis d) about d by an angle given as cosine and sine.
V4 turn_about(const V4& d, const V4& n, float c, float s) {
  return n * c + cross(d, n) * s;
}

// The root's parent as run() needs it: the columns of its linear part L (an affine matrix's
// columns end in 0, so they load as V4 directly), its origin, and the columns of adj(L) = det L^-1
// (the cofactor rows, three cross products, transposed). L^-1 w is adj(L) w / det; run() applies
// the 1 / det after turning a vector into the root joint's frame, so the division runs beside the
// products instead of ahead of them.
struct ParentSpace {
  V4 c0, c1, c2, origin;  // columns of L, translation (w lane cleared)
  V4 j0, j1, j2;          // columns of adj(L)
  float det, inv_det;

  explicit ParentSpace(const Mat4& m)
      : c0(m.col(0)), c1(m.col(1)), c2(m.col(2)), origin(m.col(3).cwiseProduct(xyz_mask)) {
    const V4 r0 = cross(c1, c2);
    det = c0.dot(r0);
    inv_det = 1.0f / det;
    transpose3(r0, cross(c2, c0), cross(c0, c1), j0, j1, j2);
  }

  V4 adjugate_times(const V4& w) const { return combine(j0, j1, j2, w); }
  V4 vector_to_root(const V4& w) const { return adjugate_times(w) * inv_det; }
  V4 vector_to_model(const V4& v) const { return combine(c0, c1, c2, v); }
};

// validate()'s rules as a screen of a few vector compares and one branch for the common case:
// true means every rule passes. False may be a false alarm (a sum of huge finite numbers
// overflowing), so then check_rules() has the final word and the message.
// Whether the scalar settings sit where passes_screen() gathers them with whole-vector loads
// (they do with the header's field order on the usual ABIs; any other layout takes the general
// code).
constexpr bool packed_settings =
    alignof(TwoBoneIK) == 16 && offsetof(TwoBoneIK, target_ms) == 208 &&
    offsetof(TwoBoneIK, position_weight) == 220 && offsetof(TwoBoneIK, rotation_weight) == 244 &&
    offsetof(TwoBoneIK, pole_ms) == 252 && offsetof(TwoBoneIK, pole_weight) == 264 &&
    offsetof(TwoBoneIK, pole_fade_angle) == 268 && offsetof(TwoBoneIK, twist_angle) == 288 &&
    offsetof(TwoBoneIK, soften) == 292 && offsetof(TwoBoneIK, stretch_start) == 300 &&
    offsetof(TwoBoneIK, stretch_max_scale) == 304 && offsetof(TwoBoneIK, reach_tolerance) == 312 &&
    sizeof(TwoBoneIK) >= 320;

[[gnu::always_inline]] inline bool passes_screen(const TwoBoneIK& j, float det) {
  const Mat4& p = j.root_parent_ms;
#if defined(__SSE__) || defined(_M_X64)
  // x * 0 is 0 for finite x and NaN for infinities and NaN: a NaN or infinity anywhere makes its
  // lane of the sum NaN (or infinite, which the * 0 turns into NaN). Summed as a tree of vector
  // adds (Eigen evaluates a sum this long lane by lane).
  auto add = [](__m128 a, __m128 b) { return _mm_add_ps(a, b); };
  auto vec = [](const Vec3& v) { return sse(v4(v)); };
  const __m128 col0 = _mm_load_ps(p.data()), col1 = _mm_load_ps(p.data() + 4);
  const __m128 col2 = _mm_load_ps(p.data() + 8), col3 = _mm_load_ps(p.data() + 12);
  // A LocalTransform is three 16-byte blocks when its Vec3s are padded to the Quat's alignment
  // (known at compile time): the translations and scales then load whole, and the padding lanes
  // (any bits) are cleared after the sum.
  __m128 vectors;
  if constexpr (alignof(LocalTransform) == 16 && offsetof(LocalTransform, rotation) == 16 &&
                offsetof(LocalTransform, scale) == 32) {
    auto blocks = [](const LocalTransform& l) {
      return _mm_add_ps(_mm_load_ps(l.translation.data()), _mm_load_ps(l.scale.data()));
    };
    const __m128 sum = add(add(blocks(j.root_local), blocks(j.mid_in_root)), blocks(j.tip_in_mid));
    vectors = _mm_movelh_ps(sum, _mm_unpackhi_ps(sum, _mm_setzero_ps()));  // (x, y, z, 0)
  } else {
    vectors = add(add(add(vec(j.root_local.translation), vec(j.root_local.scale)),
                      add(vec(j.mid_in_root.translation), vec(j.mid_in_root.scale))),
                  add(vec(j.tip_in_mid.translation), vec(j.tip_in_mid.scale)));
  }
  __m128 q0 = sse(j.root_local.rotation.coeffs()), q1 = sse(j.mid_in_root.rotation.coeffs());
  __m128 q2 = sse(j.tip_in_mid.rotation.coeffs()), q3 = sse(j.target_rotation_ms.coeffs());
  __m128 others, m1, m2;  // m1, m2: s1 and s2
  const __m128 optional_vectors =
      add(j.previous_bend_ms != nullptr ? vec(*j.previous_bend_ms) : _mm_setzero_ps(),
          j.mid_hinge != nullptr ? vec(*j.mid_hinge) : _mm_setzero_ps());
  if constexpr (packed_settings) {
    // The settings as they lie in the struct: four aligned 16-byte loads and three shuffles
    // gather them (lanes holding enums, bools or padding are shuffled out), where building s1
    // and s2 from scalars takes seven instructions each.
    const auto* base = reinterpret_cast<const float*>(&j);
    const __m128 b208 = _mm_load_ps(base + 52);  // target_ms, position_weight
    const __m128 b240 = _mm_load_ps(base + 60);  // (enum), rotation_weight, (enum), pole_ms.x
    const __m128 b256 =
        _mm_load_ps(base + 64);  // pole_ms.y, pole_ms.z, pole_weight, pole_fade_angle
    const __m128 b288 = _mm_load_ps(base + 72);  // twist_angle, soften, (bool), stretch_start
    const __m128 b304 =
        _mm_load_ps(base + 76);  // stretch_max_scale, (bool), reach_tolerance, (pad)
    const __m128 pw_rw = _mm_shuffle_ps(b208, b240, _MM_SHUFFLE(1, 1, 3, 3));
    m1 = _mm_shuffle_ps(pw_rw, b256, _MM_SHUFFLE(3, 2, 2, 0));
    m2 = _mm_shuffle_ps(b288, b304, _MM_SHUFFLE(2, 0, 3, 1));
    const __m128 rest =
        _mm_shuffle_ps(b240, b288, _MM_SHUFFLE(0, 0, 3, 1));  // rotation_weight, pole_ms.x, twist
    others = add(add(add(b208, b256), add(rest, m2)), optional_vectors);
  } else {
    m1 = sse(V4(j.position_weight, j.rotation_weight, j.pole_weight, j.pole_fade_angle));
    m2 = sse(V4(j.soften, j.stretch_start, j.stretch_max_scale, j.reach_tolerance));
    others = add(add(vec(j.target_ms), vec(j.pole_ms)),
                 add(optional_vectors, add(add(m1, m2), _mm_set_ss(j.twist_angle))));
  }
  const __m128 sum = add(add(add(col0, col1), add(col2, col3)),
                         add(add(add(q0, q1), add(q2, q3)), add(vectors, others)));
  __m128 ok = _mm_cmpeq_ps(_mm_mul_ps(sum, _mm_setzero_ps()), _mm_setzero_ps());
  // Affine: the last row (lane 3 of each column) is 0 0 0 1.
  const __m128 row3 = _mm_movehl_ps(_mm_unpackhi_ps(col2, col3), _mm_unpackhi_ps(col0, col1));
  ok = _mm_and_ps(ok, _mm_cmpeq_ps(row3, _mm_setr_ps(0.0f, 0.0f, 0.0f, 1.0f)));
  // The scalar settings' ranges as vector bounds: lo < x <= hi for soften, stretch_start and
  // reach_tolerance, lo <= x <= hi for the others (stretch_max_scale >= 1 as > 0.99999994f, the
  // float below 1). NaN fails every compare.
  ok = _mm_and_ps(ok, _mm_cmpge_ps(m1, _mm_setzero_ps()));
  ok = _mm_and_ps(
      ok, _mm_cmple_ps(m1, _mm_setr_ps(1.0f, 1.0f, 1.0f, 0.5f * std::numbers::pi_v<float>)));
  ok = _mm_and_ps(ok, _mm_cmpgt_ps(m2, _mm_setr_ps(0.0f, 0.0f, 0.99999994f, 0.0f)));
  ok = _mm_and_ps(
      ok, _mm_cmple_ps(m2, _mm_setr_ps(1.0f, 1.0f, 10.0f, std::numeric_limits<float>::max())));
  // The four rotations' squared norms side by side (a transpose, then three adds): |n - 1| < 2e-3
  // as in detail::unit().
  q0 = _mm_mul_ps(q0, q0);
  q1 = _mm_mul_ps(q1, q1);
  q2 = _mm_mul_ps(q2, q2);
  q3 = _mm_mul_ps(q3, q3);
  _MM_TRANSPOSE4_PS(q0, q1, q2, q3);
  const __m128 n1 =
      _mm_sub_ps(_mm_add_ps(_mm_add_ps(q0, q1), _mm_add_ps(q2, q3)), _mm_set1_ps(1.0f));
  const __m128 abs_n1 = _mm_andnot_ps(_mm_set1_ps(-0.0f), n1);
  ok = _mm_and_ps(ok, _mm_cmplt_ps(abs_n1, _mm_set1_ps(2e-3f)));
  // |det| in (1e-12, FLT_MAX]: invertible, and finite (the matrix's entries are, its det may not
  // be).
  const float abs_det = std::abs(det);
  return (abs_det > 1e-12f) & (abs_det <= std::numeric_limits<float>::max()) &
         (_mm_movemask_ps(ok) == 0xF);
#else
  const V4 s1(j.position_weight, j.rotation_weight, j.pole_weight, j.pole_fade_angle);
  const V4 s2(j.soften, j.stretch_start, j.stretch_max_scale, j.reach_tolerance);
  const bool affine = (p(3, 0) == 0.0f) & (p(3, 1) == 0.0f) & (p(3, 2) == 0.0f) &
                      (p(3, 3) == 1.0f) & (std::abs(det) > 1e-12f) & std::isfinite(det);
  auto finite = [](const auto& m) { return m.allFinite(); };
  auto in01 = [](float w) { return w >= 0.0f && w <= 1.0f; };
  return affine && finite(p) && finite(j.root_local.translation) &&
         finite(j.root_local.rotation.coeffs()) && finite(j.root_local.scale) &&
         finite(j.mid_in_root.translation) && finite(j.mid_in_root.rotation.coeffs()) &&
         finite(j.mid_in_root.scale) && finite(j.tip_in_mid.translation) &&
         finite(j.tip_in_mid.rotation.coeffs()) && finite(j.tip_in_mid.scale) &&
         finite(j.target_ms) && finite(j.target_rotation_ms.coeffs()) && finite(j.pole_ms) &&
         (j.previous_bend_ms == nullptr || finite(*j.previous_bend_ms)) &&
         (j.mid_hinge == nullptr || finite(*j.mid_hinge)) && finite(s1) && finite(s2) &&
         std::isfinite(j.twist_angle) && detail::unit(j.root_local.rotation) &&
         detail::unit(j.mid_in_root.rotation) && detail::unit(j.tip_in_mid.rotation) &&
         detail::unit(j.target_rotation_ms) && in01(j.position_weight) && in01(j.rotation_weight) &&
         in01(j.pole_weight) && j.pole_fade_angle >= 0.0f &&
         j.pole_fade_angle <= 0.5f * std::numbers::pi_v<float> && j.soften > 0.0f &&
         j.soften <= 1.0f && j.stretch_start > 0.0f && j.stretch_start <= 1.0f &&
         j.stretch_max_scale >= 1.0f && j.stretch_max_scale <= 10.0f && j.reach_tolerance > 0.0f;
#endif
}

// validate()'s rules one by one, in the documented order, naming the first that fails.
IkStatus check_rules(const TwoBoneIK& j) {
  const bool scalars_finite =
      std::isfinite(j.position_weight) && std::isfinite(j.rotation_weight) &&
      std::isfinite(j.pole_weight) && std::isfinite(j.pole_fade_angle) &&
      std::isfinite(j.twist_angle) && std::isfinite(j.soften) && std::isfinite(j.stretch_start) &&
      std::isfinite(j.stretch_max_scale) && std::isfinite(j.reach_tolerance);
  if (!j.root_parent_ms.allFinite() || !finite(j.root_local) || !finite(j.mid_in_root) ||
      !finite(j.tip_in_mid) || !finite(j.target_ms) || !finite(j.target_rotation_ms) ||
      !finite(j.pole_ms) || !scalars_finite ||
      (j.previous_bend_ms != nullptr && !finite(*j.previous_bend_ms)) ||
      (j.mid_hinge != nullptr && !finite(*j.mid_hinge)))
    return {IkError::non_finite_input, "two-bone IK: an input is NaN or infinite"};
  if (!detail::unit(j.root_local.rotation) || !detail::unit(j.mid_in_root.rotation) ||
      !detail::unit(j.tip_in_mid.rotation) || !detail::unit(j.target_rotation_ms))
    return {IkError::not_unit_rotation, "two-bone IK: a rotation is not a unit quaternion"};
  if (!detail::affine_invertible(j.root_parent_ms))
    return {IkError::root_parent_singular,
            "two-bone IK: root_parent_ms is not an invertible affine matrix"};
  auto in01 = [](float w) { return w >= 0.0f && w <= 1.0f; };
  if (!in01(j.position_weight) || !in01(j.rotation_weight) || !in01(j.pole_weight))
    return {IkError::bad_weight,
            "two-bone IK: position_weight, rotation_weight and pole_weight must be in [0, 1]"};
  if (!(j.pole_fade_angle >= 0.0f && j.pole_fade_angle <= 0.5f * std::numbers::pi_v<float>))
    return {IkError::bad_setting, "two-bone IK: pole_fade_angle must be in [0, pi/2]"};
  if (!(j.soften > 0.0f && j.soften <= 1.0f))
    return {IkError::bad_setting, "two-bone IK: soften must be in (0, 1]"};
  if (!(j.stretch_start > 0.0f && j.stretch_start <= 1.0f))
    return {IkError::bad_setting, "two-bone IK: stretch_start must be in (0, 1]"};
  if (!(j.stretch_max_scale >= 1.0f && j.stretch_max_scale <= 10.0f))
    return {IkError::bad_setting, "two-bone IK: stretch_max_scale must be in [1, 10]"};
  if (!(j.reach_tolerance > 0.0f))
    return {IkError::bad_setting, "two-bone IK: reach_tolerance must be > 0"};
  return {};
}

// The tip's correction for tip_rotation keep_model or match_target: the corrected limb carries
// the tip's frame along by d_root * d_mid (turns in the root joint's frame), and this undoes the
// part tip_rotation does not want. Out of line: run()'s common path does not need its registers.
[[gnu::noinline]] Quat tip_correction(const TwoBoneIK& j, const Quat& d_root, const Quat& d_mid) {
  const Quat& q_root = j.root_local.rotation;
  const Quat q_tip = j.mid_in_root.rotation * j.tip_in_mid.rotation;
  const Quat carried = d_root * d_mid;
  Quat tip_corr;
  if (j.tip_rotation == TipRotation::keep_model) {
    tip_corr = q_tip.conjugate() * carried.conjugate() * q_tip;
  } else {
    detail::RootSpace rs;  // the parent's rotation, only for match_target
    detail::make_root_space(j.root_parent_ms, rs, true);
    tip_corr = (q_root * carried * q_tip).conjugate() * rs.rotation_to_root(j.target_rotation_ms);
  }
  return detail::scale_rotation(detail::positive_w(tip_corr.normalized()), j.rotation_weight);
}

// Whether a finished solve is finite. Finite inputs can still overflow float in the solve's
// squares and products (a target ~1e19 away, or a parent that magnifies a far one): then the job
// fails with identity corrections rather than handing NaN or infinity on. x * 0 is 0 for finite x.
inline bool finite_result(const Quat& root, const Quat& mid, const Quat& tip, const V4& bend,
                          float k, float distance) {
  const V4 sum = root.coeffs() + mid.coeffs() + tip.coeffs() + bend + V4(k, distance, 0.0f, 0.0f);
  return ((sum * 0.0f).array() == 0.0f).all();
}
[[gnu::noinline, gnu::cold]] IkStatus overflowed(TwoBoneIKOutput& result) {
  result = TwoBoneIKOutput{};
  return {IkError::overflow,
          "two-bone IK: the solve overflows float arithmetic (a target or pole far beyond reach)"};
}

// Every case run() solves, in full: the reference for run()'s common path, which gives the same
// bits where it applies and hands every other job here.
[[gnu::noinline]] IkStatus run_general(const TwoBoneIK& j, TwoBoneIKOutput& result) {
  const ParentSpace ps(j.root_parent_ms);
  if (!passes_screen(j, ps.det)) {
    const IkStatus status = check_rules(j);
    if (!status) {
      result = TwoBoneIKOutput{};
      return status;
    }
  }
  // Filled in registers and stored once at the end: stores to `result` early in the solve would
  // sit in the store queue ahead of the job's loads (and may alias them in the low address bits).
  TwoBoneIKOutput out;

  // The solve happens in the root joint's frame: root space turned by the root's rotation (not
  // scaled) about the root. There the upper bone is the mid's scaled translation as it stands and
  // the rotation found for the root is its correction as it stands; only the target and the pole
  // are turned in, two rotations where the limb and the corrections would take four and a
  // quaternion product. Rotations compose as quaternions because scales inside the limb are
  // uniform; positions use the full scale vectors, so the incoming pose is reproduced exactly.
  const Quat& q_root = j.root_local.rotation;
  const Quat& q_mid = j.mid_in_root.rotation;
  const V4 a = v4(j.root_local.translation);
  const V4 s_root = v4(j.root_local.scale);
  const V4 u = s_root.cwiseProduct(v4(j.mid_in_root.translation));
  const V4 v = s_root.cwiseProduct(
      rotate(q_mid, v4(j.mid_in_root.scale).cwiseProduct(v4(j.tip_in_mid.translation))));
  // A point p of model space in the root joint's frame: R^T (adj(L) (p - o) / det - a).
  auto point_to_joint = [&](const Vec3& p_ms) {
    return rotate_inverse(q_root, ps.adjugate_times(v4(p_ms) - ps.origin) * ps.inv_det - a);
  };
  const V4 t = point_to_joint(j.target_ms);  // the root is the origin

  // The bone lengths, the target's distance (correctly rounded, not inv_sqrt's: near full
  // extension the knee angle goes as the square root of reach - distance, so the distance's last
  // bits show where it is used) and the incoming hinge's squared length, side by side.
  const V4 hinge_raw = cross(u, v);
  const V4 n2 = squared_norms(u, v, t, hinge_raw);
  const V4 norms = sqrt4(n2);
  const float l1 = norms.x();
  const float l2 = norms.y();
  const float dist = norms.z();
  const float t2 = n2.z();
  const float hinge2 = n2.w();
  const float length = l1 + l2;
  const float eps = 1e-6f * length;

  Quat d_root = Quat::Identity();  // rotation of the root joint, in its own frame
  Quat d_mid = Quat::Identity();   // rotation of the mid joint, in the root's frame, applied first
  float k = 1.0f;                  // stretch scale
  V4 bend = V4::Zero();
  // Where the solved tip lands, when the triangle fixes it (dir * d); the report needs no FK then.
  bool tip_from_triangle = false;
  V4 dir = V4::Zero();
  float d = 0.0f;

  const V4 c_in = u + v;  // incoming tip

  if (length > detail::tiny) {
    // Direction to aim at; a target on the root keeps the incoming direction. `g` is the aim
    // before normalisation (t itself in the common case, g2 its squared length): the bend below
    // is worked out from g, so it need not wait for dir's reciprocal square root.
    V4 g;
    float g2;
    const bool aim_at_target = dist > eps;
    if (aim_at_target) {
      dir = t * detail::inv_sqrt(t2);
      g = t;
      g2 = t2;
    } else {
      if (const float ext_in = c_in.norm(); ext_in > eps) {
        dir = c_in / ext_in;
      } else {
        dir = (l1 >= l2 ? V4(u / l1) : V4(v / l2));
      }
      g = dir;
      g2 = 1.0f;
    }

    // Reach: cap, stretch, soften, then the triangle's own limits.
    float reach_dist = dist;
    if (j.cap_at_input_extension) reach_dist = std::min(reach_dist, c_in.norm());
    if (j.stretch && j.stretch_max_scale > 1.0f) {
      k = std::clamp(reach_dist / (j.stretch_start * length), 1.0f, j.stretch_max_scale);
      out.stretch_acted = k > 1.0f;
    }
    const float l1s = l1 * k;
    const float l2s = l2 * k;
    const float reach = length * k;
    d = reach_dist;
    if (j.soften < 1.0f) {
      // Past soften * reach the distance follows reach - r * exp(-x / r): slope 1 where it starts
      // (no kink) and full extension only at infinity (no pop).
      const float start = j.soften * reach;
      if (d > start) {
        const float r = reach - start;
        d = start + r * (1.0f - std::exp(-(d - start) / r));
        out.soften_acted = true;
      }
    }
    d = std::clamp(d, std::max(std::abs(l1s - l2s), 1e-6f * reach), reach);

    // Bend direction: perpendicular to dir, from the incoming plane, the pole and the guard.
    constexpr float min_sine = 1e-3f;
    // A given hinge, in the root joint's frame and perpendicular to the upper bone, with the lower
    // bone's part across it (the part that turns); it needs both bones and a lower bone not along
    // it.
    V4 hinge_given = V4::Zero(), v_across = V4::Zero();
    float m = 0.0f;
    bool given = j.mid_hinge != nullptr && l1 > eps && l2 > eps &&
                 perpendicular_unit(rotate(q_mid, v4(*j.mid_hinge)), u / l1, min_sine, hinge_given);
    if (given) {
      v_across = v - hinge_given * v.dot(hinge_given);
      m = v_across.norm();
      given = m > min_sine * l2;
    }
    const bool plane_in = hinge2 > 1e-8f * l1 * l1 * l2 * l2;
    const bool has_plane = given || plane_in;
    const float inv_hinge = plane_in ? detail::inv_sqrt(hinge2) : 0.0f;
    const V4 hinge_in = given ? hinge_given : V4(hinge_raw * inv_hinge);
    V4 n_in = V4::Zero(), n_prev = V4::Zero(), n_pole = V4::Zero();
    bool n_in_ok = false;
    // n_in is dir x hinge normalised (the knee side for a limb bending about the incoming hinge),
    // g x hinge scaled: its squared length is g2 times the squared sine between dir and hinge.
    // Normalised only where a blend needs it (a full-weight pole needs only its sign, below).
    bool n_in_from_hinge = false;
    V4 side = V4::Zero();
    float side2 = 0.0f;
    if (has_plane) {
      side = cross(g, hinge_in);
      side2 = side.squaredNorm();
      if (side2 > min_sine * min_sine * g2) {
        n_in_ok = true;
        n_in_from_hinge = true;
      }
    }
    const bool n_prev_ok =
        j.previous_bend_ms != nullptr &&
        perpendicular_unit(rotate_inverse(q_root, ps.vector_to_root(v4(*j.previous_bend_ms))), dir,
                           min_sine, n_prev);
    if (!n_in_ok && n_prev_ok) {
      n_in = n_prev;
      n_in_ok = true;
    }
    if (!n_in_ok && has_plane == false && l1 > eps)
      n_in_ok = perpendicular_unit(u, dir, min_sine, n_in);

    float w_pole = 0.0f;
    if (j.bend_source != BendSource::incoming && j.pole_weight > 0.0f) {
      const V4 p = j.bend_source == BendSource::pole_vector
                       ? V4(rotate_inverse(q_root, ps.adjugate_times(v4(j.pole_ms))) * ps.inv_det)
                       : point_to_joint(j.pole_ms);
      // The pole's part perpendicular to the aim, times g2: p g2 - g (p.g) (no wait for dir).
      const float pg = p.dot(g);
      const float pn2 = p.squaredNorm();
      const V4 p_perp = p * g2 - g * pg;
      const float ppn2 = p_perp.squaredNorm();  // g2^2 times the squared perpendicular part
      const float scale2 = pn2 * g2 * g2;
      // The guard's sign, ahead of the normalisation: n_pole . n_in has the sign of
      // p . (g x hinge) = g . (hinge x p), whose cross product needs no aim.
      const float in_side = n_in_from_hinge ? g.dot(cross(hinge_in, p)) : 0.0f;
      if (scale2 > 0.0f && ppn2 > 1e-12f * scale2) {
        const float inv_ppn = detail::inv_sqrt(ppn2);
        // The fade compares sines (sin a ~ a over the setting's useful range, and no sinf per
        // run), squared first: past the fade angle the smoothstep is exactly 1, and neither its
        // division nor the sine's square root is needed.
        float fade = 1.0f;
        if (ppn2 < j.pole_fade_angle * j.pole_fade_angle * scale2) {
          const float sine = ppn2 * inv_ppn * detail::inv_sqrt(scale2);
          fade = smoothstep01(sine / j.pole_fade_angle);
        }
        w_pole = j.pole_weight * fade;
        n_pole = p_perp * inv_ppn;
        if (j.flip_guard && (n_prev_ok || n_in_ok)) {
          // Which side the pole is on is a coin toss per target: flip by a sign, not a branch.
          const float side_dot = n_prev_ok         ? n_pole.dot(n_prev)
                                 : n_in_from_hinge ? in_side
                                                   : n_pole.dot(n_in);
          const bool flip = side_dot < 0.0f;
          n_pole = flip_sign(n_pole, side_dot);
          out.flip_guard_acted = flip & (w_pole > 0.0f);
        }
      }
    }
    if (!n_in_ok) {
      n_in = w_pole > 0.0f ? n_pole : any_perpendicular(dir);
    }
    if (n_in_from_hinge && w_pole < 1.0f) n_in = side * detail::inv_sqrt(side2);
    if (w_pole >= 1.0f) {
      bend = n_pole;
    } else if (w_pole <= 0.0f) {
      bend = n_in;
    } else {
      // Turn from the incoming bend toward the pole's about dir, by the weighted angle.
      const float angle = std::atan2(cross(n_in, n_pole).dot(dir), n_in.dot(n_pole)) * w_pole;
      bend = turn_about(dir, n_in, std::cos(angle), std::sin(angle));
    }
    if (j.twist_angle != 0.0f)
      bend = turn_about(dir, bend, std::cos(j.twist_angle), std::sin(j.twist_angle));

    if (given) {
      // The lower bone's part along the hinge stays and its part across (length m) turns, so
      // |u + R v|^2 = l1^2 + l2^2 + 2 l1 m cos(phi), phi the angle from the upper bone to the
      // turned part: the law of cosines on a cone. 1 -+ cos(phi) come from differences of
      // distances, accurate at both ends as Heron's form is for the triangle. Unscaled lengths:
      // stretch scales the whole limb.
      const V4& h = hinge_given;
      const V4 x0 = u / l1;
      const float base = l1 * l1 + l2 * l2, across = 2.0f * l1 * m;
      const float far = std::sqrt(base + across), near = std::sqrt(std::max(0.0f, base - across));
      const float dd = std::clamp(d / k, near, far);
      const float inv = 1.0f / across;
      const float one_minus = (far - dd) * (far + dd) * inv,
                  one_plus = (dd - near) * (dd + near) * inv;
      const float cos_phi = 0.5f * (one_plus - one_minus);
      const float sin_phi = std::sqrt(std::max(0.0f, one_minus * one_plus));
      const V4 to = x0 * cos_phi + cross(h, x0) * sin_phi;
      d_mid = turn_about_axis(h, m, v_across.dot(to), cross(v_across, to).dot(h));
      // Root: carry the solved limb's frame (tip direction, knee side) onto (dir, bend).
      const V4 tip = u + (v - v_across) + to * m;
      const V4 e1 = tip * detail::inv_sqrt(tip.squaredNorm());
      V4 e2;
      if (!perpendicular_unit(cross(e1, h), e1, min_sine, e2)) e2 = any_perpendicular(e1);
      d_root = frame_to_frame(e1, e2, cross(e1, e2), dir, bend, cross(dir, bend));
      d = dd * k;
      tip_from_triangle = true;
    } else if (l1 > eps && l2 > eps) {
      // Hinge axis of the incoming limb; a straight (or folded) limb takes the axis that bends it
      // toward `bend` with the least turn of the root.
      const V4 x0 = u / l1;
      V4 hinge;
      if (has_plane) {
        hinge = hinge_in;
      } else if (!perpendicular_unit(cross(bend, dir), x0, min_sine, hinge)) {
        hinge = any_perpendicular(x0);
      }
      // Mid: the bend between the bones from the triangle (law of cosines), a turn about the hinge.
      // When the distance is the target's own, the triangle takes its square and the reciprocal
      // square root dir already has: no wait for the square root.
      const float unit = 1.0f / reach;
      const Triangle tri =
          d == dist && aim_at_target
              ? solve_triangle_squared(l1s * unit, l2s * unit, std::min(t2 * (unit * unit), 1.0f),
                                       detail::inv_sqrt(t2) * reach)
              : solve_triangle(l1s, l2s, d);
      const V4 y0 = cross(hinge, x0);
      // The turn of the lower bone about the hinge, as rho (cos, sin) of its angle.
      float rho = 1.0f, c = 0.0f, s = 0.0f;
      if (has_plane) {
        // The incoming bend angle b0 is (u.v, |u x v|) on a circle of radius l1 l2 (Lagrange's
        // identity), so the turn b1 - b0 needs one dot product and no new vectors.
        const float c0 = u.dot(v), s0 = hinge2 * inv_hinge;
        rho = l1 * l2;
        c = tri.cos_bend * c0 + tri.sin_bend * s0;
        s = tri.sin_bend * c0 - tri.cos_bend * s0;
      } else {
        const V4 from = v / l2, to = x0 * tri.cos_bend + y0 * tri.sin_bend;
        c = from.dot(to);
        s = cross(from, to).dot(hinge);
      }
      d_mid = turn_about_axis(hinge, rho, c, s);
      // Root: carry the frame (upper bone, hinge) onto (new upper bone, new hinge). The new frame
      // is (x1, z1 x x1, z1) with z1 = bend x dir; as bend is perpendicular to dir, z1 x x1 is
      // sin_root dir - cos_root bend.
      const V4 x1 = dir * tri.cos_root + bend * tri.sin_root;
      const V4 z1 = cross(bend, dir);
      d_root = frame_to_frame(x0, y0, hinge, x1, dir * tri.sin_root - bend * tri.cos_root, z1);
      tip_from_triangle = true;
    } else if (l1 > eps) {
      d_root = detail::rotation_between(
          v3(u), v3(dir));  // the lower bone has no length: aim the upper one
    } else {
      d_mid = detail::rotation_between(v3(v),
                                       v3(dir));  // the upper bone has no length: aim the lower one
    }
  }

  // Position weight: turn part of the way, stretch part of the way.
  if (j.position_weight < 1.0f) {
    d_root = detail::scale_rotation(d_root, j.position_weight);
    d_mid = detail::scale_rotation(d_mid, j.position_weight);
    k = 1.0f + (k - 1.0f) * j.position_weight;
    tip_from_triangle = false;
  }
  // The root's turn is its correction as it stands. The mid's, seen from the mid's own frame:
  // q^-1 d q keeps d's w and turns its axis by q^-1, one rotation of a vector instead of two
  // quaternion products; unit to rounding, no normalisation. An untouched joint gets exactly
  // identity, so weight 0 reproduces the input bit for bit.
  out.root_correction = d_root;
  if (d_mid.coeffs() != Quat::Identity().coeffs())
    out.mid_correction = make_quat(d_mid.w(), rotate_inverse(q_mid, vec_of(d_mid)));
  out.stretch_scale = k;

  // Tip: the corrected limb carries the tip's frame along by d_root * d_mid (root joint's frame).
  if (j.tip_rotation != TipRotation::keep_local && j.rotation_weight > 0.0f)
    out.tip_correction = tip_correction(j, d_root, d_mid);

  // Report in model space: how far the tip landed from the target, and the bend for next frame's
  // guard. A tip placed by the triangle is at dir * d; when that is the target itself (d == dist,
  // the common reachable case) the distance is zero and reached needs no lengths. The rounding of
  // the rotations (about 1e-7 of the reach) is not counted.
  if (!(tip_from_triangle && d == dist && dist > eps)) {
    const V4 tip_new =
        tip_from_triangle ? V4(dir * d) : rotate(d_root, u * k + rotate(d_mid, v * k));
    out.distance_ms = ps.vector_to_model(rotate(q_root, tip_new - t)).norm();
    const float length_ms = (ps.vector_to_model(rotate(q_root, u)).norm() +
                             ps.vector_to_model(rotate(q_root, v)).norm()) *
                            k;
    out.reached = out.distance_ms <= j.reach_tolerance * length_ms;
  } else {
    out.reached = true;
  }
  if (bend.squaredNorm() > 0.0f) {
    const V4 b_ms = ps.vector_to_model(rotate(q_root, bend));
    const float bn2 = b_ms.squaredNorm();
    if (bn2 > 0.0f) out.bend_direction_ms = v3(b_ms * detail::inv_sqrt(bn2));
  }
  if (!finite_result(out.root_correction, out.mid_correction, out.tip_correction,
                     v4(out.bend_direction_ms), out.stretch_scale, out.distance_ms)) [[unlikely]]
    return overflowed(result);
  result = out;
  return {};
}

// Tells the compiler that memory may have changed, so that values read from the job before it
// are read again after it instead of being kept in registers (or spilled) in between.
inline void compiler_barrier() {
#if defined(__GNUC__)
  asm volatile("" ::: "memory");
#endif
}

// Whether run() may write the report's scalars as two whole stores: (stretch_scale,
// bend_direction_ms) as one vector and (distance_ms, reached, flip_guard_acted, soften_acted,
// stretch_acted) as one 8-byte word (x86: little-endian, bools one byte).
constexpr bool packed_output = offsetof(TwoBoneIKOutput, stretch_scale) == 48 &&
                               offsetof(TwoBoneIKOutput, bend_direction_ms) == 52 &&
                               offsetof(TwoBoneIKOutput, distance_ms) == 64 &&
                               offsetof(TwoBoneIKOutput, reached) == 68 &&
                               offsetof(TwoBoneIKOutput, flip_guard_acted) == 69 &&
                               offsetof(TwoBoneIKOutput, soften_acted) == 70 &&
                               offsetof(TwoBoneIKOutput, stretch_acted) == 71 && sizeof(bool) == 1;

// ParentSpace::vector_to_model() from the matrix itself.
V4 vector_to_model(const Mat4& m, const V4& v) {
  return combine(m.col(0), m.col(1), m.col(2), v);
}

// run()'s report when the tip, at `miss` from the target (root joint's frame), is not on it: the
// distance and reached as run_general() finds them. Out of line (reachable targets do not need
// it), and returned by value so that the caller keeps its report in registers.
struct OffTarget {
  float distance_ms;
  bool reached;
};
[[gnu::noinline, gnu::cold]] OffTarget report_off_target(const TwoBoneIK& j, V4 miss, V4 u, V4 v,
                                                         float k) {
  const Quat& q_root = j.root_local.rotation;
  const Mat4& m = j.root_parent_ms;
  const float distance_ms = vector_to_model(m, rotate(q_root, miss)).norm();
  const float length_ms = (vector_to_model(m, rotate(q_root, u)).norm() +
                           vector_to_model(m, rotate(q_root, v)).norm()) *
                          k;
  return {distance_ms, distance_ms <= j.reach_tolerance * length_ms};
}

}  // namespace

IkStatus TwoBoneIK::validate() const {
  // The screen first: a valid job (every frame, in practice) costs a few vector compares.
  if (passes_screen(*this, root_parent_ms.topLeftCorner<3, 3>().determinant())) return {};
  return check_rules(*this);
}

// run() is run_general()'s common case written out on its own: a valid job with a bent limb of two
// bones aimed at a target off the root, within reach of the soft approach, bending toward a full
// weight pole or the incoming plane, and none of the settings that need trigonometry, a second
// solve or the tip's rotation (mid_hinge, cap_at_input_extension, twist, partial position or pole
// weights, tip_rotation). Every step is run_general()'s on the same values in the same order, so
// the results are the same bits; anything else goes to run_general() before anything is written.
// Kept apart, and ordered so that values die soon after they are made, the common solve stores
// about 38 values a solve (spills, saved registers, the result) where the general one, with every
// case inlined, stored 88; and none of its vectors is built lane by lane in memory and read back
// whole, which stalls store forwarding (frame_to_frame's (0, 0, 0, w) did, on every solve).
IkStatus TwoBoneIK::run(TwoBoneIKOutput& result) const {
  const bool common_settings =
      (mid_hinge == nullptr) & !cap_at_input_extension & (position_weight == 1.0f) &
      (twist_angle == 0.0f) & (tip_rotation == TipRotation::keep_local || rotation_weight == 0.0f) &
      (bend_source == BendSource::incoming || pole_weight == 0.0f || pole_weight == 1.0f);
  if (!common_settings) [[unlikely]]
    return run_general(*this, result);
  const bool use_pole = bend_source != BendSource::incoming && pole_weight > 0.0f;

  // Target, pole and previous bend into the root joint's frame first, so that the parent's
  // inverse and the root's rotation are done with before the limb's values are made.
  V4 t, p = V4::Zero(), prev = V4::Zero();
  {
    const ParentSpace ps(root_parent_ms);
    if (!passes_screen(*this, ps.det)) [[unlikely]]
      return run_general(*this, result);
    const Quat& q_root = root_local.rotation;
    const V4 a = v4(root_local.translation);
    auto point_to_joint = [&](const Vec3& p_ms) {
      return rotate_inverse(q_root, ps.adjugate_times(v4(p_ms) - ps.origin) * ps.inv_det - a);
    };
    t = point_to_joint(target_ms);
    if (use_pole) {
      p = bend_source == BendSource::pole_vector
              ? V4(rotate_inverse(q_root, ps.adjugate_times(v4(pole_ms))) * ps.inv_det)
              : point_to_joint(pole_ms);
      if (flip_guard && previous_bend_ms != nullptr)
        prev = rotate_inverse(q_root, ps.vector_to_root(v4(*previous_bend_ms)));
    }
  }

  // The limb, as in run_general().
  const Quat& q_mid = mid_in_root.rotation;
  const V4 s_root = v4(root_local.scale);
  const V4 u = s_root.cwiseProduct(v4(mid_in_root.translation));
  const V4 v = s_root.cwiseProduct(
      rotate(q_mid, v4(mid_in_root.scale).cwiseProduct(v4(tip_in_mid.translation))));
  const V4 hinge_raw = cross(u, v);
  const V4 n2 = squared_norms(u, v, t, hinge_raw);
  const V4 norms = sqrt4(n2);
  const float l1 = norms.x();
  const float l2 = norms.y();
  const float dist = norms.z();
  const float t2 = n2.z();
  const float hinge2 = n2.w();
  const float length = l1 + l2;
  const float eps = 1e-6f * length;
  if (!((length > detail::tiny) & (dist > eps) & (l1 > eps) & (l2 > eps) &
        (hinge2 > 1e-8f * l1 * l1 * l2 * l2))) [[unlikely]]
    return run_general(*this, result);

  float k = 1.0f;
  bool stretch_acted = false;
  if (stretch && stretch_max_scale > 1.0f) {
    k = std::clamp(dist / (stretch_start * length), 1.0f, stretch_max_scale);
    stretch_acted = k > 1.0f;
  }
  const float l1s = l1 * k;
  const float l2s = l2 * k;
  const float reach = length * k;
  if (soften < 1.0f && dist > soften * reach) [[unlikely]]
    return run_general(*this, result);
  const float d = std::clamp(dist, std::max(std::abs(l1s - l2s), 1e-6f * reach), reach);

  // The bend side: the incoming one, t x hinge (unnormalised), or the pole's.
  constexpr float min_sine = 1e-3f;
  const float inv_hinge = detail::inv_sqrt(hinge2);
  const V4 hinge = hinge_raw * inv_hinge;
  const V4 side = cross(t, hinge);
  const float side2 = side.squaredNorm();
  if (!(side2 > min_sine * min_sine * t2)) [[unlikely]]
    return run_general(*this, result);
  const V4 dir = t * detail::inv_sqrt(t2);
  V4 bend;
  bool flip_guard_acted = false;
  if (use_pole) {
    const float pg = p.dot(t);
    const float pn2 = p.squaredNorm();
    const V4 p_perp = p * t2 - t * pg;
    const float ppn2 = p_perp.squaredNorm();
    const float scale2 = pn2 * t2 * t2;
    const float in_side = t.dot(cross(hinge, p));
    // A pole on the aim's line, or within the fade angle of it, takes the general path.
    if (!((scale2 > 0.0f) & (ppn2 > 1e-12f * scale2) &
          !(ppn2 < pole_fade_angle * pole_fade_angle * scale2))) [[unlikely]]
      return run_general(*this, result);
    bend = p_perp * detail::inv_sqrt(ppn2);
    if (flip_guard) {
      V4 n_prev;
      const float side_dot =
          previous_bend_ms != nullptr && perpendicular_unit(prev, dir, min_sine, n_prev)
              ? bend.dot(n_prev)
              : in_side;
      flip_guard_acted = side_dot < 0.0f;
      bend = flip_sign(bend, side_dot);
    }
  } else {
    bend = side * detail::inv_sqrt(side2);
  }

  // Mid and root from the triangle, as in run_general(); the mid's correction in its own frame
  // at once, so that q_mid and d_mid die here.
  const float unit = 1.0f / reach;
  const Triangle tri =
      d == dist ? solve_triangle_squared(l1s * unit, l2s * unit, std::min(t2 * (unit * unit), 1.0f),
                                         detail::inv_sqrt(t2) * reach)
                : solve_triangle(l1s, l2s, d);
  const float c0 = u.dot(v), s0 = hinge2 * inv_hinge;
  const Quat d_mid = turn_about_axis(hinge, l1 * l2, tri.cos_bend * c0 + tri.sin_bend * s0,
                                     tri.sin_bend * c0 - tri.cos_bend * s0);
  const Quat mid_correction = d_mid.coeffs() != Quat::Identity().coeffs()
                                  ? make_quat(d_mid.w(), rotate_inverse(q_mid, vec_of(d_mid)))
                                  : Quat::Identity();
  const V4 x0 = u / l1;
  const V4 y0 = cross(hinge, x0);
  const V4 x1 = dir * tri.cos_root + bend * tri.sin_root;
  const V4 z1 = cross(bend, dir);
  const Quat d_root =
      frame_to_frame(x0, y0, hinge, x1, dir * tri.sin_root - bend * tri.cos_root, z1);

  // The report in model space. The parent's columns and the root's rotation are read again after a
  // compiler barrier (memory may have changed, as far as the compiler knows): kept in registers
  // from the start, they were spilled across the solve.
  compiler_barrier();
  const V4 b_ms = vector_to_model(root_parent_ms, rotate(root_local.rotation, bend));
  const float bn2 = b_ms.squaredNorm();
  // The triangle's limits may have moved the tip (at dir * d) off the target.
  const OffTarget off =
      d == dist ? OffTarget{0.0f, true} : report_off_target(*this, V4(dir * d) - t, u, v, k);

  const V4 bend_ms = bn2 > 0.0f ? V4(b_ms * detail::inv_sqrt(bn2)) : V4::Zero();
  if (!finite_result(d_root, mid_correction, Quat::Identity(), bend_ms, k, off.distance_ms))
      [[unlikely]]
    return overflowed(result);
  result.root_correction = d_root;
  result.mid_correction = mid_correction;
  result.tip_correction = Quat::Identity();
#if defined(__SSE__) || defined(_M_X64)
  if constexpr (packed_output) {
    // Two whole stores for the scalars: (stretch_scale, bend_direction_ms) and (distance_ms,
    // the four flags), where field by field takes seven (stores, not arithmetic, are what this
    // solve waits on when the machine is busy).
    const __m128 b = sse(bend_ms);
    const __m128 b0_k = _mm_shuffle_ps(b, _mm_set_ss(k), _MM_SHUFFLE(0, 0, 0, 0));  // b0 b0 k k
    _mm_storeu_ps(&result.stretch_scale, _mm_shuffle_ps(b0_k, b, _MM_SHUFFLE(2, 1, 0, 2)));
    std::uint32_t distance_bits;
    std::memcpy(&distance_bits, &off.distance_ms, 4);
    const std::uint64_t tail = distance_bits | std::uint64_t{off.reached} << 32 |
                               std::uint64_t{flip_guard_acted} << 40 |
                               std::uint64_t{stretch_acted} << 56;
    std::memcpy(&result.distance_ms, &tail, 8);
    return {};
  }
#endif
  {
    result.stretch_scale = k;
    result.bend_direction_ms = v3(bend_ms);
    result.distance_ms = off.distance_ms;
    result.reached = off.reached;
    result.flip_guard_acted = flip_guard_acted;
    result.soften_acted = false;
    result.stretch_acted = stretch_acted;
  }
  return {};
}

IkStatus TwoBoneIK::run_reference(TwoBoneIKOutput& out) const {
  return run_general(*this, out);
}

}  // namespace ikg::ik
