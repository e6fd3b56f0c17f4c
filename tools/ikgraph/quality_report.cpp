#include "quality_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "ikg/graph/compiler.h"
#include "ikg/runtime/forward_kinematics.h"
#include "ikg/runtime/sampling.h"

namespace ikg::cli {
namespace {

using ojson = nlohmann::ordered_json;

constexpr MetricInfo metrics_table[] = {
    {"contacts", "1", "contacts"},
    {"total_skate", "m", "skate, total"},
    {"max_contact_skate", "m", "skate, max per contact"},
    {"max_penetration", "m", "penetration"},
    {"max_float", "m", "float while planted"},
    {"max_target_error", "m", "target error, max"},
    {"mean_target_error", "m", "target error, mean"},
    {"peak_angular_acceleration", "rad/s^2", "pops (peak angular accel.)"},
    {"mean_rotation_deviation", "rad", "deviation from source, mean"},
    {"max_rotation_deviation", "rad", "deviation from source, max"},
    {"max_leg_extension", "1", "leg extension"},
    {"max_bone_length_change", "1", "bone-length change"},
};

// The leg above an ankle: the guessed leg that ends there, else the two joints above it.
MetricsLeg leg_of(const Skeleton& skeleton, std::span<const GuessedLeg> guessed, int ankle) {
  for (const GuessedLeg& g : guessed)
    if (g.ankle == ankle) return MetricsLeg{g.hip, g.knee, g.ankle};
  MetricsLeg leg;
  leg.ankle = ankle;
  leg.knee = ankle >= 0 ? skeleton.parents[ankle] : -1;
  leg.hip = leg.knee >= 0 ? skeleton.parents[leg.knee] : -1;
  if (leg.hip < 0) leg.knee = -1;
  return leg;
}

const NodeField* field_of(const NodeSpec& node, std::string_view key) {
  for (const NodeField& f : node.fields)
    if (f.key == key) return &f;
  return nullptr;
}

// The graph's first live FootPlant node, or nullptr.
const NodeSpec* find_foot_plant(const QualityInput& in, int* compiled_index) {
  if (!in.graph_file || !in.graph) return nullptr;
  for (const NodeSpec& node : in.graph_file->nodes) {
    if (node.type != "FootPlant") continue;
    const int n = in.graph->find_node(node.id);
    if (n < 0 || !in.graph->nodes()[n].live()) continue;
    *compiled_index = n;
    return &node;
  }
  return nullptr;
}

// The trace of a node's named output, or nullptr (culled node, unknown output, unsupported type).
const OutputTrace* trace_of(const QualityInput& in, int node, std::string_view output) {
  const int o = in.graph->nodes()[node].descriptor().find_output(output);
  if (o < 0) return nullptr;
  for (const OutputTrace& t : in.traces)
    if (t.node == node && t.output == o) return &t;
  return nullptr;
}

// Runs of frames where a contact trace is 1; in a looping clip a run ending on the last frame and
// one starting on frame 0 are one contact (last < first).
std::vector<DetectedContact> runs(const OutputTrace& trace, int foot, int frames, bool looping) {
  std::vector<DetectedContact> out;
  for (int f = 0; f < frames; ++f) {
    if (trace.values[f] < 0.5f) continue;
    int last = f;
    while (last + 1 < frames && trace.values[last + 1] >= 0.5f) ++last;
    out.push_back(DetectedContact{foot, f, last});
    f = last;
  }
  if (looping && out.size() >= 2 && out.front().first == 0 && out.back().last == frames - 1) {
    out.front().first = out.back().first;
    out.pop_back();
    // Keep "sorted by first frame" for the merged contact's start at the end of the clip.
    std::rotate(out.begin(), out.begin() + 1, out.end());
  }
  return out;
}

float height_above(const MetricsGround& g, const Vec3& p) {
  return g.normal.normalized().dot(p) - g.height;
}

// Height above a surface below the ground-frame position at time t (as compute_motion_metrics
// measures it).
float height_above(const Ground& surface, const MetricsGround& g, const Vec3& p, float t) {
  Vec3 at = p - g.velocity * t;
  return p.y() - surface.height_at(at.x(), at.z());
}

// The first live node of the graph that reports a ground, FootPlant nodes first; -1 for none.
int find_ground_node(const QualityInput& in, int plant_index) {
  if (!in.graph) return -1;
  if (plant_index >= 0 && in.graph->nodes()[plant_index].node->ground()) return plant_index;
  for (int n = 0; n < static_cast<int>(in.graph->nodes().size()); ++n) {
    const CompiledNode& node = in.graph->nodes()[n];
    if (node.live() && node.node->ground()) return n;
  }
  return -1;
}

std::string describe(const Ground& g) {
  if (const Heightfield* h = g.grid())
    return "heightfield " + std::to_string(h->width) + " x " + std::to_string(h->height);
  return "plane";
}

std::vector<Vec3> joint_positions(const Skeleton& skeleton, std::span<const Transform> frames,
                                  int joint) {
  const int joints = skeleton.joint_count();
  const std::size_t n = frames.size() / joints;
  std::vector<Vec3> out(n);
  std::vector<Mat4> model(joints);
  for (std::size_t f = 0; f < n; ++f) {
    local_to_model(skeleton, frames.subspan(f * joints, joints), model);
    out[f] = model[joint].block<3, 1>(0, 3);
  }
  return out;
}

// Horizontal speed of a point in the ground frame, by central differences (one-sided at the ends
// of a clip that does not loop; across the seam of one that does).
std::vector<float> ground_speeds(std::span<const Vec3> p, std::span<const float> t,
                                 const MetricsGround& g, bool looping, const Vec3& travel) {
  const int n = static_cast<int>(p.size());
  std::vector<float> out(n, 0.0f);
  if (n < 2) return out;
  const Vec3 normal = g.normal.normalized();
  const Vec3 v = g.velocity - normal * normal.dot(g.velocity);
  auto speed = [&](int a, int b, float dt, const Vec3& shift) {
    Vec3 d = (p[b] + shift - p[a]) / dt - v;
    d -= normal * normal.dot(d);
    return d.norm();
  };
  for (int f = 0; f < n; ++f) {
    if (looping && n >= 3 && (f == 0 || f == n - 1)) {
      // Frames 0 and n-1 are one pose: its neighbours are n-2 and 1, one period apart in time.
      const float dt = (t[1] - t[0]) + (t[n - 1] - t[n - 2]);
      // Frame 1 of the next loop stands one loop's travel further (root motion).
      out[f] = speed(n - 2, 1, dt, travel);
      continue;
    }
    const int a = std::max(f - 1, 0), b = std::min(f + 1, n - 1);
    out[f] = speed(a, b, t[b] - t[a], Vec3::Zero());
  }
  return out;
}

std::string joint_name(const Skeleton& s, int j) {
  return j >= 0 ? s.names[j] : std::string();
}

ojson vec3_json(const Vec3& v) {
  return ojson::array({v.x(), v.y(), v.z()});
}

ojson metrics_json(const MotionMetrics& m, const Skeleton& s) {
  ojson j = ojson::object();
  j["contacts"] = m.contacts.size();
  j["total_skate"] = m.total_skate;
  j["max_contact_skate"] = max_contact_skate(m);
  j["max_penetration"] = m.max_penetration;
  j["max_penetration_frame"] = m.max_penetration_frame;
  j["max_float"] = m.max_float;
  j["max_target_error"] = m.max_target_error;
  j["mean_target_error"] = m.mean_target_error;
  j["peak_angular_acceleration"] = m.peak_angular_acceleration;
  j["peak_acceleration_joint"] = joint_name(s, m.peak_acceleration_joint);
  j["peak_acceleration_frame"] = m.peak_acceleration_frame;
  j["mean_rotation_deviation"] = m.mean_rotation_deviation;
  j["max_rotation_deviation"] = m.max_rotation_deviation;
  j["max_leg_extension"] = m.max_leg_extension;
  j["max_leg_extension_frame"] = m.max_leg_extension_frame;
  j["max_bone_length_change"] = m.max_bone_length_change;
  j["max_bone_length_change_joint"] = joint_name(s, m.max_bone_length_change_joint);
  return j;
}

std::string format(const char* f, double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, f, v);
  return buffer;
}

// A metric's value for the table, in the unit an animator reads it in.
std::string table_value(const MetricInfo& m, double v, const ReportUnits& u) {
  const std::string units = m.units;
  if (units == "m") return format(u.metres ? "%.2f" : "%.3f", v * u.table_scale) + " " + u.length;
  if (units == "rad") return format("%.2f deg", v * 180.0 / 3.14159265358979323846);
  if (units == "rad/s^2") return format("%.1f rad/s2", v);
  if (std::string(m.name) == "max_bone_length_change") return format("%.3f %%", v * 100.0);
  if (std::string(m.name) == "contacts") return format("%.0f", v);
  return format("%.3f", v);
}

}  // namespace

