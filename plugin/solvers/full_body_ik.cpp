#include "ikg/ik/full_body_ik.h"

#include <bit>
#include <cstddef>
#include <cstdint>
#include <random>

#include "full_body_ik_kernel.h"
#include "solver_math.h"

namespace ikg::ik {

using Kernel = detail::FbikKernel<float>;

float default_mass_per_metre(BodyPart part) {
  switch (part) {
    case BodyPart::pelvis: return 60.0f;
    case BodyPart::spine: return 70.0f;
    case BodyPart::neck: return 20.0f;
    case BodyPart::head: return 25.0f;
    case BodyPart::clavicle: return 10.0f;
    case BodyPart::upper_arm: return 7.0f;
    case BodyPart::forearm: return 4.5f;
    case BodyPart::hand: return 5.0f;
    case BodyPart::finger: return 1.0f;
    case BodyPart::thigh: return 24.0f;
    case BodyPart::shin: return 7.5f;
    case BodyPart::foot: return 6.0f;
    case BodyPart::toe: return 2.0f;
    case BodyPart::other:
    default: return 10.0f;
  }
}

FullBodyIKWorkspace::FullBodyIKWorkspace() = default;
FullBodyIKWorkspace::~FullBodyIKWorkspace() = default;
FullBodyIKWorkspace::FullBodyIKWorkspace(FullBodyIKWorkspace&&) noexcept = default;
FullBodyIKWorkspace& FullBodyIKWorkspace::operator=(FullBodyIKWorkspace&&) noexcept = default;

void FullBodyIKWorkspace::prepare(int joints, int constraints, int support_points) {
  if (!kernel_) kernel_ = std::make_unique<Kernel>();
  kernel_->prepare(joints, constraints, support_points);
}
int FullBodyIKWorkspace::joint_capacity() const { return kernel_ ? kernel_->cap_joints : 0; }
int FullBodyIKWorkspace::constraint_capacity() const { return kernel_ ? kernel_->cap_constraints : 0; }
int FullBodyIKWorkspace::support_capacity() const { return kernel_ ? kernel_->cap_support : 0; }

namespace {

using detail::finite;
using detail::unit;

bool finite_f(float x) { return std::isfinite(x); }
bool not_nan(float x) { return !std::isnan(x); }
bool nonzero(const Vec3& v) { return v.squaredNorm() > 1e-12f; }

IkStatus fail(IkError e, const char* m, int i = -1) { return {e, m, i}; }

IkStatus validate_joint(const FullBodyJoint& j, int i, int parent) {
  if (j.type == DofType::free_root && parent >= 0)
    return fail(IkError::bad_setting, "FullBodyIK: free_root only on a joint without a parent", i);
  if (!finite(j.axis0) || !finite(j.axis1) || !finite(j.reference) || !finite_f(j.stiffness) ||
      !finite_f(j.preferred_weight) || !finite_f(j.mass))
    return fail(IkError::non_finite_input, "FullBodyIK: a joint setting is NaN or infinite", i);
  for (int k = 0; k < 3; ++k) {
    if (!finite_f(j.preferred[k]) || !not_nan(j.min_angle[k]) || !not_nan(j.max_angle[k]))
      return fail(IkError::non_finite_input, "FullBodyIK: a joint limit or preferred angle is NaN", i);
    if (!(j.min_angle[k] <= j.max_angle[k]))
      return fail(IkError::bad_constraint, "FullBodyIK: a joint's min_angle exceeds its max_angle", i);
  }
  if (j.has_reference && !unit(j.reference))
    return fail(IkError::not_unit_rotation, "FullBodyIK: a joint's reference is not a unit quaternion", i);
  if (j.type == DofType::hinge || j.type == DofType::universal) {
    if (std::abs(j.axis0.norm() - 1.0f) > 1e-3f)
      return fail(IkError::bad_constraint, "FullBodyIK: axis0 must be unit", i);
  }
  if (j.type == DofType::universal) {
    if (std::abs(j.axis1.norm() - 1.0f) > 1e-3f)
      return fail(IkError::bad_constraint, "FullBodyIK: axis1 must be unit", i);
    if (std::abs(j.axis0.dot(j.axis1)) > 1e-3f)
      return fail(IkError::bad_constraint, "FullBodyIK: universal axes must be perpendicular", i);
  }
  if (!(j.stiffness >= 0.0f) || !(j.preferred_weight >= 0.0f))
    return fail(IkError::bad_weight, "FullBodyIK: stiffness and preferred_weight must be >= 0", i);
  return {};
}

// Finiteness from the exponent bits: independent integer tests, so a screen over a whole skeleton
// is not one long chain of floating-point adds.
inline bool fin(float x) { return (std::bit_cast<std::uint32_t>(x) & 0x7f800000u) != 0x7f800000u; }
inline bool fin(const Vec3& v) { return fin(v.x()) & fin(v.y()) & fin(v.z()); }
inline bool fin(const Quat& q) { return fin(q.x()) & fin(q.y()) & fin(q.z()) & fin(q.w()); }
inline bool near_unit(const Quat& q) { return std::abs(q.squaredNorm() - 1.0f) < 2e-3f; }

// True when every local transform is finite with a unit rotation (the rules the per-element loops
// below check one by one, in the order they report them, when this says no).
bool locals_ok(std::span<const LocalTransform> locals) {
  bool ok = true;
  for (const LocalTransform& t : locals)
    ok &= fin(t.translation) & fin(t.rotation) & fin(t.scale) & near_unit(t.rotation);
  return ok;
}

// True when validate_joint() would accept every joint; a quick screen without branches for the
// common case (ball joints with default settings), the exact checks running only when it fails.
bool joints_ok(std::span<const FullBodyJoint> joints, std::span<const int> parents) {
  bool ok = true;
  for (size_t i = 0; i < joints.size(); ++i) {
    const FullBodyJoint& j = joints[i];
    ok &= fin(j.axis0) & fin(j.axis1) & fin(j.reference) & fin(j.stiffness) & fin(j.preferred_weight) &
          fin(j.mass) & fin(j.preferred[0]) & fin(j.preferred[1]) & fin(j.preferred[2]);
    ok &= (j.min_angle[0] <= j.max_angle[0]) & (j.min_angle[1] <= j.max_angle[1]) & (j.min_angle[2] <= j.max_angle[2]);
    ok &= (j.stiffness >= 0.0f) & (j.preferred_weight >= 0.0f);
    ok &= !(j.type == DofType::free_root && parents[i] >= 0);
    if (j.has_reference || j.type == DofType::hinge || j.type == DofType::universal)
      ok &= validate_joint(j, static_cast<int>(i), parents[i]).ok();
  }
  return ok;
}

}  // namespace

IkStatus FullBodyIK::validate() const {
  const int n = static_cast<int>(locals.size());
  if (n < 1) return fail(IkError::bad_chain, "FullBodyIK: at least 1 joint");
  if (static_cast<int>(parents.size()) != n) return fail(IkError::bad_tree, "FullBodyIK: parents must be one per joint");
  for (int i = 0; i < n; ++i)
    if (parents[i] < -1 || parents[i] >= i)
      return fail(IkError::bad_tree, "FullBodyIK: parents[i] must be -1 or in [0, i)", i);
  if (!joints.empty() && static_cast<int>(joints.size()) != n)
    return fail(IkError::bad_chain, "FullBodyIK: joints must be empty or one per joint");
  if (static_cast<int>(output.size()) < n) return fail(IkError::output_too_small, "FullBodyIK: output needs one entry per joint");
  const int nc = static_cast<int>(constraints.size());
  if (!constraint_errors.empty() && static_cast<int>(constraint_errors.size()) < nc)
    return fail(IkError::output_too_small, "FullBodyIK: constraint_errors must be empty or one per constraint");
  if (workspace == nullptr || workspace->joint_capacity() < n || workspace->constraint_capacity() < nc ||
      workspace->support_capacity() < static_cast<int>(balance.support.size()))
    return fail(IkError::workspace_too_small, "FullBodyIK: workspace missing or not prepared for these counts");
  if (!root_parent_ms.allFinite()) return fail(IkError::non_finite_input, "FullBodyIK: root_parent_ms is NaN or infinite");
  if (!locals_ok(locals)) {
    for (int i = 0; i < n; ++i)
      if (!finite(locals[i])) return fail(IkError::non_finite_input, "FullBodyIK: a local transform is NaN or infinite", i);
    for (int i = 0; i < n; ++i)
      if (!unit(locals[i].rotation)) return fail(IkError::not_unit_rotation, "FullBodyIK: a local rotation is not unit", i);
  }
  if (!detail::affine_invertible(root_parent_ms))
    return fail(IkError::root_parent_singular, "FullBodyIK: root_parent_ms is not an invertible affine matrix");
  if (!joints_ok(joints, parents)) {
    for (int i = 0; i < static_cast<int>(joints.size()); ++i) {
      const IkStatus st = validate_joint(joints[i], i, parents[i]);
      if (!st) return st;
    }
  }
  for (int i = 0; i < nc; ++i) {
    const FullBodyConstraint& c = constraints[i];
    if (c.bone < 0 || c.bone >= n) return fail(IkError::bad_tree, "FullBodyIK: constraint bone out of range", i);
    if (!finite(c.offset) || !finite(c.target_ms) || !finite(c.target_rotation_ms) || !finite(c.bone_vector) ||
        !finite_f(c.weight))
      return fail(IkError::non_finite_input, "FullBodyIK: a constraint number is NaN or infinite", i);
    if (c.kind == ConstraintKind::orientation && !unit(c.target_rotation_ms))
      return fail(IkError::not_unit_rotation, "FullBodyIK: target_rotation_ms is not unit", i);
    if ((c.kind == ConstraintKind::perpendicular || c.kind == ConstraintKind::aligned) &&
        (!nonzero(c.target_ms) || !nonzero(c.bone_vector)))
      return fail(IkError::bad_setting, "FullBodyIK: direction vectors must be nonzero", i);
    if (!(c.weight >= 0.0f)) return fail(IkError::bad_weight, "FullBodyIK: constraint weight must be >= 0", i);
  }
  if (!finite_f(balance.weight) || !finite(balance.up_ms))
    return fail(IkError::non_finite_input, "FullBodyIK: a balance number is NaN or infinite");
  if (!(balance.weight >= 0.0f)) return fail(IkError::bad_weight, "FullBodyIK: balance weight must be >= 0");
  if (!nonzero(balance.up_ms)) return fail(IkError::bad_setting, "FullBodyIK: balance up_ms must be nonzero");
  float support_weight = 0.0f;
  for (int i = 0; i < static_cast<int>(balance.support.size()); ++i) {
    const SupportPoint& s = balance.support[i];
    if (s.bone < 0 || s.bone >= n) return fail(IkError::bad_tree, "FullBodyIK: support bone out of range", i);
    if (!finite(s.offset) || !finite_f(s.weight))
      return fail(IkError::non_finite_input, "FullBodyIK: a support point number is NaN or infinite", i);
    if (!(s.weight >= 0.0f)) return fail(IkError::bad_weight, "FullBodyIK: support weight must be >= 0", i);
    support_weight += s.weight;
  }
  if (balance.weight > 0.0f && !(support_weight > 0.0f))
    return fail(IkError::bad_setting, "FullBodyIK: balance needs a support point with weight > 0");
  if (!finite_f(desired_weight) || !finite_f(temporal_weight))
    return fail(IkError::non_finite_input, "FullBodyIK: a term weight is NaN or infinite");
  if (!(desired_weight >= 0.0f) || !(temporal_weight >= 0.0f))
    return fail(IkError::bad_weight, "FullBodyIK: desired_weight and temporal_weight must be >= 0");
  if (!previous.empty()) {
    if (static_cast<int>(previous.size()) != n)
      return fail(IkError::bad_chain, "FullBodyIK: previous must be empty or one per joint");
    for (int i = 0; i < n; ++i) {
      if (!finite(previous[i])) return fail(IkError::non_finite_input, "FullBodyIK: a previous transform is NaN", i);
      if (!unit(previous[i].rotation))
        return fail(IkError::not_unit_rotation, "FullBodyIK: a previous rotation is not unit", i);
    }
  }
  const FullBodySettings& s = settings;
  if (!finite_f(s.position_tolerance) || !finite_f(s.angle_tolerance) || !finite_f(s.balance_tolerance) ||
      !finite_f(s.min_progress) ||
      !finite_f(s.damping) || !finite_f(s.damping_min) || !finite_f(s.damping_max) || !finite_f(s.max_step) ||
      !finite_f(s.fd_step))
    return fail(IkError::non_finite_input, "FullBodyIK: a setting is NaN or infinite");
  if (!(s.position_tolerance > 0.0f) || !(s.angle_tolerance > 0.0f) || !(s.balance_tolerance > 0.0f))
    return fail(IkError::bad_setting, "FullBodyIK: tolerances must be > 0");
  if (s.max_iterations < 1) return fail(IkError::bad_setting, "FullBodyIK: max_iterations must be >= 1");
  if (!(s.min_progress >= 0.0f)) return fail(IkError::bad_setting, "FullBodyIK: min_progress must be >= 0");
  if (!(s.damping_min > 0.0f && s.damping_min <= s.damping && s.damping <= s.damping_max))
    return fail(IkError::bad_setting, "FullBodyIK: need 0 < damping_min <= damping <= damping_max");
  if (!(s.max_step > 0.0f) || !(s.fd_step > 0.0f))
    return fail(IkError::bad_setting, "FullBodyIK: max_step and fd_step must be > 0");
  return {};
}

namespace {

// In-place LDL^T factorisation of the m x m symmetric matrix whose lower triangle is stored
// column-major at a (element (i, j), i >= j, at a[j * ld + i]), then the solve of a x = x. No
// square roots (LDL^T rather than Cholesky); right-looking, so each column's update of the
// trailing columns is a run of independent axpys along contiguous memory and the next pivot waits
// only for its own; the back substitution adds the term it waits for last. (Measured on the 12-
// and 18-row systems: faster than padded, fully unrolled fixed-size variants and than Eigen's
// fixed-size LLT.) Returns false when the matrix is not positive definite (the step is then
// rejected).
bool solve_small_system(float* a, int ld, int m, float* x) {
  for (int j = 0; j < m; ++j) {
    float* cj = a + static_cast<std::ptrdiff_t>(j) * ld;
    const float d = cj[j];
    if (!(d > 0.0f)) return false;
    const float di = 1.0f / d;
    cj[j] = di;  // kept for the solve
    for (int c = j + 1; c < m; ++c) {
      float* cc = a + static_cast<std::ptrdiff_t>(c) * ld;
      const float l = cj[c] * di;  // L(c, j)
      for (int i = c; i < m; ++i) cc[i] -= l * cj[i];
    }
    for (int i = j + 1; i < m; ++i) cj[i] *= di;
  }
  for (int j = 0; j < m; ++j) {  // L z = x (unit diagonal), column by column
    const float* cj = a + static_cast<std::ptrdiff_t>(j) * ld;
    const float z = x[j];
    for (int i = j + 1; i < m; ++i) x[i] -= cj[i] * z;
  }
  for (int j = 0; j < m; ++j) x[j] *= a[static_cast<std::ptrdiff_t>(j) * ld + j];  // D^-1
  for (int i = m - 1; i >= 0; --i) {  // L^T x = z (unit diagonal)
    const float* ci = a + static_cast<std::ptrdiff_t>(i) * ld;
    float s = x[i];
    for (int p = m - 1; p > i; --p) s -= ci[p] * x[p];
    x[i] = s;
  }
  return true;
}

// Rows i < RA of ja and j < RB of jb (row-major, stride ld) dotted over the column segments
// (lo, n; multiples of 4) into out(i, j): a block of the small system in one pass over the columns.
template <int RA, int RB>
void block_product(const float* ja, const float* jb, int ld, const int* seg, int ns, float (&out)[3][3]) {
  using A4 = Eigen::Array4f;
  A4 acc[RA][RB];
  for (int i = 0; i < RA; ++i)
    for (int j = 0; j < RB; ++j) acc[i][j].setZero();
  for (int t = 0; t < ns; ++t) {
    const int end = seg[2 * t] + seg[2 * t + 1];
    for (int c = seg[2 * t]; c < end; c += 4) {
      A4 a[RA], b[RB];
      for (int i = 0; i < RA; ++i) a[i] = Eigen::Map<const A4>(ja + static_cast<std::ptrdiff_t>(i) * ld + c);
      for (int j = 0; j < RB; ++j) b[j] = Eigen::Map<const A4>(jb + static_cast<std::ptrdiff_t>(j) * ld + c);
      for (int i = 0; i < RA; ++i)
        for (int j = 0; j < RB; ++j) acc[i][j] += a[i] * b[j];
    }
  }
  for (int i = 0; i < RA; ++i)
    for (int j = 0; j < RB; ++j) out[i][j] = acc[i][j].sum();
}

void block_product(int ra, int rb, const float* ja, const float* jb, int ld, const int* seg, int ns,
                   float (&out)[3][3]) {
  switch (ra * 4 + rb) {
    case 1 * 4 + 1: return block_product<1, 1>(ja, jb, ld, seg, ns, out);
    case 1 * 4 + 2: return block_product<1, 2>(ja, jb, ld, seg, ns, out);
    case 1 * 4 + 3: return block_product<1, 3>(ja, jb, ld, seg, ns, out);
    case 2 * 4 + 1: return block_product<2, 1>(ja, jb, ld, seg, ns, out);
    case 2 * 4 + 2: return block_product<2, 2>(ja, jb, ld, seg, ns, out);
    case 2 * 4 + 3: return block_product<2, 3>(ja, jb, ld, seg, ns, out);
    case 3 * 4 + 1: return block_product<3, 1>(ja, jb, ld, seg, ns, out);
    case 3 * 4 + 2: return block_product<3, 2>(ja, jb, ld, seg, ns, out);
    default: return block_product<3, 3>(ja, jb, ld, seg, ns, out);
  }
}

using A4Map = Eigen::Map<const Eigen::Array4f>;
using A4MapW = Eigen::Map<Eigen::Array4f>;

struct Solve {
  const FullBodyIK& job;
  Kernel& k;
  int rows, dofs;
  int rejected = 0;  // LM steps rejected, line-search backtracks

