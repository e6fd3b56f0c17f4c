#include "ikg/runtime/clip.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <unordered_map>

#include "ikg/runtime/skeleton.h"

namespace ikg {

const char* to_string(Interpolation interpolation) {
  switch (interpolation) {
    case Interpolation::step:
      return "STEP";
    case Interpolation::linear:
      return "LINEAR";
    case Interpolation::cubic_spline:
      return "CUBICSPLINE";
  }
  return "?";
}

const char* to_string(TrackPath path) {
  switch (path) {
    case TrackPath::translation:
      return "translation";
    case TrackPath::rotation:
      return "rotation";
    case TrackPath::scale:
      return "scale";
  }
  return "?";
}

Clip bind(const Clip& clip, const Skeleton& skeleton) {
  std::unordered_map<int, int> joint_of_node;
  for (int j = 0; j < static_cast<int>(skeleton.gltf_node.size()); ++j)
    joint_of_node.emplace(skeleton.gltf_node[static_cast<std::size_t>(j)], j);

  Clip bound;
  bound.name = clip.name;
  bound.gltf_animation = clip.gltf_animation;
  bound.start = clip.start;
  bound.end = clip.end;

  // Only the timelines the kept tracks use: playback advances every timeline each frame.
  std::vector<int> timeline_map(clip.timelines.size(), -1);
  for (const Track& track : clip.tracks) {
    const auto it = joint_of_node.find(track.node);
    if (it == joint_of_node.end()) continue;
    assert(track.timeline >= 0 && track.timeline < static_cast<int>(clip.timelines.size()));
    int& mapped = timeline_map[static_cast<std::size_t>(track.timeline)];
    if (mapped < 0) {
      mapped = static_cast<int>(bound.timelines.size());
      bound.timelines.push_back(clip.timelines[static_cast<std::size_t>(track.timeline)]);
    }
    Track& t = bound.tracks.emplace_back(track);
    t.joint = it->second;
    t.timeline = mapped;
  }
  prepare(bound);
  return bound;
}

float key_rate(const Clip& clip) {
  std::vector<double> intervals;
  for (const std::vector<float>& times : clip.timelines)
    for (std::size_t k = 1; k < times.size(); ++k)
      intervals.push_back(static_cast<double>(times[k]) - times[k - 1]);
  if (intervals.empty()) return 30.0f;

  // The most common interval, with float key times: group intervals equal to within 0.1%.
  std::sort(intervals.begin(), intervals.end());
  std::size_t best_begin = 0, best_count = 0;
  for (std::size_t begin = 0; begin < intervals.size();) {
    std::size_t end = begin + 1;
    while (end < intervals.size() && intervals[end] <= intervals[begin] * 1.001) ++end;
    if (end - begin > best_count) {
      best_begin = begin;
      best_count = end - begin;
    }
    begin = end;
  }
  double mean = 0.0;
  for (std::size_t i = best_begin; i < best_begin + best_count; ++i) mean += intervals[i];
  mean /= static_cast<double>(best_count);
  if (!(mean > 0.0)) return 30.0f;
  const double rate = 1.0 / mean;
  const double whole = std::round(rate);
  if (whole >= 1.0 && std::abs(rate - whole) <= 0.01 * whole) return static_cast<float>(whole);
  return static_cast<float>(rate);
}

// A rate that is not positive and finite gives {0, end} (a still clip {0}), never NaN times; so
// does any rate below 1 / end, however tiny: callers that take rates from users check them first
// (the CLI's check_fps). Precondition (asserted): end * fps below 2^32, as the times are allocated
// here.
std::vector<float> frame_times(const Clip& clip, float fps) {
  const double end = clip.end > 0.0f ? clip.end : 0.0;
  // Not an assert: a bad rate has a safe answer, and this runs once per bake, not per frame.
  if (!(fps > 0.0f) || !std::isfinite(fps) || end == 0.0) {
    return end == 0.0 ? std::vector<float>{0.0f} : std::vector<float>{0.0f, clip.end};
  }
  const double step = 1.0 / fps;
  // A last regular frame this close to the end is the end frame: no near-duplicate pair.
  const double epsilon = 1e-3 * step;
  constexpr double max_frames = 4294967296.0;
  const double count = std::floor(end * fps + 1e-3);
  assert(count < max_frames && "frame_times: the caller bounds end * fps (check_frame_budget)");
  // Capped: a broken precondition must not also be an undefined conversion to size_t.
  const auto regular = static_cast<std::size_t>(std::min(count, max_frames));
  std::vector<float> times;
  times.reserve(regular + 2);
  times.push_back(0.0f);
  for (std::size_t i = 1; i <= regular; ++i) {
    const double t = static_cast<double>(i) * step;
    if (t > end - epsilon) break;
    times.push_back(static_cast<float>(t));
  }
  // Long clips: a frame that rounds onto the end in float is the end frame.
  if (times.size() > 1 && times.back() >= clip.end) times.pop_back();
  times.push_back(clip.end);
  return times;
}

}  // namespace ikg