Result<std::vector<ReportFoot>> parse_feet(std::string_view text, const Skeleton& skeleton,
                                           const std::string& what) {
  std::vector<ReportFoot> feet;
  const std::vector<GuessedLeg> guessed = guess_legs(skeleton);
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find(',', start);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view item = text.substr(start, end - start);
    const std::size_t colon = item.find(':');
    const std::string ankle(item.substr(0, colon));
    const std::string toe(colon == std::string_view::npos ? std::string_view()
                                                          : item.substr(colon + 1));
    if (ankle.empty() || (colon != std::string_view::npos && toe.empty()))
      return Error{what + ": \"" + std::string(item) + "\": expected ANKLE or ANKLE:TOE"};
    ReportFoot foot;
    foot.ankle = skeleton.find(ankle);
    if (foot.ankle < 0) return Error{what + ": \"" + ankle + "\" not in the skeleton"};
    if (!toe.empty()) {
      foot.toe = skeleton.find(toe);
      if (foot.toe < 0) return Error{what + ": \"" + toe + "\" not in the skeleton"};
      if (foot.toe == foot.ankle || !skeleton.is_ancestor(foot.ankle, foot.toe))
        return Error{what + ": \"" + toe + "\" is not below the ankle \"" + ankle + "\""};
    }
    for (const ReportFoot& other : feet)
      if (other.ankle == foot.ankle) return Error{what + ": \"" + ankle + "\" is given twice"};
    foot.leg = leg_of(skeleton, guessed, foot.ankle);
    feet.push_back(foot);
    start = end + 1;
  }
  return feet;
}