  bool converged() const {
    const int nc = static_cast<int>(job.constraints.size());
    for (int i = 0; i < nc; ++i) {
      if (k.con_row[i] < 0) continue;
      const float tol = job.constraints[i].kind == ConstraintKind::position ? job.settings.position_tolerance
                                                                             : job.settings.angle_tolerance;
      if (!(k.con_error[i] <= tol)) return false;
    }
    if (k.balance_row >= 0 && !(k.balance_error <= job.settings.balance_tolerance)) return false;
    return true;
  }

  // J at q (FK and residual at q are current).
  void jacobian() {
    switch (job.settings.jacobian) {
      case JacobianMode::analytic:
        k.axes(k.q);
        k.jacobian(job, k.J);
        break;
      case JacobianMode::forward_difference:
      case JacobianMode::central_difference:
        k.jacobian_fd(job, k.q, job.settings.fd_step, job.settings.jacobian == JacobianMode::central_difference, k.J);
        break;
    }
  }

  // Calls f(lo, n) for each column span of row block bl.
  template <class F>
  void each_span(int bl, F&& f) const {
    const int* sp = k.spans_of(bl);
    for (int s = 0; s < k.blk_spans[bl]; ++s) f(sp[2 * s], sp[2 * s + 1] - sp[2 * s]);
  }

