// Helpers shared by the IK plugin's nodes: pose <-> solver transforms, chain paths, bone frames.
#pragma once

#include <vector>

#include "ikg/graph/graph_pose.h"
#include "ikg/ik/chain.h"
#include "ikg/runtime/skeleton.h"
#include "ikg/runtime/transform.h"

namespace ikg::ik::nodes {

// Units of the lengths and speeds a node reads and writes in the skeleton's model space. Nothing
// rescales them, so they are metres only where the rig is modelled in metres, as glTF asks: the
// Fox sample is in centimetres, and its graph gives its thresholds in cm.
inline constexpr const char* model_length_units = "model units (m)";
inline constexpr const char* model_speed_units = "model units/s (m/s)";

// a followed by b: descriptors built from shared pin lists.
template <class T>
std::vector<T> concat(std::vector<T> a, const std::vector<T>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

inline LocalTransform to_solver(const Transform& t) {
  return LocalTransform{t.translation, t.rotation, t.scale};
}

// The joints from below `ancestor` down to `joint` inclusive, top first: the locals whose product
// is `joint` in `ancestor`'s frame. Empty when joint == ancestor. `ancestor` must be above `joint`.
inline std::vector<int> path_below(const Skeleton& skeleton, int ancestor, int joint) {
  std::vector<int> path;
  for (int j = joint; j != ancestor && j >= 0; j = skeleton.parents[j]) path.push_back(j);
  return {path.rbegin(), path.rend()};
}

// The product of the locals along `path` (top first): the last joint in the frame above the first.
// Exact for uniform scales, which the solvers assume inside a chain.
inline LocalTransform product_along(const GraphPose& pose, const std::vector<int>& path) {
  if (path.empty()) return {};
  // Starting from the first local rather than identity * it saves a product per limb segment;
  // identity * t is exactly t with its rotation normalised, so the result is the same bit for bit.
  Transform t = pose.local(path[0]);
  t.rotation.normalize();
  for (std::size_t i = 1; i < path.size(); ++i) t = t * pose.local(path[i]);
  return to_solver(t);
}

// The model matrix of `joint`'s parent, identity for a skeleton root.
inline Mat4 parent_model(GraphPose& pose, int joint) {
  const int parent = pose.skeleton().parents[joint];
  return parent >= 0 ? pose.model(parent) : Mat4(Mat4::Identity());
}

}  // namespace ikg::ik::nodes
