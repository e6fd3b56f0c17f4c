// Ground parameters shared by the nodes that stand feet on the ground (Ground, FootPlant): their
// declarations and their binding into an ikg::Ground at compile. Rules: docs/ground.md.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "ikg/graph/node.h"
#include "ikg/runtime/ground.h"
#include "ikg/runtime/result.h"

namespace ikg::ik::nodes {

// The parameters, in palette order. Every name but "ground" carries `prefix`, so that a node with
// parameters of its own (a FootPlant's "height") can take them as "ground_height" and so on:
//   ground              Enum plane | heightfield (default plane)
//   PREFIXheight        Float, m: the plane's height (points p with dot(n̂, p) = height)
//   PREFIXnormal        Vec3: the plane's normal, n̂.y > 0 (default +Y)
//   PREFIXheightfield   String: an OpenEXR heightfield, relative to the graph file's folder
//   PREFIXorigin_x, PREFIXorigin_z, PREFIXsize_x, PREFIXsize_z, PREFIXheight_scale,
//   PREFIXheight_offset Float: placement; when given they replace the file's attributes
std::vector<PinDesc> ground_params(std::string_view prefix = {});
// The same, appended to a descriptor's parameter list.
void append_ground_params(std::vector<PinDesc>& params, std::string_view prefix = {});

// The Ground the parameters describe, the heightfield read once here. Every problem is reported
// through ctx.error on the parameter at fault (the file's own errors name the file too); the
// returned Error repeats the first of them, so callers need not report it again.
Result<Ground> compile_ground(NodeCompileContext& ctx, std::string_view prefix = {});

}  // namespace ikg::ik::nodes
