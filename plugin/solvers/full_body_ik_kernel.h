// FullBodyIK's evaluation kernel, templated on the scalar: float for the solver, double for the
// Jacobian checks. Forward kinematics of the configuration, residual rows, the analytic Jacobian
// (columns up the kinematic chain from the FK transforms) and the prior terms. Private to
// plugin/solvers.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cmath>
#include <limits>
#include <type_traits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ikg/ik/full_body_ik.h"

namespace ikg::ik::detail {

template <class S>
struct FbikMath {
  using V3 = Eigen::Matrix<S, 3, 1>;
  using M3 = Eigen::Matrix<S, 3, 3>;
  using Q = Eigen::Quaternion<S>;

  // sin and cos of x. Float: Taylor polynomials for |x| <= pi/2 (error < 1e-7, a third of the
  // cost of the library calls, which dominate forward kinematics), the library beyond.
  static void sincos(S x, S& sn, S& cs) {
    if constexpr (std::is_same_v<S, float>) {
      if (std::abs(x) <= 1.5708f) {
        const float x2 = x * x;
        sn = x * (1.0f + x2 * (-1.0f / 6 + x2 * (1.0f / 120 + x2 * (-1.0f / 5040 + x2 * (1.0f / 362880 - x2 / 39916800.0f)))));
        cs = 1.0f + x2 * (-0.5f + x2 * (1.0f / 24 + x2 * (-1.0f / 720 + x2 * (1.0f / 40320 + x2 * (-1.0f / 3628800 + x2 / 479001600.0f)))));
        return;
      }
    }
    sn = std::sin(x);
    cs = std::cos(x);
  }

  static M3 skew(const V3& v) {
    M3 m;
    m << S(0), -v.z(), v.y(), v.z(), S(0), -v.x(), -v.y(), v.x(), S(0);
    return m;
  }
  // exp of a rotation vector.
  static Q exp(const V3& t) {
    const S a2 = t.squaredNorm();
    const S a = std::sqrt(a2);
    S k, c;
    if (a < S(1e-3)) {
      k = S(0.5) - a2 / S(48);
      c = S(1) - a2 / S(8);
    } else {
      S sh;
      sincos(a * S(0.5), sh, c);
      k = sh / a;
    }
    return Q(c, k * t.x(), k * t.y(), k * t.z());
  }
  // log of a unit quaternion: the rotation vector, angle in [0, pi].
  static V3 log(const Q& q_in) {
    Q q = q_in;
    if (q.w() < S(0)) q.coeffs() = -q.coeffs();
    const V3 v = q.vec();
    const S s = v.norm();
    if (s < S(1e-4)) return v * (S(2) / q.w()) * (S(1) - s * s / (S(3) * q.w() * q.w()));
    return v * (S(2) * std::atan2(s, q.w()) / s);
  }
  // exp of a ball's rotation vector t, with the coefficients of its left Jacobian (below),
  // b = (1 - cos a) / a^2 and c = (a - sin a) / a^3, a = |t|. Float, a <= pi/2: series in a^2
  // (no square root, no division; errors below 1e-8), since this runs for every ball joint in
  // every forward kinematics pass. Elsewhere the closed forms, with series near 0.
  static Q ball_exp(const V3& t, S& b, S& c) {
    const S a2 = t.squaredNorm();
    if constexpr (std::is_same_v<S, float>) {
      if (a2 <= 2.4674f) {
        const float h2 = 0.25f * a2;  // (a / 2)^2
        const float sinc = 1.0f + h2 * (-1.0f / 6 + h2 * (1.0f / 120 + h2 * (-1.0f / 5040 + h2 * (1.0f / 362880))));
        const float ch =
            1.0f + h2 * (-0.5f + h2 * (1.0f / 24 + h2 * (-1.0f / 720 + h2 * (1.0f / 40320 - h2 / 3628800.0f))));
        const float k = 0.5f * sinc;  // sin(a/2) / a
        b = 2.0f * k * k;
        c = 1.0f / 6 + a2 * (-1.0f / 120 + a2 * (1.0f / 5040 + a2 * (-1.0f / 362880 + a2 * (1.0f / 39916800 - a2 / 6227020800.0f))));
        return Q(ch, k * t.x(), k * t.y(), k * t.z());
      }
    }
    const S a = std::sqrt(a2);
    S sh, ch;
    sincos(a * S(0.5), sh, ch);
    const S k = a < S(1e-3) ? S(0.5) - a2 / S(48) : sh / a;
    if (a < S(0.05)) {
      b = S(0.5) - a2 / S(24) + a2 * a2 / S(720);
      c = S(1) / S(6) - a2 / S(120) + a2 * a2 / S(5040);
    } else {
      b = S(2) * sh * sh / a2;
      c = (a - S(2) * sh * ch) / (a2 * a);
    }
    if (a < S(1e-3)) ch = S(1) - a2 / S(8);
    return Q(ch, k * t.x(), k * t.y(), k * t.z());
  }
  // Left Jacobian of SO(3), exp(t + d) ~ exp(J_l(t) d) exp(t), from ball_exp's b and c:
  // J_l = I + b [t]x + c [t]x^2 = (1 - c a^2) I + b [t]x + c t t^T.
  static M3 left_jacobian(const V3& t, S b, S c) {
    const S diag = S(1) - c * t.squaredNorm();
    const V3 ct = c * t;
    const V3 bt = b * t;
    M3 m;
    m(0, 0) = diag + ct.x() * t.x();
    m(1, 1) = diag + ct.y() * t.y();
    m(2, 2) = diag + ct.z() * t.z();
    const S xy = ct.x() * t.y(), xz = ct.x() * t.z(), yz = ct.y() * t.z();
    m(0, 1) = xy - bt.z();
    m(1, 0) = xy + bt.z();
    m(0, 2) = xz + bt.y();
    m(2, 0) = xz - bt.y();
    m(1, 2) = yz - bt.x();
    m(2, 1) = yz + bt.x();
    return m;
  }
  // Rotation of v by unit q, inlined (v + 2w (u x v) + 2 u x (u x v), u = q.vec()).
  static V3 rotate(const Q& q, const V3& v) {
    const V3 u = q.vec();
    const V3 t = S(2) * u.cross(v);
    return v + q.w() * t + u.cross(t);
  }
  // Inverse of the left Jacobian: log(exp(d) exp(p)) ~ p + J_l^-1(p) d.
  static M3 left_jacobian_inverse(const V3& p) {
    const S a2 = p.squaredNorm();
    const S a = std::sqrt(a2);
    S e;
    if (a < S(0.05)) {
      e = S(1) / S(12) + a2 / S(720) + a2 * a2 / S(30240);
    } else {
      const S half = a * S(0.5);
      e = (S(1) - half * std::cos(half) / std::sin(half)) / a2;
    }
    const M3 k = skew(p);
    return M3::Identity() - S(0.5) * k + e * (k * k);
  }
  static Q axis_angle(const V3& axis, S angle) {
    S s, c;
    sincos(angle * S(0.5), s, c);
    return Q(c, axis.x() * s, axis.y() * s, axis.z() * s);
  }
};

// Everything one evaluation needs, sized at prepare. Per-joint arrays are indexed by joint, per-DOF
// by the solved DOF's column (only the solved joints' DOFs get columns, contiguous, in joint
// order), per-row by residual row.
template <class S>
struct FbikKernel {
  using Mth = FbikMath<S>;
  using V3 = typename Mth::V3;
  using M3 = typename Mth::M3;
  using Q = typename Mth::Q;
  using MatX = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  // Row-major: the small system's products run along contiguous rows.
  using MatR = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using VecX = Eigen::Matrix<S, Eigen::Dynamic, 1>;

