// Key reduction for `ikgraph bake --reduce TOL [--reduce-contacts TOL]`: a baked clip's keys
// thinned within a joint tolerance, and a tighter one at the feet during their contacts.
//
// The contacts are the quality report's (quality_report.h: the FootPlant node's contact_k traces,
// else detected on the source with the feet given or guessed), at the ankle and the toe of each
// foot, so that a reduced clip and its report speak of the same planted frames.
#pragma once

#include <chrono>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ikg/graph/baker.h"
#include "ikg/graph/graph_file.h"
#include "ikg/runtime/key_reduction.h"
#include "quality_report.h"

namespace ikg::cli {

// The contact tolerance when --reduce-contacts is not given: a tenth of the joint tolerance.
constexpr float default_contact_share = 0.1f;

// A tolerance option's value in metres: a finite number >= 0. The error names the option.
Result<float> parse_tolerance(const std::string& text, const std::string& option);

struct ReduceTolerances {
  float joint = 0.0f;
  float contact = 0.0f;
};

// --reduce TOL and --reduce-contacts TOL (null: not given; the contact tolerance defaults to
// default_contact_share × TOL, and needs --reduce).
Result<ReduceTolerances> parse_reduce_options(const std::string* reduce,
                                              const std::string* reduce_contacts);

struct ReducedBake {
  float joint_tolerance = 0.0f;
  float contact_tolerance = 0.0f;
  std::size_t keys_before = 0;         // keys write_gltf writes without reduction
  std::size_t keys_after = 0;          // and with it
  KeyReduction reduction;              // kept frames and the errors measured
  std::size_t contacts = 0;            // contact intervals held (ankle and toe count once per foot)
  std::vector<ReductionContact> held;  // per contact, its ankle and its toe
  std::string contacts_from;
  double milliseconds = 0.0;
};

// Chooses the kept keys of `baked.clip` (sets its kept_keys). `feet` as for measure_bake().
Result<ReducedBake> reduce_bake(const Clip& source, const CompiledGraph& graph,
                                const GraphFile* file, BakeResult& baked,
                                std::vector<ReportFoot> feet, ReduceTolerances tolerances);

// {"joint_tolerance", "contact_tolerance", "joint_error", "contact_error", "contacts",
// "contacts_from", "held": [{"joint", "first", "last"}], "milliseconds"}; metres, milliseconds.
nlohmann::ordered_json reduction_json(const ReducedBake& reduced, const Skeleton& skeleton);

}  // namespace ikg::cli
