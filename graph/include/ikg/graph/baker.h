// Baker: evaluates a compiled graph at every frame of a clip and keeps the poses as a BakedClip.
#pragma once

#include <atomic>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "ikg/graph/compiler.h"
#include "ikg/graph/diagnostics.h"
#include "ikg/runtime/gltf.h"

namespace ikg {

struct BakeOptions {
  float fps = 0.0f;     // frames per second; 0: the clip's own key rate (key_rate()), else 30
  bool timing = false;  // measure the time spent in each node (NodeDiagnostics::nanoseconds)
  // When set, finished frames are added to it in batches (for a progress bar on another thread).
  std::atomic<std::size_t>* frames_done = nullptr;
};

// One scalar or Vec3 output (Float, Bool, Int, Vec3) of a live node at every frame: a solver's
// diagnostics — reached, distance, iterations, error — and the signals the quality report reads
// (a FootPlant's contacts, targets and ground velocity).
struct OutputTrace {
  int node = -1;    // index in CompiledGraph::nodes()
  int output = -1;  // index in the node's descriptor outputs
  int width = 1;    // floats per frame: 1, or 3 for a Vec3 (x, y, z)
  std::vector<float> values;  // frame-major, frames × width; Bool as 0/1
};

struct BakeResult {
  BakedClip clip;  // times and frames filled; the caller names it and says where it goes
  std::vector<NodeDiagnostics> nodes;  // per CompiledGraph::nodes() entry
  std::vector<OutputTrace> traces;     // every scalar and Vec3 output of every live node, per frame
  double seconds = 0.0;                // wall time of the frame loop
};

// Evaluates `graph` at frame_times(clip, fps): frame f gets time t_f, dt from the previous frame,
// and the previous frame's output as FrameContext::previous. The clip is the one the baked frames
// follow (its length and rate); the graph's SampleClip nodes choose what they sample.
//
// A looping clip stays loopable. When the source's first and last frames agree at every joint,
// the baked last frame is set to the baked first one, so that solver state carried from frame to
// frame (warm starts, temporal terms) cannot open a seam. When they do not (root motion), this is
// done only for joints whose source agrees and whose baked poses differ by drift alone (1e-3 rad,
// 1e-4 relative): a larger difference is the graph's doing (a foot held on a fixed target while
// the root travels away) and is kept. A graph with a node that travels() (it turns an in-place
// loop into root motion) is treated as a travelling source.
BakeResult bake(const CompiledGraphPtr& graph, const Clip& clip, const BakeOptions& options);

// Why a bake of `clip` at `fps` over `joints` joints would hold more than 2^26 transforms (2.7 GB
// of frames, where a clip's length or a rate is a mistake rather than a request): "<end> s at
// <fps> fps is <n> frames of <joints> joints, more than a bake holds"; nullopt when it fits.
std::optional<std::string> bake_too_large(const Clip& clip, float fps, int joints);

}  // namespace ikg