  int cap_joints = 0, cap_constraints = 0, cap_support = 0, cap_dofs = 0, cap_rows = 0;

  // --- per joint -----------------------------------------------------------------------------
  std::vector<int> parent;
  std::vector<int> dof_begin;        // first column, or -1 when not solved (or locked)
  std::vector<unsigned char> type;   // DofType
  std::vector<unsigned char> active; // solved (an ancestor of a constraint's bone)
  std::vector<int> eval;             // joints FK visits, parents first
  int eval_count = 0;
  std::vector<Q> incoming, ref, res;
  std::vector<V3> axis0, axis1;
  std::vector<V3> offset;            // translation scaled by the parent's accumulated scale
  std::vector<V3> scale;             // accumulated scale
  std::vector<V3> root_translation;  // incoming translation of roots
  std::vector<Q> frame;              // root-space rotation
  std::vector<Q> local_rot;          // solved local rotation at the last fk() (not normalised)
  bool fk_at_q = false;              // the last fk() was at q (set by the solver)
  std::vector<V3> pos;               // root-space position
  std::vector<unsigned char> res_identity;  // Res is the identity (no reference): skipped in fk()
  std::vector<S> jl_b, jl_c;         // ball joints at the last fk(): left Jacobian coefficients
  std::vector<S> seg_mass;           // balance mass point of the segment parent -> joint
  std::vector<int> owner;            // nearest solved joint at or above, or -1
  std::vector<S> own_mass;           // masses rigid with a solved joint's frame
  std::vector<V3> own_point;         // their centroid in that frame
  V3 fixed_com = V3::Zero();         // mass-weighted points rigid with root space
  std::vector<V3> mass_pt;           // residual(): own_mass times the point, per solved joint
  std::vector<V3> acc_m;             // subtree sums: mass-weighted points (balance)
  std::vector<S> acc_mass;
  std::vector<V3> acc_s;             // support-weighted points
  std::vector<S> acc_w;

  // --- per DOF -------------------------------------------------------------------------------
  int dofs = 0;
  int dofs4 = 0;  // dofs rounded up to a multiple of 4; J's columns dofs..dofs4 are zero
  std::vector<int> dof_joint;
  std::vector<V3> omega;             // root-space angular velocity per unit (rotation DOFs)
  VecX q, lo, hi, D, c;              // configuration, box, prior weights and centres

  // --- per constraint ------------------------------------------------------------------------
  std::vector<int> con_row;          // first row, or -1 when disabled
  std::vector<S> con_sqrtw;
  std::vector<V3> con_target;        // position: model space; direction: root-space unit vector
  std::vector<Q> con_target_rot;     // orientation: root space
  std::vector<V3> con_local;         // position offset (scaled) or unit bone vector
  std::vector<V3> con_point;         // evaluated point (root space) / vector / log
  std::vector<M3> con_jinv;          // orientation: J_l^-1 of the residual
  std::vector<S> con_error;          // |C| unweighted
  int rows = 0;
  int balance_row = -1;

  // --- balance -------------------------------------------------------------------------------
  S balance_sqrtw = S(0);
  Eigen::Matrix<S, 2, 3> ground;     // tangent rows times the root parent's linear part
  S total_mass = S(0);
  std::vector<int> sup_bone;
  std::vector<V3> sup_offset;
  std::vector<S> sup_w;              // normalised
  std::vector<V3> sup_pt;            // residual(): weight times the point
  int sup_count = 0;
  S balance_error = S(0);

