#include "ikg/graph/baker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "ikg/graph/evaluator.h"
#include "ikg/runtime/sampling.h"

namespace ikg {
namespace {

// Bitwise equality: the loop seam is closed only where the source itself has none.
bool same(const Transform& a, const Transform& b) {
  return a.translation == b.translation && a.rotation.coeffs() == b.rotation.coeffs() &&
         a.scale == b.scale;
}

// Whether two baked poses of a joint differ only by the drift of state carried across frames
// (1e-3 rad, 1e-4 relative): a real difference, such as a foot held on a target while the root
// travels, is the graph's result and is kept.
bool drifted(const Transform& a, const Transform& b) {
  const float size = 0.5f * (a.translation.norm() + b.translation.norm());
  return a.rotation.angularDistance(b.rotation) <= 1e-3f &&
         (a.translation - b.translation).norm() <= 1e-4f * size &&
         (a.scale - b.scale).cwiseAbs().maxCoeff() <= 1e-4f * a.scale.cwiseAbs().maxCoeff();
}

}  // namespace

BakeResult bake(const CompiledGraphPtr& graph, const Clip& clip, const BakeOptions& options) {
  const Skeleton& skeleton = graph->skeleton();
  const int joints = skeleton.joint_count();

  BakeResult result;
  result.clip.times = frame_times(clip, options.fps > 0.0f ? options.fps : key_rate(clip));
  const std::size_t frame_count = result.clip.times.size();
  // Appended to, not resized: value-initialising every frame only to overwrite it is one more
  // pass over the clip's largest buffer. Appending within the reserve allocates nothing.
  result.clip.frames.reserve(frame_count * joints);

  GraphInstance instance(graph);
  instance.set_timing(options.timing);
  Pose output(skeleton);
  Pose previous(skeleton);

  // Traces are sized before the frame loop: recording them allocates nothing per frame.
  for (int n : graph->schedule()) {
    const auto& outputs = graph->nodes()[n].descriptor().outputs;
    for (int o = 0; o < static_cast<int>(outputs.size()); ++o) {
      const PinType type = outputs[o].type;
      const int width = type == PinType::vec3 ? 3 : 1;
      if (type != PinType::float_ && type != PinType::bool_ && type != PinType::int_ && width == 1)
        continue;
      result.traces.push_back(OutputTrace{n, o, width, std::vector<float>(frame_count * width, 0.0f)});
    }
  }

  const auto start = std::chrono::steady_clock::now();
  for (std::size_t f = 0; f < frame_count; ++f) {
    FrameContext frame;
    frame.time = result.clip.times[f];
    frame.dt = f == 0 ? 0.0f : result.clip.times[f] - result.clip.times[f - 1];
    frame.frame = static_cast<std::int64_t>(f);
    frame.previous = f == 0 ? nullptr : &previous;
    instance.evaluate(frame, output);
    result.clip.frames.insert(result.clip.frames.end(), output.local.begin(), output.local.end());
    for (OutputTrace& trace : result.traces) {
      const PinValue v = instance.output_value(trace.node, trace.output);
      if (const float* x = std::get_if<float>(&v)) trace.values[f] = *x;
      else if (const bool* b = std::get_if<bool>(&v)) trace.values[f] = *b ? 1.0f : 0.0f;
      else if (const std::int32_t* i = std::get_if<std::int32_t>(&v)) trace.values[f] = float(*i);
      else if (const Vec3* p = std::get_if<Vec3>(&v))
        std::copy(p->data(), p->data() + 3, trace.values.begin() + f * 3);
    }
    previous.local = output.local;  // same sizes: no allocation
    previous.model = output.model;
    // Batches keep the shared counter's cache line from bouncing between threads every frame.
    if (options.frames_done && (f + 1) % 32 == 0) options.frames_done->fetch_add(32);
  }
  if (options.frames_done) options.frames_done->fetch_add(frame_count % 32);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  if (frame_count > 1) {
    // The source's first and last poses, to find the joints that loop.
    std::vector<Transform> first(skeleton.rest), last(skeleton.rest);
    SamplingCache cache;
    cache.reset(clip);
    sample(clip, skeleton, result.clip.times.front(), cache, first);
    sample(clip, skeleton, result.clip.times.back(), cache, last);
    Transform* baked_first = &result.clip.frames[0];
    Transform* baked_last = &result.clip.frames[(frame_count - 1) * joints];
    // A source that loops as a whole loops baked, whatever the graph did; one that travels (root
    // motion) keeps the graph's last frame except where only carried state drifted.
    bool source_loops = true;
    for (int j = 0; j < joints; ++j) source_loops = source_loops && same(first[j], last[j]);
    // A node that turns the loop into root motion (FootPlant's root_motion output) travels.
    for (int n : graph->schedule()) source_loops = source_loops && !graph->nodes()[n].node->travels();
    for (int j = 0; j < joints; ++j)
      if (same(first[j], last[j]) && (source_loops || drifted(baked_first[j], baked_last[j])))
        baked_last[j] = baked_first[j];
  }

  const auto diagnostics = instance.diagnostics();
  result.nodes.assign(diagnostics.begin(), diagnostics.end());
  return result;
}

std::optional<std::string> bake_too_large(const Clip& clip, float fps, int joints) {
  constexpr double max_transforms = double(1 << 26);
  const double frames = std::floor(static_cast<double>(clip.end) * fps) + 2.0;
  if (frames * std::max(joints, 1) <= max_transforms) return std::nullopt;
  char text[160];
  std::snprintf(text, sizeof text,
                "%g s at %g fps is %.4g frames of %d joints, more than a bake holds",
                static_cast<double>(clip.end), static_cast<double>(fps), frames, joints);
  return std::string(text);
}

}  // namespace ikg