std::span<const MetricInfo> metric_list() {
  return metrics_table;
}

float max_contact_skate(const MotionMetrics& m) {
  float worst = 0.0f;
  for (const ContactMetrics& c : m.contacts) worst = std::max(worst, c.skate);
  return worst;
}

std::optional<double> metric_value(const MotionMetrics& m, std::string_view name) {
  if (name == "contacts") return double(m.contacts.size());
  if (name == "total_skate") return m.total_skate;
  if (name == "max_contact_skate") return max_contact_skate(m);
  if (name == "max_penetration") return m.max_penetration;
  if (name == "max_float") return m.max_float;
  if (name == "max_target_error") return m.max_target_error;
  if (name == "mean_target_error") return m.mean_target_error;
  if (name == "peak_angular_acceleration") return m.peak_angular_acceleration;
  if (name == "mean_rotation_deviation") return m.mean_rotation_deviation;
  if (name == "max_rotation_deviation") return m.max_rotation_deviation;
  if (name == "max_leg_extension") return m.max_leg_extension;
  if (name == "max_bone_length_change") return m.max_bone_length_change;
  return std::nullopt;
}

Result<QualityReport> compute_quality_report(const QualityInput& in) {
  const Skeleton& skeleton = *in.skeleton;
  const int joints = skeleton.joint_count();
  const int frames = static_cast<int>(in.times.size());
  if (frames < 2 || in.source_frames.size() != std::size_t(frames) * joints ||
      in.baked_frames.size() != in.source_frames.size())
    return Error{"quality report: needs at least 2 frames of source and baked poses"};

  QualityReport r;
  const std::vector<GuessedLeg> guessed = guess_legs(skeleton);

  int plant_index = -1;
  const NodeSpec* plant = find_foot_plant(in, &plant_index);
  const std::string plant_name = plant ? "FootPlant node \"" + plant->id + "\"" : std::string();

  // Feet.
  if (!in.feet.empty()) {
    r.feet = in.feet;
    r.feet_from = in.feet_label;
  } else if (plant) {
    if (const NodeField* f = field_of(*plant, "feet"); f && !f->link) {
      const auto records = nlohmann::json::parse(f->literal, nullptr, false);
      if (records.is_array())
        for (const auto& record : records) {
          if (!record.is_object() || !record.contains("bone") || !record["bone"].is_string())
            continue;  // the compiler has reported it
          ReportFoot foot;
          foot.ankle = skeleton.find(record["bone"].get<std::string>());
          if (record.contains("toe") && record["toe"].is_string())
            foot.toe = skeleton.find(record["toe"].get<std::string>());
          if (foot.ankle < 0) continue;
          foot.leg = leg_of(skeleton, guessed, foot.ankle);
          // The record may name the leg's joints (FootPlant: knee default the ankle's parent,
          // hip the knee's).
          if (record.contains("knee") && record["knee"].is_string()) {
            foot.leg.knee = skeleton.find(record["knee"].get<std::string>());
            foot.leg.hip = foot.leg.knee >= 0 ? skeleton.parents[foot.leg.knee] : -1;
          }
          if (record.contains("hip") && record["hip"].is_string())
            foot.leg.hip = skeleton.find(record["hip"].get<std::string>());
          if (foot.leg.hip < 0 || foot.leg.knee < 0) foot.leg.hip = foot.leg.knee = -1;
          r.feet.push_back(foot);
        }
    }
    r.feet_from = plant_name;
  }
  if (r.feet.empty() && in.feet.empty()) {
    for (const GuessedLeg& g : guessed)
      r.feet.push_back(ReportFoot{g.ankle, g.toe, MetricsLeg{g.hip, g.knee, g.ankle}});
    r.feet_from = "guessed from the skeleton";
  }
  const int feet_count = static_cast<int>(r.feet.size());

  // Ground: the FootPlant's plane (its ground_ parameters), else y = 0; heights are measured
  // against a surface when the caller or the graph has one.
  MetricsGround ground;
  r.ground_from = plant ? plant_name + " ground plane" : "the plane y = 0";
  if (in.surface) {
    r.surface = *in.surface;
    r.ground_from = in.surface_label + " " + describe(*in.surface);
  } else if (const int n = find_ground_node(in, plant_index); n >= 0) {
    const CompiledNode& node = in.graph->nodes()[n];
    r.surface = *node.node->ground();
    r.ground_from = node.descriptor().type + " node \"" + node.id + "\" " + describe(*r.surface);
  }
  if (plant) {
    if (const NodeField* f = field_of(*plant, "ground");
        !r.surface && f && f->literal == "\"heightfield\"")
      r.ground_from =
          plant_name + " heightfield: measured against the plane of ground_height instead";
    if (const NodeField* f = field_of(*plant, "ground_height"); f && !f->link) {
      const auto v = nlohmann::json::parse(f->literal, nullptr, false);
      if (v.is_number()) ground.height = v.get<float>();
    }
    if (const NodeField* f = field_of(*plant, "ground_normal"); f && !f->link) {
      const auto v = nlohmann::json::parse(f->literal, nullptr, false);
      if (v.is_array() && v.size() == 3 && v[0].is_number() && v[1].is_number() &&
          v[2].is_number()) {
        const Vec3 n(v[0].get<float>(), v[1].get<float>(), v[2].get<float>());
        if (n.norm() > 1e-6f) ground.normal = n.normalized();
      }
    }
  }

  std::vector<MetricsFoot> metric_feet;
  for (const ReportFoot& foot : r.feet) {
    MetricsFoot mf;
    mf.points.push_back(BonePoint{foot.ankle, Vec3::Zero()});
    if (foot.toe >= 0) mf.points.push_back(BonePoint{foot.toe, Vec3::Zero()});
    metric_feet.push_back(std::move(mf));
  }
  // The seam as FootPlant plans it: a root-motion loop counts on a ground one travel leaves the
  // same.
  const Ground plane = Ground::check_plane_normal(ground.normal)
                           ? Ground::plane(ground.height, ground.normal)
                           : Ground::plane(ground.height, Vec3::UnitY());
  const ClipLoop loop = clip_loop(skeleton, in.source_frames, r.surface ? &*r.surface : &plane);
  r.looping = loop.looping;
  ContactDetectionInput detect;
  detect.skeleton = &skeleton;
  detect.times = in.times;
  detect.looping = r.looping;
  detect.loop_travel = loop.travel;
  detect.ground = ground;
  detect.feet = metric_feet;

  // Ground velocity per clip.
  r.source_ground = ground;
  r.baked_ground = ground;
  const OutputTrace* source_velocity =
      plant ? trace_of(in, plant_index, "ground_velocity") : nullptr;
  const OutputTrace* baked_velocity =
      plant ? trace_of(in, plant_index, "output_velocity") : nullptr;
  if (source_velocity && baked_velocity && source_velocity->width == 3 &&
      baked_velocity->width == 3) {
    // Constant over the clip by the node's contract: frame 0 stands for all.
    r.source_ground.velocity =
        Vec3(source_velocity->values[0], source_velocity->values[1], source_velocity->values[2]);
    r.baked_ground.velocity =
        Vec3(baked_velocity->values[0], baked_velocity->values[1], baked_velocity->values[2]);
    r.velocity_from = plant_name + " ground_velocity / output_velocity";
  } else if (feet_count > 0) {
    detect.frames = in.source_frames;
    auto vs = estimate_ground_velocity(detect);
    if (!vs) return vs.error();
    detect.frames = in.baked_frames;
    auto vb = estimate_ground_velocity(detect);
    if (!vb) return vb.error();
    r.source_ground.velocity = *vs;
    r.baked_ground.velocity = *vb;
    r.velocity_from = "estimated from the stance feet of each clip";
  } else {
    r.velocity_from = "no feet: zero";
  }

  // Contacts: the FootPlant's when it traces every foot, else detected on the source.
  bool traced = plant && feet_count > 0 && feet_count <= 4;
  std::vector<const OutputTrace*> contact_traces;
  for (int k = 0; traced && k < feet_count; ++k) {
    const OutputTrace* t = trace_of(in, plant_index, "contact_" + std::to_string(k + 1));
    traced = t && t->width == 1;
    contact_traces.push_back(t);
  }
  if (traced) {
    for (int k = 0; k < feet_count; ++k) {
      auto c = runs(*contact_traces[k], k, frames, r.looping);
      const OutputTrace* written =
          trace_of(in, plant_index, "written_start_" + std::to_string(k + 1));
      for (const DetectedContact& d : c) {
        QualityReport::ContactStart start;
        start.time = in.times[static_cast<std::size_t>(d.first)];
        if (written && written->width == 1)
          start.written = written->values[static_cast<std::size_t>(d.first)];
        // Held from a later frame than the first at or after the written start; in a loop the
        // landing may lie past the seam, one period on. The first frame has none before it.
        float after = start.time - start.written;
        if (after < 0.0f && r.looping) after += in.times.back() - in.times.front();
        start.later = start.written >= 0.0f && d.first > 0 &&
                      after > start.time - in.times[static_cast<std::size_t>(d.first - 1)];
        r.starts.push_back(start);
      }
      r.contacts.insert(r.contacts.end(), c.begin(), c.end());
    }
    r.contacts_from = plant_name + " contact_k";
  } else if (feet_count > 0) {
    detect.frames = in.source_frames;
    detect.ground = r.source_ground;
    auto c = detect_foot_contacts(detect);
    if (!c) return c.error();
    r.contacts = std::move(*c);
    for (const DetectedContact& d : r.contacts)
      r.starts.push_back({.time = in.times[static_cast<std::size_t>(d.first)]});
    r.contacts_from = "detected on the source";
  } else {
    r.contacts_from = "no feet";
  }

  // Targets: where the FootPlant holds each planted foot (frames without a full plant: no goal).
  std::vector<MetricsTarget> targets;
  if (traced) {
    for (int k = 0; k < feet_count; ++k) {
      const OutputTrace* t = trace_of(in, plant_index, "target_" + std::to_string(k + 1));
      if (!t || t->width != 3) continue;
      MetricsTarget target;
      target.point = BonePoint{r.feet[k].ankle, Vec3::Zero()};
      const float nan = std::numeric_limits<float>::quiet_NaN();
      for (int f = 0; f < frames; ++f)
        target.positions.push_back(
            contact_traces[k]->values[f] >= 0.5f
                ? Vec3(t->values[3 * f], t->values[3 * f + 1], t->values[3 * f + 2])
                : Vec3(nan, nan, nan));
      targets.push_back(std::move(target));
    }
  }

  MotionMetricsInput m;
  m.skeleton = &skeleton;
  m.times = in.times;
  m.looping = r.looping;
  m.feet = metric_feet;
  m.contacts = metrics_contacts(r.contacts, frames);
  for (const ReportFoot& foot : r.feet)
    if (foot.leg.hip >= 0) m.legs.push_back(foot.leg);
  m.targets = targets;
  m.surface = r.surface ? &*r.surface : nullptr;

  m.frames = in.source_frames;
  m.ground = r.source_ground;
  auto source = compute_motion_metrics(m);
  if (!source) return source.error();
  m.frames = in.baked_frames;
  m.source_frames = in.source_frames;
  m.ground = r.baked_ground;
  auto baked = compute_motion_metrics(m);
  if (!baked) return baked.error();
  r.source = std::move(*source);
  r.baked = std::move(*baked);

  // Series and float. The contact point's planted height is its lowest in the source; float is
  // the height above that while planted (the metrics' own float counts the ankle's height).
  for (int k = 0; k < feet_count; ++k) {
    const std::vector<Vec3> sp = joint_positions(skeleton, in.source_frames, r.feet[k].ankle);
    const std::vector<Vec3> bp = joint_positions(skeleton, in.baked_frames, r.feet[k].ankle);
    FootSeries s;
    float planted = std::numeric_limits<float>::max();
    for (int f = 0; f < frames; ++f) {
      const float flat = height_above(ground, sp[f]);
      planted = std::min(planted, flat);
      if (r.surface) {
        const float t = in.times[f] - in.times[0];
        s.source_height.push_back(height_above(*r.surface, r.source_ground, sp[f], t));
        s.baked_height.push_back(height_above(*r.surface, r.baked_ground, bp[f], t));
      } else {
        s.source_height.push_back(flat);
        s.baked_height.push_back(height_above(ground, bp[f]));
      }
    }
    s.source_speed = ground_speeds(sp, in.times, r.source_ground, r.looping, loop.travel);
    s.baked_speed = ground_speeds(bp, in.times, r.baked_ground, r.looping, loop.travel);
    r.planted_height.push_back(planted);
    r.series.push_back(std::move(s));
  }
  auto planted_float = [&](MotionMetrics& metrics, bool baked_clip) {
    metrics.max_float = 0.0f;
    for (ContactMetrics& c : metrics.contacts) {
      const FootSeries& s = r.series[c.foot];
      const std::vector<float>& h = baked_clip ? s.baked_height : s.source_height;
      float worst = 0.0f;
      for (int f = c.first;; f = (f + 1) % frames) {
        worst = std::max(worst, h[f] - r.planted_height[c.foot]);
        if (f == c.last) break;
      }
      c.max_float = worst;
      metrics.max_float = std::max(metrics.max_float, worst);
    }
  };
  planted_float(r.source, false);
  planted_float(r.baked, true);
  return r;
}

