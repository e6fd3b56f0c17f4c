#include "ikg/runtime/forward_kinematics.h"
#include "cpu_dispatch.h"

#include <algorithm>
#include <cassert>
#include <cstdint>
#include <cstring>

namespace ikg {

namespace {

// Four floats, as GCC/Clang vector extensions: SSE on x86-64, NEON on ARM, without intrinsics.
typedef float f4 __attribute__((vector_size(16)));
typedef std::int32_t i4 __attribute__((vector_size(16)));

#if defined(__clang__)
#define IKG_SHUFFLE2(a, b, i, j, k, l) __builtin_shufflevector(a, b, i, j, k, l)
#define IKG_SPLAT(a, i) __builtin_shufflevector(a, a, i, i, i, i)
#else
#define IKG_SHUFFLE2(a, b, i, j, k, l) __builtin_shuffle(a, b, i4{i, j, k, l})
#define IKG_SPLAT(a, i) __builtin_shuffle(a, i4{i, i, i, i})
#endif

inline f4 load4(const float* p) {
  f4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

inline void store4(float* p, f4 v) {
  std::memcpy(p, &v, sizeof v);
}

// Rows of four joints' vectors (x, y, z, w each) to one vector per component.
inline void transpose(f4 a, f4 b, f4 c, f4 d, f4& x, f4& y, f4& z, f4& w) {
  const f4 ab_lo = IKG_SHUFFLE2(a, b, 0, 4, 1, 5), cd_lo = IKG_SHUFFLE2(c, d, 0, 4, 1, 5);
  const f4 ab_hi = IKG_SHUFFLE2(a, b, 2, 6, 3, 7), cd_hi = IKG_SHUFFLE2(c, d, 2, 6, 3, 7);
  x = IKG_SHUFFLE2(ab_lo, cd_lo, 0, 1, 4, 5);
  y = IKG_SHUFFLE2(ab_lo, cd_lo, 2, 3, 6, 7);
  z = IKG_SHUFFLE2(ab_hi, cd_hi, 0, 1, 4, 5);
  w = IKG_SHUFFLE2(ab_hi, cd_hi, 2, 3, 6, 7);
}

// The rotation-scale part of four joints' TRS matrices, one vector per entry (lane = joint).
struct Linear4 {
  f4 m00, m10, m20, m01, m11, m21, m02, m12, m22;
};

// A Transform's 16 bytes from `field`: the Vec3 and the padding after it, or the quaternion.
inline f4 load_field(const float* field) {
  return load4(field);
}

inline Linear4 linear4(const Transform* t[4]) {
  f4 x, y, z, w, sx, sy, sz, unused;
  transpose(load4(t[0]->rotation.coeffs().data()), load4(t[1]->rotation.coeffs().data()),
            load4(t[2]->rotation.coeffs().data()), load4(t[3]->rotation.coeffs().data()), x, y, z,
            w);
  transpose(load_field(t[0]->scale.data()), load_field(t[1]->scale.data()),
            load_field(t[2]->scale.data()), load_field(t[3]->scale.data()), sx, sy, sz, unused);
  const f4 x2 = x + x, y2 = y + y, z2 = z + z;
  const f4 xx = x * x2, yy = y * y2, zz = z * z2;
  const f4 xy = x * y2, xz = x * z2, yz = y * z2;
  const f4 wx = w * x2, wy = w * y2, wz = w * z2;
  return {(1.0f - (yy + zz)) * sx, (xy + wz) * sx,          (xz - wy) * sx,
          (xy - wz) * sy,          (1.0f - (xx + zz)) * sy, (yz + wx) * sy,
          (xz + wy) * sz,          (yz - wx) * sz,          (1.0f - (xx + yy)) * sz};
}

// model = parent * [linear | translation], for lane L of a batch. The local matrix's last row is
// (0, 0, 0, 1), so a quarter of the product is skipped; lane 3 of the first three columns is
// cleared so that no -0 appears in the last row.
template <int L>
inline void emit(const Linear4& m, const Transform& local, const float* parent, float* model) {
  const i4 xyz_mask = {-1, -1, -1, 0};
  const auto clear_w = [&](f4 v) {
    return reinterpret_cast<f4>(reinterpret_cast<i4>(v) & xyz_mask);
  };
  const f4 t = load_field(local.translation.data());
  if (!parent) {
    store4(model, clear_w(f4{m.m00[L], m.m10[L], m.m20[L], 0.0f}));
    store4(model + 4, clear_w(f4{m.m01[L], m.m11[L], m.m21[L], 0.0f}));
    store4(model + 8, clear_w(f4{m.m02[L], m.m12[L], m.m22[L], 0.0f}));
    store4(model + 12, f4{t[0], t[1], t[2], 1.0f});
    return;
  }
  const f4 p0 = load4(parent), p1 = load4(parent + 4), p2 = load4(parent + 8),
           p3 = load4(parent + 12);
  store4(model,
         clear_w(p0 * IKG_SPLAT(m.m00, L) + p1 * IKG_SPLAT(m.m10, L) + p2 * IKG_SPLAT(m.m20, L)));
  store4(model + 4,
         clear_w(p0 * IKG_SPLAT(m.m01, L) + p1 * IKG_SPLAT(m.m11, L) + p2 * IKG_SPLAT(m.m21, L)));
  store4(model + 8,
         clear_w(p0 * IKG_SPLAT(m.m02, L) + p1 * IKG_SPLAT(m.m12, L) + p2 * IKG_SPLAT(m.m22, L)));
  store4(model + 12, p0 * IKG_SPLAT(t, 0) + p1 * IKG_SPLAT(t, 1) + p2 * IKG_SPLAT(t, 2) + p3);
}

// Joints in batches of four: the quaternion-to-matrix conversion runs on all four lanes, then
// each joint is multiplied by its parent, in order, so parents are always done before children.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
// AVX's three-operand forms save the register copies SSE2's broadcasts need. Without FMA (and
// with contraction off), each lane's arithmetic is the same as SSE2's: results are identical on
// every x86-64 machine.
IKG_AVX2_CLONES
#endif
void run(const Skeleton& skeleton, int begin, int end, std::span<const Transform> local,
         std::span<Mat4> model) {
  const int* parents = skeleton.parents.data();
  const auto parent_of = [&](int j) -> const float* {
    const int p = parents[j];
    return p < 0 ? nullptr : model[static_cast<std::size_t>(p)].data();
  };
  for (int j = begin; j < end; j += 4) {
    const int n = std::min(4, end - j);
    const Transform* t[4];
    for (int l = 0; l < 4; ++l) t[l] = &local[static_cast<std::size_t>(j + std::min(l, n - 1))];
    const Linear4 m = linear4(t);
    const auto out = [&](int l) { return model[static_cast<std::size_t>(j + l)].data(); };
    emit<0>(m, *t[0], parent_of(j), out(0));
    if (n > 1) emit<1>(m, *t[1], parent_of(j + 1), out(1));
    if (n > 2) emit<2>(m, *t[2], parent_of(j + 2), out(2));
    if (n > 3) emit<3>(m, *t[3], parent_of(j + 3), out(3));
  }
}

}  // namespace

void local_to_model(const Skeleton& skeleton, std::span<const Transform> local,
                    std::span<Mat4> model) {
  const int n = skeleton.joint_count();
  assert(local.size() >= static_cast<std::size_t>(n) &&
         model.size() >= static_cast<std::size_t>(n));
  run(skeleton, 0, n, local, model);
}

void local_to_model_subtree(const Skeleton& skeleton, int joint, std::span<const Transform> local,
                            std::span<Mat4> model) {
  assert(joint >= 0 && joint < skeleton.joint_count());
  const int end = skeleton.subtree_end[static_cast<std::size_t>(joint)];
  assert(local.size() >= static_cast<std::size_t>(end) &&
         model.size() >= static_cast<std::size_t>(end));
  run(skeleton, joint, end, local, model);
}

}  // namespace ikg