  // --- root space ----------------------------------------------------------------------------
  M3 L, Linv;
  V3 origin;
  Q root_rotation;
  bool mirrored = false;

  // --- row blocks of J (one per enabled constraint, then balance) ----------------------------
  // Each block's columns that can be nonzero, as ascending [lo, hi) spans: a constraint moves
  // with its bone's ancestors only, whose columns are a few runs in joint order (a hand's chain
  // shares the spine with the other hand and the root with the feet). The small system, the
  // gradient and the step visit these spans only.
  static constexpr int max_spans = 8;
  int blocks = 0;
  std::vector<int> blk_row, blk_rows, blk_spans;  // first row, rows, span count
  std::vector<int> span;                          // 2 * max_spans per block: lo, hi, lo, hi...

  // --- linear algebra ------------------------------------------------------------------------
  VecX r, r_trial, r_minus, b, u, ainv, dq, q_trial, q_best, y, grad, grad_fd;
  MatR J, Js, K;
  bool L_identity = false;  // root_parent_ms has an identity linear part
  std::vector<unsigned char> frozen;
  std::vector<S> con_error_trial;

  void prepare(int joints, int constraints, int support) {
    cap_joints = std::max(joints, 0);
    cap_constraints = std::max(constraints, 0);
    cap_support = std::max(support, 0);
    cap_dofs = (6 * cap_joints + 3) & ~3;  // every root may be free; whole groups of 4 (spans)
    cap_rows = (3 * cap_constraints + 2 + 3) & ~3;  // whole groups of 4: the small system is padded
    const auto n = static_cast<size_t>(cap_joints);
    parent.assign(n, -1);
    dof_begin.assign(n, -1);
    type.assign(n, 0);
    active.assign(n, 0);
    eval.assign(n, 0);
    incoming.assign(n, Q::Identity());
    ref.assign(n, Q::Identity());
    res.assign(n, Q::Identity());
    axis0.assign(n, V3::UnitX());
    axis1.assign(n, V3::UnitY());
    offset.assign(n, V3::Zero());
    scale.assign(n, V3::Ones());
    root_translation.assign(n, V3::Zero());
    frame.assign(n, Q::Identity());
    local_rot.assign(n, Q::Identity());
    pos.assign(n, V3::Zero());
    res_identity.assign(n, 1);
    jl_b.assign(n, S(0.5));
    jl_c.assign(n, S(1) / S(6));
    seg_mass.assign(n, S(0));
    owner.assign(n, -1);
    own_mass.assign(n, S(0));
    own_point.assign(n, V3::Zero());
    acc_m.assign(n, V3::Zero());
    mass_pt.assign(n, V3::Zero());
    acc_mass.assign(n, S(0));
    acc_s.assign(n, V3::Zero());
    acc_w.assign(n, S(0));
    const auto nd = static_cast<size_t>(cap_dofs);
    dof_joint.assign(nd, -1);
    omega.assign(nd, V3::Zero());
    for (VecX* v : {&q, &lo, &hi, &D, &c, &b, &u, &ainv, &dq, &q_trial, &q_best, &grad, &grad_fd})
      v->setZero(cap_dofs);
    frozen.assign(nd, 0);
    const auto nc = static_cast<size_t>(cap_constraints);
    con_row.assign(nc, -1);
    con_sqrtw.assign(nc, S(0));
    con_target.assign(nc, V3::Zero());
    con_target_rot.assign(nc, Q::Identity());
    con_local.assign(nc, V3::Zero());
    con_point.assign(nc, V3::Zero());
    con_jinv.assign(nc, M3::Identity());
    con_error.assign(nc, S(0));
    con_error_trial.assign(nc, S(0));
    sup_bone.assign(static_cast<size_t>(cap_support), -1);
    sup_offset.assign(static_cast<size_t>(cap_support), V3::Zero());
    sup_w.assign(static_cast<size_t>(cap_support), S(0));
    sup_pt.assign(static_cast<size_t>(cap_support), V3::Zero());
    for (VecX* v : {&r, &r_trial, &r_minus, &y}) v->setZero(cap_rows);
    J.setZero(cap_rows, cap_dofs);
    Js.setZero(cap_rows, cap_dofs);
    K.setZero(cap_rows, cap_rows);  // the rows x rows system, or DOFs x DOFs when DOFs < rows
    const auto nb = static_cast<size_t>(cap_constraints + 1);
    blk_row.assign(nb, 0);
    blk_rows.assign(nb, 0);
    blk_spans.assign(nb, 0);
    span.assign(nb * 2 * max_spans, 0);
  }

  // ---------------------------------------------------------------------------------------------
  // Coordinates of a local rotation (relative to the joint's reference) for its DOF type.
  void coordinates(int j, const Q& local, S* out) const {
    const Q d = ref[j].conjugate() * local;
    const DofType t = static_cast<DofType>(type[j]);
    if (t == DofType::ball || t == DofType::free_root) {
      const V3 v = Mth::log(d);
      out[0] = v.x();
      out[1] = v.y();
      out[2] = v.z();
    } else if (t == DofType::hinge) {
      const V3& a = axis0[j];
      Q p = d;
      if (p.w() < S(0)) p.coeffs() = -p.coeffs();
      out[0] = S(2) * std::atan2(p.vec().dot(a), p.w());
    } else if (t == DofType::universal) {
      M3 B;
      B.col(0) = axis0[j];
      B.col(1) = axis1[j];
      B.col(2) = axis0[j].cross(axis1[j]);
      const M3 m = B.transpose() * d.toRotationMatrix() * B;
      out[1] = std::atan2(m(0, 2), std::sqrt(m(1, 2) * m(1, 2) + m(2, 2) * m(2, 2)));
      out[0] = std::atan2(-m(1, 2), m(2, 2));
    }
  }