  // Row i of m times v over the spans of i's block bl. Spans are whole groups of 4 columns: fixed
  // 4-wide steps, none of the dynamic-size set-up of a general segment operation.
  float row_dot(const Kernel::MatR& m, int bl, int i, const Eigen::VectorXf& v) const {
    Eigen::Array4f acc = Eigen::Array4f::Zero();
    const float* row = m.row(i).data();
    each_span(bl, [&](int lo, int n) {
      for (int c = lo; c < lo + n; c += 4) acc += A4Map(row + c) * A4Map(v.data() + c);
    });
    return acc.sum();
  }
  // v += alpha * row i of m over the spans of block bl.
  void row_axpy(Eigen::VectorXf& v, float alpha, const Kernel::MatR& m, int bl, int i) const {
    const float* row = m.row(i).data();
    float* out = v.data();
    each_span(bl, [&](int lo, int n) {
      for (int c = lo; c < lo + n; c += 4) A4MapW(out + c) += alpha * A4Map(row + c);
    });
  }

  // Half gradient b = J^T r + D (q - c), and the DOFs frozen at a limit.
  void gradient() {
    auto b = k.b.head(dofs);
    b = k.D.head(dofs).cwiseProduct(k.q.head(dofs) - k.c.head(dofs));
    k.b.segment(dofs, k.dofs4 - dofs).setZero();
    for (int bl = 0; bl < k.blocks; ++bl)
      for (int i = k.blk_row[bl]; i < k.blk_row[bl] + k.blk_rows[bl]; ++i) {
        const float ri = k.r[i];
        row_axpy(k.b, ri, k.J, bl, i);
      }
    for (int d = 0; d < dofs; ++d) {
      const float g = b[d];
      k.frozen[d] = (k.q[d] <= k.lo[d] && g > 0.0f) || (k.q[d] >= k.hi[d] && g < 0.0f);
    }
  }

