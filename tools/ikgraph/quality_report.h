// Motion-quality report of a bake: which feet, contacts and ground it measures on, the metrics of
// the source and the baked clip (issue 6), as JSON and as a short before/after table.
//
// Where the feet come from, in order: `--feet` (or a spec's "feet"); the graph's first live
// FootPlant node (its `feet` records; contacts are the runs of frames where its `contact_k` output
// is 1, the ground velocity its `ground_velocity` / `output_velocity` outputs); the legs guessed
// from the skeleton's shape. Without a FootPlant node, contacts are detected on the source clip and
// the ground velocity is estimated on each clip. Both clips are measured on the same contacts.
//
// The ground heights are measured against: the caller's surface, else the ground a live node of the
// graph reports (Node::ground(): the FootPlant node's first, else a Ground node's), else the
// FootPlant's plane parameters, else y = 0.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ikg/graph/baker.h"
#include "ikg/graph/graph_file.h"
#include "ikg/runtime/foot_contacts.h"
#include "ikg/runtime/ground.h"
#include "ikg/runtime/motion_metrics.h"

namespace ikg::cli {

struct ReportFoot {
  int ankle = -1;  // the contact point: skate and float are measured here
  int toe = -1;    // -1: none; tested for penetration with the ankle
  MetricsLeg leg;  // hip, knee, ankle for the over-extension ratio; hip -1 when the chain is short
};

// "foot_l:toe_l,foot_r:toe_r" (the toe optional), names looked up in the skeleton. `what` names
// the option or spec field in messages.
Result<std::vector<ReportFoot>> parse_feet(std::string_view text, const Skeleton& skeleton,
                                           const std::string& what);

struct QualityInput {
  const Skeleton* skeleton = nullptr;
  const GraphFile* graph_file = nullptr;  // for the FootPlant node's feet and ground; may be null
  const CompiledGraph* graph = nullptr;   // which nodes are live; may be null
  std::span<const OutputTrace> traces;    // BakeResult::traces of the bake
  std::span<const float> times;           // the baked frame times
  std::span<const Transform> source_frames;  // the source sampled at `times`, frame-major
  std::span<const Transform> baked_frames;   // the baked clip, frame-major
  std::vector<ReportFoot> feet;              // given feet (--feet); empty: FootPlant, else guessed
  std::string feet_label = "--feet";         // where given feet come from, for the report
  const Ground* surface = nullptr;      // the ground to measure on; null: the graph's (see above)
  std::string surface_label = "given";  // where `surface` comes from, for the report
};

// A foot's contact point per frame, for plots: height above the ground and horizontal speed in
// the clip's ground frame.
struct FootSeries {
  std::vector<float> source_height, baked_height;
  std::vector<float> source_speed, baked_speed;
};

struct QualityReport {
  std::string feet_from;      // "--feet", "FootPlant node \"plant\"", "guessed from the skeleton"
  std::string contacts_from;  // "FootPlant node \"plant\" contact_k", "detected on the source"
  std::string velocity_from;  // "FootPlant node ... ground_velocity / output_velocity", "estimated"
  std::string ground_from;    // the surface's node, the FootPlant's plane, or y = 0
  std::vector<ReportFoot> feet;
  std::vector<DetectedContact> contacts;  // a wrapping contact has last < first
  // Per contact, how it starts (clip seconds). A contact written in the graph begins later than
  // written where the source foot lands later (FootPlant holds it from the landing).
  struct ContactStart {
    float time = 0.0f;      // its first frame's
    float written = -1.0f;  // FootPlant's written_start_k there; -1: not written
    bool later = false;     // written, and it begins more than a frame after the written start
  };
  std::vector<ContactStart> starts;
  bool looping = false;
  MetricsGround source_ground, baked_ground;  // the same plane; velocities per clip
  // The surface heights were measured against (a copy), or none: the plane of source_ground.
  std::optional<Ground> surface;
  // The contact point's planted height per foot: its lowest height above the ground in the
  // source, the plane of source_ground (the ground the source was made on, also under a surface).
  // Float is measured above it (an ankle stands some centimetres above the sole).
  std::vector<float> planted_height;
  MotionMetrics source, baked;
  std::vector<FootSeries> series;  // per foot
};

Result<QualityReport> compute_quality_report(const QualityInput& input);

// A bake measured: the source sampled at the baked frame times, and the report.
struct MeasuredBake {
  std::vector<Transform> source_frames;
  QualityReport report;
};

// Samples `source` at the baked times and measures it against `baked.clip.frames` (the graph's
// skeleton; `file` is the graph's file, for its FootPlant node).
Result<MeasuredBake> measure_bake(const Clip& source, const CompiledGraph& graph,
                                  const GraphFile* file, const BakeResult& baked,
                                  std::vector<ReportFoot> feet, std::string feet_label = "--feet",
                                  const Ground* surface = nullptr);

// The metrics `ikgraph test` can bound and the report prints, by name (snake_case, as in the JSON).
struct MetricInfo {
  const char* name;
  const char* units;  // "m", "rad", "rad/s^2", "1"
  const char* label;  // for the table and the page
};
std::span<const MetricInfo> metric_list();
// The value of a named metric, or nullopt for an unknown name.
std::optional<double> metric_value(const MotionMetrics& metrics, std::string_view name);
// The largest skate of one contact, metres (0 without contacts).
float max_contact_skate(const MotionMetrics& metrics);

// The units a report shows lengths in. glTF's are metres, shown as millimetres; a skeleton whose
// rest pose spans more than `max_metres_extent` model units would be a character taller than a
// house in metres, so its model is taken to be in other units (the Fox is in cm) and lengths are
// shown in model units, labelled so. A rig scaled to metres by an ancestor node (an armature at
// 0.01 over joints in cm) is in metres: the skeleton holds every ancestor of the skin's joints.
// `bake --units` says what the model's unit is instead of judging it.
struct ReportUnits {
  static constexpr float max_metres_extent = 20.0f;
  bool metres = true;            // lengths convert to metres (judged, or given by --units)
  float extent = 0.0f;           // the rest pose's joint bounding box diagonal, model units
  double metres_per_unit = 1.0;  // 1 for m, 0.01 for cm, 0.001 for mm; 1 in model units
  double table_scale = 1000;     // the table's value per model unit
  std::string unit = "m";        // the model's unit: "m", "cm", "mm" or "model units"
  std::string length = "mm";     // the table's length label: "mm" or "units"
  std::string speed = "m/s";     // "m/s" or "units/s"
  bool given = false;            // by --units, not judged from the extent
};
// The --units values: the model's unit, or "auto" (judged as above).
inline constexpr const char* report_unit_names[] = {"auto", "m", "cm", "mm", "model"};
// `unit`: one of report_unit_names (anything else is "auto").
ReportUnits report_units(const Skeleton& skeleton, std::string_view unit = "auto");

// {"feet_from", "feet", "contacts", "ground", "source", "baked", ...}; joints by name; lengths in
// model units, "length_units" says which (`units.unit`: "m", "cm", "mm" or "model units").
nlohmann::ordered_json quality_json(const QualityReport& report, const Skeleton& skeleton,
                                    const ReportUnits& units);

// A few lines: metric, source, baked; preceded by a line on the feet, contacts and ground speed
// (and on the units, when the model is not in metres).
std::string quality_table(const QualityReport& report, const Skeleton& skeleton,
                          const ReportUnits& units);

}  // namespace ikg::cli
