// Helpers of the IK node tests: a registry with the plugin, the bundled walker, positions and
// vectors in graph text.
#pragma once

#include <string>
#include <vector>

#include "graph/graph_test_util.h"
#include "ikg/ik/nodes.h"
#include "ikg/runtime/gltf.h"
#include "support/test_support.h"

namespace ikg::test {

// Core nodes plus the IK plugin, registered statically.
inline const NodeRegistry& ik_registry() {
  static const NodeRegistry registry = [] {
    NodeRegistry r;
    register_core_nodes(r);
    REQUIRE(ik::register_ik_nodes(r).ok());
    return r;
  }();
  return registry;
}

// The bundled walker (samples/character, built beside the tests): the document, for tests that
// write baked clips back into it, its skeleton and its Walk clip bound to that skeleton.
struct Walker {
  GltfDocument doc;
  Skeleton skeleton;
  std::vector<Clip> clips;
};

// Loaded once per test program.
inline const Walker& walker() {
  static const Walker w = [] {
    auto doc = load_gltf(sample_character());
    REQUIRE(doc);
    Walker out{*doc, doc->skeletons[0], {}};
    out.clips.push_back(bind(doc->clips[0], out.skeleton));
    return out;
  }();
  return w;
}

inline Vec3 position(const Mat4& m) {
  return m.block<3, 1>(0, 3);
}

// A Vec3 as graph-file text: "[x, y, z]".
inline std::string vec_text(const Vec3& v) {
  return "[" + std::to_string(v.x()) + ", " + std::to_string(v.y()) + ", " + std::to_string(v.z()) +
         "]";
}

}  // namespace ikg::test