  // The damped step: (J^T J + D + lambda I) dq = -b over the free DOFs. False if singular.
  bool step(float lambda) {
    k.ainv.head(dofs) = (k.D.head(dofs).array() + lambda).inverse().matrix();
    for (int d = 0; d < dofs; ++d)
      if (k.frozen[d]) k.ainv[d] = 0.0f;
    k.ainv.segment(dofs, k.dofs4 - dofs).setZero();  // the padding columns (spans) stay zero
    k.dq.segment(dofs, k.dofs4 - dofs).setZero();
    float* kk = k.K.data();  // lower triangle, column-major (solve_small_system)
    const int ld = static_cast<int>(k.K.cols());
    if (rows <= dofs) {
      // Short and fat: dq = -u + A^-1 J^T (I + J A^-1 J^T)^-1 J u, u = A^-1 b. With
      // Js = J A^-1: the system is I + Js J^T, J u = Js b and A^-1 J^T y = Js^T y.
      k.u.head(dofs) = k.ainv.head(dofs).cwiseProduct(k.b.head(dofs));
      for (int bl = 0; bl < k.blocks; ++bl)
        for (int i = k.blk_row[bl]; i < k.blk_row[bl] + k.blk_rows[bl]; ++i) {
          // Js row and J u = Js b in one pass.
          const float* jr = k.J.row(i).data();
          float* jsr = k.Js.row(i).data();
          Eigen::Array4f acc = Eigen::Array4f::Zero();
          each_span(bl, [&](int lo, int n) {
            for (int c = lo; c < lo + n; c += 4) {
              const Eigen::Array4f v = A4Map(jr + c) * A4Map(k.ainv.data() + c);
              A4MapW(jsr + c) = v;
              acc += v * A4Map(k.b.data() + c);
            }
          });
          k.y[i] = acc.sum();
        }
      // Block pairs (a, b <= a): the dot products run over the columns both can move.
      int seg[4 * Kernel::max_spans];
      for (int ba = 0; ba < k.blocks; ++ba) {
        const int* sa = k.spans_of(ba);
        for (int bb = 0; bb <= ba; ++bb) {
          const int* sb = k.spans_of(bb);
          int ns = 0;
          for (int x = 0, y = 0; x < k.blk_spans[ba] && y < k.blk_spans[bb];) {
            const int lo = std::max(sa[2 * x], sb[2 * y]), hi = std::min(sa[2 * x + 1], sb[2 * y + 1]);
            if (lo < hi) {
              seg[2 * ns] = lo;
              seg[2 * ns + 1] = hi - lo;
              ++ns;
            }
            if (sa[2 * x + 1] < sb[2 * y + 1]) ++x; else ++y;
          }
          const int ra = k.blk_row[ba], rb = k.blk_row[bb];
          float blk[3][3];
          block_product(k.blk_rows[ba], k.blk_rows[bb], k.Js.row(ra).data(), k.J.row(rb).data(),
                        static_cast<int>(k.J.cols()), seg, ns, blk);
          for (int i = ra; i < ra + k.blk_rows[ba]; ++i) {
            const int jend = ba == bb ? i + 1 : rb + k.blk_rows[bb];
            for (int j = rb; j < jend; ++j)
              kk[static_cast<std::ptrdiff_t>(j) * ld + i] = blk[i - ra][j - rb] + (i == j ? 1.0f : 0.0f);
          }
        }
      }
      if (!solve_small_system(kk, ld, rows, k.y.data())) return false;
      auto dq = k.dq.head(dofs);
      dq = -k.u.head(dofs);
      for (int bl = 0; bl < k.blocks; ++bl)
        for (int i = k.blk_row[bl]; i < k.blk_row[bl] + k.blk_rows[bl]; ++i) {
          const float yi = k.y[i];
          row_axpy(k.dq, yi, k.Js, bl, i);
        }
    } else {
      // Tall and thin: (J^T J + A) dq = -b directly.
      for (int i = 0; i < dofs; ++i) {
        for (int j = 0; j <= i; ++j) {
          float v = k.J.col(i).head(rows).dot(k.J.col(j).head(rows));  // tall: few DOFs
          if (i == j) v += k.D[i] + lambda;
          if (k.frozen[i] || k.frozen[j]) v = i == j ? 1.0f : 0.0f;
          kk[static_cast<std::ptrdiff_t>(j) * ld + i] = v;
        }
        k.dq[i] = k.frozen[i] ? 0.0f : -k.b[i];
      }
      if (!solve_small_system(kk, ld, dofs, k.dq.data())) return false;
    }
    float largest = 0.0f;
    for (int d = 0; d < dofs; ++d) largest = std::max(largest, std::abs(k.dq[d]));
    if (!(largest < 1e30f)) return false;
    if (largest > job.settings.max_step) k.dq.head(dofs) *= job.settings.max_step / largest;
    return true;
  }