  // E(q) of joint j from its coordinates.
  Q dof_rotation(int j, const S* x) const {
    const DofType t = static_cast<DofType>(type[j]);
    if (t == DofType::ball) return Mth::exp(V3(x[0], x[1], x[2]));
    if (t == DofType::free_root) return Mth::exp(V3(x[3], x[4], x[5]));
    if (t == DofType::hinge) return Mth::axis_angle(axis0[j], x[0]);
    if (t == DofType::universal) return Mth::axis_angle(axis0[j], x[0]) * Mth::axis_angle(axis1[j], x[1]);
    return Q::Identity();
  }

  // Solved local rotation of joint j at configuration x.
  Q local_rotation(int j, const VecX& x) const {
    const int d0 = dof_begin[j];
    if (d0 < 0) return incoming[j];
    return ref[j] * dof_rotation(j, x.data() + d0) * res[j];
  }

  // ---------------------------------------------------------------------------------------------
  // Setup from the job (the job passed validate()). Returns false when nothing is to be solved.
  void setup(const FullBodyIK& job) {
    const int n = static_cast<int>(job.locals.size());
    const auto& L4 = job.root_parent_ms;
    L = L4.topLeftCorner<3, 3>().template cast<S>();
    origin = L4.topRightCorner<3, 1>().template cast<S>();
    Linv = L.inverse();
    mirrored = L.determinant() < S(0);
    L_identity = L == M3::Identity();
    {
      M3 rr = L;
      rr.col(0).normalize();
      if (mirrored) rr.col(0) = -rr.col(0);
      rr.col(1) = (rr.col(1) - rr.col(0) * rr.col(0).dot(rr.col(1))).normalized();
      rr.col(2) = rr.col(0).cross(rr.col(1));
      root_rotation = Q(rr).normalized();
    }
    const bool with_balance = job.balance.weight > 0.0f;
    fk_at_q = false;

    // Rotations and DOF settings are read below for the joints that need them only (the solved
    // ones, and every joint for balance): most of a skeleton is not solved.
    for (int i = 0; i < n; ++i) {
      const LocalTransform& l = job.locals[i];
      const int p = job.parents[i];
      parent[i] = p;
      active[i] = 0;
      dof_begin[i] = -1;
      const V3 t = l.translation.template cast<S>();
      const V3 s = l.scale.template cast<S>();
      if (p < 0) {
        scale[i] = s;
        offset[i] = t;
        root_translation[i] = t;
      } else {
        scale[i] = scale[p].cwiseProduct(s);
        offset[i] = scale[p].cwiseProduct(t);
      }
    }

    // Solved joints: the constraints' bones and their ancestors (and the support bones').
    const int nc = static_cast<int>(job.constraints.size());
    auto mark = [&](int b) {
      for (int k = b; k >= 0 && !active[k]; k = parent[k]) active[k] = 1;
    };
    rows = 0;
    for (int i = 0; i < nc; ++i) {
      const FullBodyConstraint& con = job.constraints[i];
      con_error[i] = S(0);
      if (!con.enabled || !(con.weight > 0.0f)) {
        con_row[i] = -1;
        continue;
      }
      con_row[i] = rows;
      rows += con.kind == ConstraintKind::perpendicular ? 1 : 3;
      mark(con.bone);
      con_sqrtw[i] = std::sqrt(static_cast<S>(con.weight));
      switch (con.kind) {
        case ConstraintKind::position:
          con_target[i] = con.target_ms.template cast<S>();
          con_local[i] = V3::Zero();  // scaled below, once scales are known
          break;
        case ConstraintKind::orientation: {
          // Root-space target: R^-1 * q_ms, mirrored back (as RootSpace::rotation_to_root).
          Q t = root_rotation.conjugate() * con.target_rotation_ms.template cast<S>().normalized();
          if (mirrored) t = Q(t.w(), t.x(), -t.y(), -t.z());
          con_target_rot[i] = t.normalized();
          break;
        }
        case ConstraintKind::perpendicular:
          con_target[i] = (L.transpose() * con.target_ms.template cast<S>()).normalized();
          con_local[i] = con.bone_vector.template cast<S>().normalized();
          break;
        case ConstraintKind::aligned:
          con_target[i] = (Linv * con.target_ms.template cast<S>()).normalized();
          con_local[i] = con.bone_vector.template cast<S>().normalized();
          break;
      }
    }
    for (int i = 0; i < nc; ++i) {
      const FullBodyConstraint& con = job.constraints[i];
      if (con_row[i] >= 0 && con.kind == ConstraintKind::position)
        con_local[i] = scale[con.bone].cwiseProduct(con.offset.template cast<S>());
    }
    balance_row = -1;
    sup_count = 0;
    balance_sqrtw = S(0);
    if (with_balance) {
      S wsum = S(0);
      for (const SupportPoint& s : job.balance.support) wsum += static_cast<S>(s.weight);
      for (const SupportPoint& s : job.balance.support) {
        if (!(s.weight > 0.0f)) continue;
        sup_bone[sup_count] = s.bone;
        sup_offset[sup_count] = scale[s.bone].cwiseProduct(s.offset.template cast<S>());
        sup_w[sup_count] = static_cast<S>(s.weight) / wsum;
        ++sup_count;
        mark(s.bone);
      }
    }
    for (int i = 0; i < n; ++i) {
      if (!active[i] && !with_balance) continue;
      incoming[i] = job.locals[i].rotation.template cast<S>().normalized();
      if (!active[i]) continue;
      if (job.joints.empty()) {
        type[i] = static_cast<unsigned char>(DofType::ball);
        continue;
      }
      const FullBodyJoint& jt = job.joints[i];
      type[i] = static_cast<unsigned char>(jt.type);
      if (jt.type == DofType::hinge || jt.type == DofType::universal) {
        axis0[i] = jt.axis0.template cast<S>().normalized();
        axis1[i] = jt.axis1.template cast<S>();
        axis1[i] = (axis1[i] - axis0[i] * axis0[i].dot(axis1[i])).normalized();
      }
    }
    if (with_balance) {
      balance_row = rows;
      rows += 2;
      balance_sqrtw = std::sqrt(static_cast<S>(job.balance.weight));
      const V3 up = job.balance.up_ms.template cast<S>().normalized();
      V3 t1 = up.unitOrthogonal();
      V3 t2 = up.cross(t1);
      ground.row(0) = t1.transpose() * L;
      ground.row(1) = t2.transpose() * L;
      // Segment masses. Joints that are not solved keep their incoming rotation, so every mass
      // point is rigid with its nearest solved joint at or above the segment's parent (the segment
      // p -> i moves with p's frame): fold the masses into one point per solved joint, in its
      // frame, from the incoming pose. FK and the balance terms then visit the solved joints only.
      // Here pos and frame hold each joint's placement relative to its owner (root space when it
      // has none); fk() overwrites them.
      total_mass = S(0);
      fixed_com.setZero();
      for (int i = 0; i < n; ++i) {
        own_mass[i] = S(0);
        own_point[i].setZero();
      }
      for (int i = 0; i < n; ++i) {
        const int p = parent[i];
        S m;
        const float given = job.joints.empty() ? -1.0f : job.joints[i].mass;
        if (given >= 0.0f) {
          m = static_cast<S>(given);
        } else if (p < 0) {
          m = S(0);
        } else {
          const BodyPart part = job.joints.empty() ? BodyPart::other : job.joints[i].body_part;
          m = static_cast<S>(default_mass_per_metre(part)) * (L_identity ? offset[i] : V3(L * offset[i])).norm();
        }
        seg_mass[i] = m;
        total_mass += m;
        V3 x;  // the segment's mass point, relative to owner o
        int o;
        if (p < 0) {
          owner[i] = o = active[i] ? i : -1;
          pos[i] = active[i] ? V3::Zero() : root_translation[i];
          frame[i] = active[i] ? Q::Identity() : incoming[i];
          x = pos[i];
        } else {
          o = owner[p];
          const V3 d = Mth::rotate(frame[p], offset[i]);
          x = pos[p] + S(0.5) * d;
          if (active[i]) {
            owner[i] = i;
            pos[i].setZero();
            frame[i] = Q::Identity();
          } else {
            owner[i] = o;
            pos[i] = pos[p] + d;
            frame[i] = frame[p] * incoming[i];
          }
        }
        if (o < 0) {
          fixed_com += m * x;
        } else {
          own_mass[o] += m;
          own_point[o] += m * x;
        }
      }
      if (!(total_mass > S(0))) total_mass = S(1);
      for (int i = 0; i < n; ++i)
        if (own_mass[i] > S(0)) own_point[i] /= own_mass[i];
    }

    // FK list: the solved joints.
    eval_count = 0;
    for (int i = 0; i < n; ++i)
      if (active[i]) eval[eval_count++] = i;

    // DOFs, coordinates of the incoming pose, limits, priors.
    dofs = 0;
    const bool has_prev = !job.previous.empty();
    const FullBodyJoint default_joint{};
    for (int i = 0; i < n; ++i) {
      if (!active[i]) continue;
      const DofType t = static_cast<DofType>(type[i]);
      const int nd = dof_count(t);
      if (nd == 0) continue;
      dof_begin[i] = dofs;
      const FullBodyJoint& jt = job.joints.empty() ? default_joint : job.joints[i];
      const bool with_ref = !job.joints.empty() && jt.has_reference;
      res_identity[i] = !with_ref;
      ref[i] = with_ref ? Q(jt.reference.template cast<S>().normalized()) : incoming[i];
      S bar[6] = {S(0), S(0), S(0), S(0), S(0), S(0)};
      S* rot_bar = t == DofType::free_root ? bar + 3 : bar;
      if (with_ref) coordinates(i, incoming[i], rot_bar);
      res[i] = with_ref ? Q((dof_rotation(i, bar).conjugate() * ref[i].conjugate() * incoming[i]).normalized())
                        : Q::Identity();
      S prev[6] = {S(0), S(0), S(0), S(0), S(0), S(0)};
      if (has_prev) {
        S* rot_prev = t == DofType::free_root ? prev + 3 : prev;
        coordinates(i, job.previous[i].rotation.template cast<S>().normalized(), rot_prev);
        if (t == DofType::free_root)
          for (int k = 0; k < 3; ++k)
            prev[k] = static_cast<S>(job.previous[i].translation[k]) - root_translation[i][k];
      }
      const S wd = static_cast<S>(job.desired_weight) * static_cast<S>(jt.stiffness);
      const S wt = has_prev ? static_cast<S>(job.temporal_weight) : S(0);
      const S wp = static_cast<S>(jt.preferred_weight);
      const int rot0 = t == DofType::free_root ? 3 : 0;
      for (int k = 0; k < nd; ++k) {
        const int col = dofs + k;
        dof_joint[col] = i;
        const bool translation = k < rot0;
        const int a = k - rot0;  // rotational DOF index
        lo[col] = translation ? -std::numeric_limits<S>::infinity() : static_cast<S>(jt.min_angle[a]);
        hi[col] = translation ? std::numeric_limits<S>::infinity() : static_cast<S>(jt.max_angle[a]);
        const S pref = translation ? S(0) : static_cast<S>(jt.preferred[a]);
        const S wpk = translation ? S(0) : wp;
        const S d = wd + wt + wpk;
        D[col] = d;
        // Only the desired pose (the usual case): its centre, without the division.
        c[col] = (d > S(0) && (wt != S(0) || wpk != S(0))) ? (wd * bar[k] + wt * prev[k] + wpk * pref) / d : bar[k];
        const S start = (has_prev && job.settings.warm_start) ? prev[k] : bar[k];
        q[col] = std::clamp(start, lo[col], hi[col]);
        frozen[col] = 0;
      }
      dofs += nd;
    }

    dofs4 = (dofs + 3) & ~3;
    // Row blocks and their column spans (every column with difference Jacobians: their rows are
    // only checked, not assumed, to vanish elsewhere).
    const bool full = job.settings.jacobian != JacobianMode::analytic;
    blocks = 0;
    auto add_block = [&](int row, int nrows, int bone) {
      const int b = blocks++;
      blk_row[b] = row;
      blk_rows[b] = nrows;
      int* sp = span.data() + 2 * max_spans * b;
      int ns = 0;
      bool overflow = full || bone < 0;
      // Up the chain the columns come in descending order; runs of adjacent joints merge.
      for (int a = bone; a >= 0 && !overflow; a = parent[a]) {
        const int d0 = dof_begin[a];
        if (d0 < 0) continue;
        const int d1 = d0 + dof_count(static_cast<DofType>(type[a]));
        if (ns > 0 && sp[2 * ns - 2] == d1) {
          sp[2 * ns - 2] = d0;
        } else if (ns < max_spans) {
          sp[2 * ns] = d0;
          sp[2 * ns + 1] = d1;
          ++ns;
        } else {
          overflow = true;
        }
      }
      if (overflow) {
        sp[0] = 0;
        sp[1] = dofs4;
        ns = dofs > 0 ? 1 : 0;
      } else {
        for (int x = 0; x < ns / 2; ++x) {
          std::swap(sp[2 * x], sp[2 * (ns - 1 - x)]);
          std::swap(sp[2 * x + 1], sp[2 * (ns - 1 - x) + 1]);
        }
        // Whole groups of 4 columns (the extra columns of J are zero): the products then run on
        // 4-wide vectors without remainders.
        int m = 0;
        for (int x = 0; x < ns; ++x) {
          const int lo = sp[2 * x] & ~3, hi = (sp[2 * x + 1] + 3) & ~3;
          if (m > 0 && lo <= sp[2 * m - 1]) {
            sp[2 * m - 1] = std::max(sp[2 * m - 1], hi);
          } else {
            sp[2 * m] = lo;
            sp[2 * m + 1] = hi;
            ++m;
          }
        }
        ns = m;
      }
      blk_spans[b] = ns;
      // Rows right after a block with the same columns join it (up to 3 rows, the products'
      // largest block): a foot's two "parallel to the ground" rows become one block.
      if (b > 0 && blk_row[b - 1] + blk_rows[b - 1] == row && blk_rows[b - 1] + nrows <= 3 &&
          blk_spans[b - 1] == ns && std::equal(sp, sp + 2 * ns, spans_of(b - 1))) {
        blk_rows[b - 1] += nrows;
        --blocks;
      }
    };
    for (int i = 0; i < nc; ++i) {
      if (con_row[i] < 0) continue;
      const FullBodyConstraint& con = job.constraints[i];
      add_block(con_row[i], con.kind == ConstraintKind::perpendicular ? 1 : 3, con.bone);
    }
    if (balance_row >= 0) add_block(balance_row, 2, -1);
  }