Result<MeasuredBake> measure_bake(const Clip& source, const CompiledGraph& graph,
                                  const GraphFile* file, const BakeResult& baked,
                                  std::vector<ReportFoot> feet, std::string feet_label,
                                  const Ground* surface) {
  const Skeleton& skeleton = graph.skeleton();
  const int joints = skeleton.joint_count();
  const std::vector<float>& times = baked.clip.times;
  MeasuredBake out;
  for (std::size_t f = 0; f < times.size(); ++f)
    out.source_frames.insert(out.source_frames.end(), skeleton.rest.begin(), skeleton.rest.end());
  SamplingCache cache;
  cache.reset(source);
  for (std::size_t f = 0; f < times.size(); ++f)
    sample(source, skeleton, times[f], cache,
           std::span(out.source_frames).subspan(f * joints, joints));
  QualityInput in;
  in.skeleton = &skeleton;
  in.graph_file = file;
  in.graph = &graph;
  in.traces = baked.traces;
  in.times = times;
  in.source_frames = out.source_frames;
  in.baked_frames = baked.clip.frames;
  in.feet = std::move(feet);
  in.feet_label = std::move(feet_label);
  in.surface = surface;
  auto report = compute_quality_report(in);
  if (!report) return report.error();
  out.report = std::move(*report);
  return out;
}

