// The IK solvers' math types (the same float Eigen types as the runtime's math.h) and status
// values.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace ikg {

// Re-declared rather than included so that the solvers build without the runtime library; a
// repeated alias of the same type is legal, so both headers can be included together.
using Vec3 = Eigen::Vector3f;
using Quat = Eigen::Quaternionf;
using Mat3 = Eigen::Matrix3f;
using Mat4 = Eigen::Matrix4f;

namespace ik {
using ikg::Mat3;
using ikg::Mat4;
using ikg::Quat;
using ikg::Vec3;

// Which rule of a solver's validate() failed.
enum class IkError : std::uint8_t {
  none = 0,
  non_finite_input,      // a number in the inputs is NaN or infinite
  not_unit_rotation,     // a quaternion is not unit length (|q| outside 1 +- 1e-3)
  root_parent_singular,  // root_parent_ms is not an invertible affine matrix
  bad_weight,            // a weight is outside [0, 1]
  bad_setting,           // a scalar setting is outside its documented range
  bad_chain,             // too few joints, or spans of different lengths
  bad_constraint,        // a joint constraint is malformed (see JointConstraint)
  bad_tree,              // parents or effectors do not form a valid tree
  workspace_too_small,   // the workspace was not prepared for this chain
  output_too_small,      // an output span is shorter than the chain
  overflow,              // finite inputs whose solve overflows float (a target far beyond reach)
};

// The result of validate() and run(): the first rule that failed, in words, and the joint or
// effector it concerns (-1 when it concerns the whole job).
struct IkStatus {
  IkError error = IkError::none;
  const char* message = "ok";  // static string, one line
  int index = -1;

  bool ok() const { return error == IkError::none; }
  explicit operator bool() const { return ok(); }
};

}  // namespace ik

}  // namespace ikg