  // Column spans of block b.
  const int* spans_of(int b) const { return span.data() + 2 * max_spans * b; }

  // ---------------------------------------------------------------------------------------------
  // Forward kinematics at x (frames and positions of the eval list), keeping the balls' left
  // Jacobian coefficients for axes(). The local rotation does not wait for the parent's frame, so
  // a chain costs one product per joint on its critical path.
  void fk(const VecX& x) {
    for (int e = 0; e < eval_count; ++e) {
      const int j = eval[e];
      const int p = parent[j];
      const int d0 = dof_begin[j];
      Q local;
      if (d0 < 0) {
        local = incoming[j];
      } else {
        const DofType t = static_cast<DofType>(type[j]);
        if (t == DofType::ball || t == DofType::free_root) {
          const int r0 = t == DofType::free_root ? d0 + 3 : d0;
          local = ref[j] * Mth::ball_exp(V3(x[r0], x[r0 + 1], x[r0 + 2]), jl_b[j], jl_c[j]);
        } else {
          local = ref[j] * dof_rotation(j, x.data() + d0);
        }
        if (!res_identity[j]) local = local * res[j];
        local_rot[j] = local;
      }
      frame[j] = p < 0 ? local : Q(frame[p] * local);
      if (p < 0) {
        V3 t = root_translation[j];
        if (d0 >= 0 && static_cast<DofType>(type[j]) == DofType::free_root) t += V3(x[d0], x[d0 + 1], x[d0 + 2]);
        pos[j] = t;
      } else {
        pos[j] = pos[p] + Mth::rotate(frame[p], offset[j]);
      }
    }
  }

