// A three-joint test skeleton: a root with two feet as children, translation only.
#pragma once

#include "ikg/runtime/skeleton.h"

namespace ikg::test {

// Root (joint 0) with two feet (joints 1 and 2) as children, every rest transform the identity.
inline Skeleton two_feet_skeleton() {
  Skeleton s;
  s.names = {"root", "foot_l", "foot_r"};
  s.parents = {-1, 0, 0};
  s.subtree_end = {3, 2, 3};
  s.rest.assign(3, Transform{});
  s.inverse_bind.assign(3, Mat4::Identity());
  s.gltf_node = {0, 1, 2};
  s.in_skin = {1, 1, 1};
  return s;
}

}  // namespace ikg::test