  // The decrease of F the linear model predicts for dq: -2 b.dq - |J dq|^2 - sum D dq^2.
  float predicted_decrease() const {
    float jd = 0.0f;
    for (int bl = 0; bl < k.blocks; ++bl)
      for (int i = k.blk_row[bl]; i < k.blk_row[bl] + k.blk_rows[bl]; ++i) {
        const float v = row_dot(k.J, bl, i, k.dq);
        jd += v * v;
      }
    const auto dq = k.dq.head(dofs);
    return -2.0f * k.b.head(dofs).dot(dq) - jd - k.D.head(dofs).dot(dq.cwiseProduct(dq));
  }

  // F at q + s dq (projected) into q_trial, r_trial, con_error_trial.
  float trial(float s, const Eigen::VectorXf& dir) {
    for (int d = 0; d < dofs; ++d) k.q_trial[d] = std::clamp(k.q[d] + s * dir[d], k.lo[d], k.hi[d]);
    k.fk(k.q_trial);
    k.fk_at_q = false;
    const float rr = k.residual(job, k.r_trial, k.con_error_trial);
    return rr + k.prior(k.q_trial);
  }

  void accept(float f_trial, float& f) {
    k.fk_at_q = true;
    k.q.head(dofs) = k.q_trial.head(dofs);
    k.r.swap(k.r_trial);
    std::swap(k.con_error, k.con_error_trial);
    f = f_trial;
  }