  // Rotation axes (root space) of the solved DOFs at x, from the frames fk() left.
  void axes(const VecX& x) {
    for (int e = 0; e < eval_count; ++e) {
      const int j = eval[e];
      const int d0 = dof_begin[j];
      if (d0 < 0) continue;
      const int p = parent[j];
      const Q g = p < 0 ? ref[j] : Q(frame[p] * ref[j]);
      switch (static_cast<DofType>(type[j])) {
        case DofType::hinge:
          omega[d0] = Mth::rotate(g, axis0[j]);
          break;
        case DofType::universal:
          omega[d0] = Mth::rotate(g, axis0[j]);
          omega[d0 + 1] = Mth::rotate(g, Mth::rotate(Mth::axis_angle(axis0[j], x[d0]), axis1[j]));
          break;
        case DofType::ball:
        case DofType::free_root: {
          const int r0 = static_cast<DofType>(type[j]) == DofType::free_root ? d0 + 3 : d0;
          const M3 m = g.toRotationMatrix() * Mth::left_jacobian(V3(x[r0], x[r0 + 1], x[r0 + 2]), jl_b[j], jl_c[j]);
          omega[r0] = m.col(0);
          omega[r0 + 1] = m.col(1);
          omega[r0 + 2] = m.col(2);
          break;
        }
        default:
          break;
      }
    }
  }