ReportUnits report_units(const Skeleton& skeleton, std::string_view unit) {
  ReportUnits u;
  std::vector<Mat4> model(skeleton.joint_count());
  local_to_model(skeleton, skeleton.rest, model);
  Vec3 lo = Vec3::Constant(std::numeric_limits<float>::max()), hi = -lo;
  for (const Mat4& m : model) {
    const Vec3 p = m.block<3, 1>(0, 3);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  u.extent = model.empty() || !(hi - lo).allFinite() ? 0.0f : (hi - lo).norm();
  for (const auto& [name, metres_per_unit] : {std::pair{"m", 1.0}, {"cm", 0.01}, {"mm", 0.001}})
    if (unit == name) {
      u.given = true;
      u.unit = name;
      u.metres_per_unit = metres_per_unit;
      u.table_scale = 1000.0 * metres_per_unit;
      return u;
    }
  u.given = unit == "model";
  if (u.given || u.extent > ReportUnits::max_metres_extent) {
    u.metres = false;
    u.unit = "model units";
    u.table_scale = 1.0;
    u.length = "units";
    u.speed = "units/s";
  }
  return u;
}

ojson quality_json(const QualityReport& r, const Skeleton& s, const ReportUnits& units) {
  ojson j = ojson::object();
  j["feet_from"] = r.feet_from;
  j["contacts_from"] = r.contacts_from;
  j["velocity_from"] = r.velocity_from;
  ojson feet = ojson::array();
  for (std::size_t k = 0; k < r.feet.size(); ++k) {
    const ReportFoot& f = r.feet[k];
    ojson foot = {{"ankle", joint_name(s, f.ankle)}};
    if (f.toe >= 0) foot["toe"] = joint_name(s, f.toe);
    if (f.leg.hip >= 0) foot["leg"] = {joint_name(s, f.leg.hip), joint_name(s, f.leg.knee)};
    if (k < r.planted_height.size()) foot["planted_height"] = r.planted_height[k];
    feet.push_back(std::move(foot));
  }
  j["feet"] = std::move(feet);
  j["looping"] = r.looping;
  j["length_units"] = units.unit;
  j["ground"] = {{"from", r.ground_from},
                 {"height", r.source_ground.height},
                 {"normal", vec3_json(r.source_ground.normal)}};
  if (r.surface) {
    ojson surface = {{"kind", r.surface->grid() ? "heightfield" : "plane"}};
    if (const Heightfield* h = r.surface->grid()) {
      surface["width"] = h->width;
      surface["height"] = h->height;
      surface["origin"] = {h->origin.x(), h->origin.y()};
      surface["size"] = {h->size.x(), h->size.y()};
      surface["scale"] = h->scale;
      surface["offset"] = h->offset;
    } else {
      surface["height"] = r.surface->height_at(0.0f, 0.0f);
      surface["normal"] = vec3_json(r.surface->normal_at(0.0f, 0.0f));
    }
    j["ground"]["surface"] = std::move(surface);
  }
  j["ground_velocity"] = {{"source", vec3_json(r.source_ground.velocity)},
                          {"baked", vec3_json(r.baked_ground.velocity)},
                          {"source_speed", r.source_ground.velocity.norm()},
                          {"baked_speed", r.baked_ground.velocity.norm()}};
  ojson contacts = ojson::array();
  for (std::size_t i = 0; i < r.source.contacts.size() && i < r.baked.contacts.size(); ++i) {
    const ContactMetrics& a = r.source.contacts[i];
    const ContactMetrics& b = r.baked.contacts[i];
    ojson contact = {{"foot", joint_name(s, r.feet[a.foot].ankle)},
                     {"first", a.first},
                     {"last", a.last},
                     {"source_skate", a.skate},
                     {"baked_skate", b.skate},
                     {"source_float", a.max_float},
                     {"baked_float", b.max_float}};
    // Written in the graph: what was written, and when the foot is held from.
    if (i < r.starts.size() && r.starts[i].written >= 0.0f) {
      contact["written_start"] = r.starts[i].written;
      contact["held_from"] = r.starts[i].time;
    }
    contacts.push_back(std::move(contact));
  }
  j["contacts"] = std::move(contacts);
  j["source"] = metrics_json(r.source, s);
  j["baked"] = metrics_json(r.baked, s);
  return j;
}

std::string quality_table(const QualityReport& r, const Skeleton& s, const ReportUnits& units) {
  // Speeds in m/s when the model's unit is known: metres_per_unit is 1 in model units.
  const double speed_scale = units.metres_per_unit;
  std::string feet;
  for (const ReportFoot& f : r.feet) feet += (feet.empty() ? "" : ", ") + s.names[f.ankle];
  std::string out =
      "  feet " + (feet.empty() ? std::string("none") : feet) + " (" + r.feet_from + "); " +
      std::to_string(r.contacts.size()) + " contacts (" + r.contacts_from + "); ground speed " +
      format("%.3f", speed_scale * r.source_ground.velocity.norm()) + " " + units.speed +
      " source, " + format("%.3f", speed_scale * r.baked_ground.velocity.norm()) + " " +
      units.speed + " baked" + (r.surface ? "; ground: " + r.ground_from : std::string()) + "\n";
  if (!units.metres)
    out += units.given
               ? std::string("  lengths in model units (--units model)\n")
               : "  lengths in model units: the skeleton spans " + format("%.1f", units.extent) +
                     " units at rest, too large for metres (--units gives the unit)\n";
  else if (units.unit != "m")
    out += "  the model in " + units.unit + " (--units " + units.unit + "): lengths shown in mm\n";
  std::string later;
  for (std::size_t i = 0; i < r.starts.size() && i < r.contacts.size(); ++i)
    if (r.starts[i].later)
      later += (later.empty() ? "" : ", ") + s.names[r.feet[r.contacts[i].foot].ankle] + " " +
               format("%.3f", r.starts[i].written) + " -> " + format("%.3f", r.starts[i].time) +
               " s";
  if (!later.empty())
    out += "  written contacts held from where the source foot lands: " + later + "\n";
  char line[160];
  std::snprintf(line, sizeof line, "  %-30s %16s %16s\n", "metric", "source", "baked");
  out += line;
  for (const MetricInfo& m : metric_list()) {
    const std::string name = m.name;
    // Target error only means something where a node sets targets; deviation is 0 for the source.
    if ((name == "max_target_error" || name == "mean_target_error") &&
        r.source.max_target_error == 0 && r.baked.max_target_error == 0)
      continue;
    if (name == "contacts" || name == "mean_target_error") continue;
    std::snprintf(line, sizeof line, "  %-30s %16s %16s\n", m.label,
                  table_value(m, *metric_value(r.source, name), units).c_str(),
                  table_value(m, *metric_value(r.baked, name), units).c_str());
    out += line;
  }
  return out;
}

}  // namespace ikg::cli