  FullBodyStop run(int& iterations, float& f) {
    const FullBodySettings& s = job.settings;
    iterations = 0;
    if (converged()) return FullBodyStop::converged;
    float lambda = s.damping;
    float nu = 2.0f;
    float alpha = -1.0f;  // gradient descent step, set from J at the first step
    while (iterations < s.max_iterations) {
      jacobian();
      gradient();
      bool accepted = false;
      float f_trial = f;
      if (s.solver == FullBodySolver::levenberg_marquardt) {
        while (iterations < s.max_iterations) {
          ++iterations;
          if (step(lambda)) {
            f_trial = trial(1.0f, k.dq);
            if (f_trial < f) {
              // Nielsen's update from the gain ratio rho = actual / predicted decrease.
              const float rho = (f - f_trial) / std::max(predicted_decrease(), 1e-30f);
              const float t = 2.0f * rho - 1.0f;
              lambda = std::max(lambda * std::max(1.0f / 3.0f, 1.0f - t * t * t), s.damping_min);
              nu = 2.0f;
              accepted = true;
              break;
            }
          }
          ++rejected;
          lambda *= nu;
          nu *= 2.0f;
          if (lambda > s.damping_max) return FullBodyStop::no_progress;
        }
      } else if (s.solver == FullBodySolver::gauss_newton) {
        ++iterations;
        if (!step(s.damping)) return FullBodyStop::no_progress;
        float slope = 0.0f;
        for (int d = 0; d < dofs; ++d) slope += k.b[d] * k.dq[d];
        float t = 1.0f;
        for (int ls = 0; ls < 30; ++ls, t *= 0.5f) {
          f_trial = trial(t, k.dq);
          if (f_trial < f && f_trial <= f + 2e-4f * t * slope) {
            accepted = true;
            break;
          }
          ++rejected;
        }
      } else {
        ++iterations;
        if (alpha < 0.0f) {
          float lip = 0.0f;
          for (int d = 0; d < dofs; ++d) lip = std::max(lip, k.D[d]);
          lip += k.J.topLeftCorner(rows, dofs).squaredNorm();
          alpha = 0.5f / std::max(lip, 1e-6f);
        }
        for (int d = 0; d < dofs; ++d) k.dq[d] = k.frozen[d] ? 0.0f : -2.0f * k.b[d];
        for (int ls = 0; ls < 40; ++ls, alpha *= 0.5f) {
          f_trial = trial(alpha, k.dq);
          float decrease = 0.0f;  // grad . (q - q_trial)
          for (int d = 0; d < dofs; ++d) decrease += 2.0f * k.b[d] * (k.q[d] - k.q_trial[d]);
          if (f_trial < f && f_trial <= f - 1e-4f * decrease) {
            accepted = true;
            break;
          }
          ++rejected;
        }
        if (accepted) alpha *= 2.0f;
      }
      if (!accepted) return iterations >= s.max_iterations ? FullBodyStop::max_iterations : FullBodyStop::no_progress;
      const float progress = (f - f_trial) / std::max(f, 1e-30f);
      accept(f_trial, f);
      if (converged()) return FullBodyStop::converged;
      if (progress < s.min_progress) return FullBodyStop::no_progress;
    }
    return FullBodyStop::max_iterations;
  }
};

}  // namespace

IkStatus FullBodyIK::run(FullBodyResult& result) const {
  result = FullBodyResult{};
  const IkStatus status = validate();
  const int n = static_cast<int>(locals.size());
  if (!status) {
    if (static_cast<int>(output.size()) >= n && output.data() != locals.data())
      for (int i = 0; i < n; ++i) output[i] = locals[i];
    return status;
  }
  Kernel& k = *workspace->kernel();
  k.setup(*this);
  const int nc = static_cast<int>(constraints.size());
  result.dofs = k.dofs;
  result.rows = k.rows;
  float f = 0.0f;
  if (k.dofs > 0 && k.rows > 0) {
    k.fk(k.q);
    k.fk_at_q = true;
    f = k.residual(*this, k.r, k.con_error) + k.prior(k.q);
    Solve solve{*this, k, k.rows, k.dofs};
    result.stop = solve.run(result.iterations, f);
    result.converged = solve.converged();
    result.rejected_steps = solve.rejected;
  } else {
    if (k.rows > 0) {  // nothing can move: errors of the incoming pose
      k.fk(k.q);
      k.residual(*this, k.r, k.con_error);
    }
    result.stop = FullBodyStop::converged;
    result.converged = Solve{*this, k, k.rows, k.dofs}.converged();
  }
  result.objective = f;
  result.balance_error = k.balance_row >= 0 ? k.balance_error : 0.0f;
  for (int i = 0; i < nc; ++i) {
    const float e = k.con_row[i] >= 0 ? k.con_error[i] : 0.0f;
    if (!constraint_errors.empty()) constraint_errors[i] = e;
    if (k.con_row[i] < 0) continue;
    if (constraints[i].kind == ConstraintKind::position)
      result.max_position_error = std::max(result.max_position_error, e);
    else
      result.max_angle_error = std::max(result.max_angle_error, e);
  }
  for (int d = 0; d < k.dofs; ++d)
    if (k.q[d] <= k.lo[d] || k.q[d] >= k.hi[d]) ++result.limits_hit;
  for (int i = 0; i < n; ++i) {
    LocalTransform t = locals[i];
    const int d0 = k.dof_begin[i];
    if (d0 >= 0) {
      // The last FK's local rotation when it was at the output's q (the usual end: an accepted
      // step), else computed again.
      t.rotation = detail::positive_w((k.fk_at_q ? k.local_rot[i] : k.local_rotation(i, k.q)).normalized());
      if (k.parent[i] < 0 && static_cast<DofType>(k.type[i]) == DofType::free_root)
        t.translation += Vec3(k.q[d0], k.q[d0 + 1], k.q[d0 + 2]);
    }
    output[i] = t;
  }
  return {};
}

IkStatus check_jacobian(const FullBodyIK& job_in, JacobianMode mode, double step, double spread, unsigned seed,
                        JacobianCheck& out) {
  out = JacobianCheck{};
  const int n = static_cast<int>(job_in.locals.size());
  FullBodyIKWorkspace ws;
  ws.prepare(n, static_cast<int>(job_in.constraints.size()), static_cast<int>(job_in.balance.support.size()));
  std::vector<LocalTransform> output(static_cast<size_t>(std::max(n, 0)));
  FullBodyIK job = job_in;
  job.workspace = &ws;
  job.output = output;
  job.constraint_errors = {};
  const IkStatus st = job.validate();
  if (!st) return st;
  if (!(step > 0.0) || !(spread >= 0.0)) return {IkError::bad_setting, "check_jacobian: step > 0, spread >= 0"};

  using KD = detail::FbikKernel<double>;
  KD k;
  k.prepare(n, static_cast<int>(job.constraints.size()), static_cast<int>(job.balance.support.size()));
  k.setup(job);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(-spread, spread);
  for (int d = 0; d < k.dofs; ++d) k.q[d] += uni(rng);
  const int rows = k.rows, dofs = k.dofs;
  out.rows = rows;
  out.dofs = dofs;
  k.fk(k.q);
  k.axes(k.q);
  k.residual(job, k.r, k.con_error);
  KD::MatR ja = KD::MatR::Zero(std::max(rows, 1), std::max(k.dofs4, 1));  // J is written to dofs4
  KD::MatR jf = ja;
  k.jacobian(job, ja);
  KD::VecX x = k.q;
  if (mode == JacobianMode::analytic) mode = JacobianMode::central_difference;
  k.jacobian_fd(job, x, step, mode == JacobianMode::central_difference, jf);
  const auto a = ja.topLeftCorner(rows, dofs);
  const auto f = jf.topLeftCorner(rows, dofs);
  out.max_abs_entry = rows * dofs > 0 ? f.cwiseAbs().maxCoeff() : 0.0;
  const double floor = std::max(1e-3 * out.max_abs_entry, 1e-12);
  for (int c = 0; c < dofs; ++c)
    for (int r = 0; r < rows; ++r) {
      const double e = std::abs(a(r, c) - f(r, c));
      const double rel = e / std::max(std::abs(f(r, c)), floor);
      out.max_abs_error = std::max(out.max_abs_error, e);
      if (rel > out.max_rel_error) {
        out.max_rel_error = rel;
        out.worst_row = r;
        out.worst_dof = c;
      }
    }
  // Gradient of F = |r|^2 + prior: analytic 2 (J^T r + D (q - c)) against differences of F.
  auto objective = [&](KD::VecX& xx) {
    k.fk(xx);
    return k.residual(job, k.r_trial, k.con_error_trial) + k.prior(xx);
  };
  k.fk(k.q);
  k.residual(job, k.r, k.con_error);
  double gmax = 0.0, emax = 0.0;
  for (int d = 0; d < dofs; ++d) {
    double ga = 2.0 * k.D[d] * (k.q[d] - k.c[d]);
    for (int r = 0; r < rows; ++r) ga += 2.0 * a(r, d) * k.r[r];
    const double keep = x[d];
    x[d] = keep + step;
    const double fp = objective(x);
    double gf;
    if (mode == JacobianMode::central_difference) {
      x[d] = keep - step;
      gf = (fp - objective(x)) / (2.0 * step);
    } else {
      x[d] = keep;
      gf = (fp - objective(x)) / step;
    }
    x[d] = keep;
    gmax = std::max(gmax, std::abs(gf));
    emax = std::max(emax, std::abs(ga - gf));
  }
  out.gradient_rel_error = emax / std::max(gmax, 1e-12);
  return {};
}

}  // namespace ikg::ik