  // Residual rows from the current FK into out (weighted) and errs (unweighted norms); returns
  // |r|^2.
  S residual(const FullBodyIK& job, VecX& out, std::vector<S>& errs) {
    const int nc = static_cast<int>(job.constraints.size());
    for (int i = 0; i < nc; ++i) {
      const int row = con_row[i];
      if (row < 0) continue;
      const FullBodyConstraint& con = job.constraints[i];
      const int bone = con.bone;
      const S w = con_sqrtw[i];
      switch (con.kind) {
        case ConstraintKind::position: {
          const V3 p = pos[bone] + Mth::rotate(frame[bone], con_local[i]);
          con_point[i] = p;
          const V3 e = L * p + origin - con_target[i];
          errs[i] = e.norm();
          out.template segment<3>(row) = w * e;
          break;
        }
        case ConstraintKind::orientation: {
          const V3 e = Mth::log(frame[bone] * con_target_rot[i].conjugate());
          con_point[i] = e;
          errs[i] = e.norm();
          out.template segment<3>(row) = w * e;
          break;
        }
        case ConstraintKind::perpendicular: {
          const V3 v = Mth::rotate(frame[bone], con_local[i]);
          con_point[i] = v;
          const S e = v.dot(con_target[i]);
          errs[i] = std::abs(e);
          out[row] = w * e;
          break;
        }
        case ConstraintKind::aligned: {
          const V3 v = Mth::rotate(frame[bone], con_local[i]);
          con_point[i] = v;
          const V3 e = v - con_target[i];
          errs[i] = e.norm();
          out.template segment<3>(row) = w * e;
          break;
        }
      }
    }
    if (balance_row >= 0) {
      V3 com = fixed_com;
      for (int e = 0; e < eval_count; ++e) {
        const int j = eval[e];
        mass_pt[j] = own_mass[j] > S(0) ? V3(own_mass[j] * (pos[j] + Mth::rotate(frame[j], own_point[j]))) : V3::Zero();
        com += mass_pt[j];
      }
      com /= total_mass;
      V3 sup = V3::Zero();
      for (int s = 0; s < sup_count; ++s) {
        sup_pt[s] = sup_w[s] * (pos[sup_bone[s]] + Mth::rotate(frame[sup_bone[s]], sup_offset[s]));
        sup += sup_pt[s];
      }
      const Eigen::Matrix<S, 2, 1> g = ground * (com - sup);
      balance_error = g.norm();
      out.template segment<2>(balance_row) = balance_sqrtw * g;
    }
    return out.head(rows).squaredNorm();
  }

  // Prior term sum_k D_k (x_k - c_k)^2.
  S prior(const VecX& x) const {
    return (D.head(dofs).array() * (x.head(dofs) - c.head(dofs)).array().square()).sum();
  }

