// Helpers of the IK node tests: a registry with the plugin, the bundled walker, positions and
// vectors in graph text.
#pragma once

#include <string>
#include <vector>

#include "graph/graph_test_util.h"
#include "ikg/ik/nodes.h"
#include "ikg/runtime/gltf.h"
#include "support/test_support.h"
#include "support/walker_inputs.h"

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

// A walker file (the bundled one or one baked from it) with its first clip bound.
inline Walker load_walker(const std::filesystem::path& file) {
  auto doc = load_gltf(file);
  REQUIRE(doc);
  Walker out{*doc, doc->skeletons[0], {}};
  out.clips.push_back(bind(doc->clips[0], out.skeleton));
  return out;
}

// Loaded once per test program.
inline const Walker& walker() {
  static const Walker w = load_walker(sample_character());
  return w;
}

// The walker held in place (in_place_walker_file(): its stance feet slide backwards, the clip
// loops), loaded once per test program: FootPlant plans from the clip itself.
inline const Walker& in_place_walker() {
  static const Walker w = load_walker(in_place_walker_file());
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