  // Analytic Jacobian of the residual rows at the current FK (after residual() and axes()).
  void jacobian(const FullBodyIK& job, MatR& out) {
    out.topLeftCorner(rows, dofs4).setZero();
    const int nc = static_cast<int>(job.constraints.size());
    for (int i = 0; i < nc; ++i) {
      const int row = con_row[i];
      if (row < 0) continue;
      const FullBodyConstraint& con = job.constraints[i];
      const S w = con_sqrtw[i];
      const V3 pt = con_point[i];
      M3 jinv = M3::Identity();
      V3 vxn = V3::Zero();
      if (con.kind == ConstraintKind::orientation) jinv = w * Mth::left_jacobian_inverse(pt);
      if (con.kind == ConstraintKind::perpendicular) vxn = w * pt.cross(con_target[i]);
      if (con.kind == ConstraintKind::position) {  // the common case, without the switch
        S* r0 = out.row(row).data();
        S* r1 = out.row(row + 1).data();
        S* r2 = out.row(row + 2).data();
        for (int a = con.bone; a >= 0; a = parent[a]) {
          const int d0 = dof_begin[a];
          if (d0 < 0) continue;
          const DofType t = static_cast<DofType>(type[a]);
          const int nd = dof_count(t);
          const int rot0 = t == DofType::free_root ? 3 : 0;
          const V3 wlever = w * (pt - pos[a]);
          for (int k = 0; k < nd; ++k) {
            const int col = d0 + k;
            V3 v;
            if (k < rot0) {
              v = w * L.col(k);
            } else {
              v = omega[col].cross(wlever);
              if (!L_identity) v = L * v;
            }
            r0[col] = v.x();
            r1[col] = v.y();
            r2[col] = v.z();
          }
        }
        continue;
      }
      const M3 wl = w * L;
      for (int a = con.bone; a >= 0; a = parent[a]) {
        const int d0 = dof_begin[a];
        if (d0 < 0) continue;
        const DofType t = static_cast<DofType>(type[a]);
        const int nd = dof_count(t);
        const int rot0 = t == DofType::free_root ? 3 : 0;
        const V3 lever = pt - pos[a];
        for (int k = 0; k < nd; ++k) {
          const int col = d0 + k;
          const bool translation = k < rot0;
          switch (con.kind) {
            case ConstraintKind::position:
              if (L_identity)
                out.template block<3, 1>(row, col) = translation ? V3(w * V3::Unit(k)) : V3(w * omega[col].cross(lever));
              else
                out.template block<3, 1>(row, col) = translation ? V3(wl.col(k)) : V3(wl * omega[col].cross(lever));
              break;
            case ConstraintKind::orientation:
              if (!translation) out.template block<3, 1>(row, col) = jinv * omega[col];
              break;
            case ConstraintKind::perpendicular:
              if (!translation) out(row, col) = vxn.dot(omega[col]);
              break;
            case ConstraintKind::aligned:
              if (!translation) out.template block<3, 1>(row, col) = w * omega[col].cross(pt);
              break;
          }
        }
      }
    }
    if (balance_row >= 0) balance_jacobian(out);
  }

  // Balance rows: subtree sums passed up from the children, then one column per DOF.
  // Needs the residual() at the current FK (its mass and support points).
  void balance_jacobian(MatR& out) {
    for (int e = 0; e < eval_count; ++e) {
      const int j = eval[e];
      // The masses rigid with j's frame (folded at setup), as residual() placed them.
      acc_m[j] = mass_pt[j];
      acc_mass[j] = own_mass[j];
      acc_s[j].setZero();
      acc_w[j] = S(0);
    }
    for (int s = 0; s < sup_count; ++s) {
      const int bone = sup_bone[s];
      acc_s[bone] += sup_pt[s];
      acc_w[bone] += sup_w[s];
    }
    for (int e = eval_count - 1; e >= 0; --e) {
      const int j = eval[e];
      const int p = parent[j];
      if (p < 0) continue;
      acc_m[p] += acc_m[j];
      acc_mass[p] += acc_mass[j];
      acc_s[p] += acc_s[j];
      acc_w[p] += acc_w[j];
    }
    const S inv_m = S(1) / total_mass;
    const Eigen::Matrix<S, 2, 3> g = balance_sqrtw * ground;
    for (int e = 0; e < eval_count; ++e) {
      const int a = eval[e];
      const int d0 = dof_begin[a];
      if (d0 < 0) continue;
      const DofType t = static_cast<DofType>(type[a]);
      const int nd = dof_count(t);
      const int rot0 = t == DofType::free_root ? 3 : 0;
      const S net = acc_mass[a] * inv_m - acc_w[a];
      // d(com - support) = omega x U for rotations about the joint, U below.
      const V3 U = acc_m[a] * inv_m - acc_s[a] - net * pos[a];
      // g_r . (omega x U) = omega . (U x g_r): two dot products per column.
      const V3 h0 = U.cross(V3(g.row(0).transpose())), h1 = U.cross(V3(g.row(1).transpose()));
      S* r0 = out.row(balance_row).data();
      S* r1 = out.row(balance_row + 1).data();
      for (int k = 0; k < nd; ++k) {
        const int col = d0 + k;
        if (k < rot0) {
          r0[col] = g(0, k) * net;
          r1[col] = g(1, k) * net;
        } else {
          r0[col] = omega[col].dot(h0);
          r1[col] = omega[col].dot(h1);
        }
      }
    }
  }

  // Finite-difference Jacobian (restores the FK at x at the end). central: two-sided.
  void jacobian_fd(const FullBodyIK& job, VecX& x, S h, bool central, MatR& out) {
    out.topLeftCorner(rows, dofs4).setZero();
    for (int k = 0; k < dofs; ++k) {
      const S keep = x[k];
      x[k] = keep + h;
      fk(x);
      residual(job, r_trial, con_error_trial);
      if (central) {
        x[k] = keep - h;
        fk(x);
        residual(job, r_minus, con_error_trial);
        for (int i = 0; i < rows; ++i) out(i, k) = (r_trial[i] - r_minus[i]) / (S(2) * h);
      } else {
        for (int i = 0; i < rows; ++i) out(i, k) = (r_trial[i] - r[i]) / h;
      }
      x[k] = keep;
    }
    fk(x);
    residual(job, r, con_error);
  }
};

}  // namespace ikg::ik::detail
