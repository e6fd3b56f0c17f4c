#include "reduce.h"

#include <charconv>
#include <cmath>
#include <system_error>

#include "ikg/runtime/gltf.h"

namespace ikg::cli {

Result<float> parse_tolerance(const std::string& text, const std::string& option) {
  float value = 0.0f;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end || !std::isfinite(value) || value < 0.0f)
    return Error{option + ": \"" + text + "\" is not a tolerance (a finite distance >= 0, metres)"};
  return value;
}

Result<ReduceTolerances> parse_reduce_options(const std::string* reduce,
                                              const std::string* reduce_contacts) {
  if (!reduce) return Error{"--reduce-contacts: needs --reduce TOL (the joint tolerance)"};
  auto joint = parse_tolerance(*reduce, "--reduce");
  if (!joint) return joint.error();
  ReduceTolerances t{*joint, *joint * default_contact_share};
  if (reduce_contacts) {
    auto contact = parse_tolerance(*reduce_contacts, "--reduce-contacts");
    if (!contact) return contact.error();
    t.contact = *contact;
  }
  return t;
}

Result<ReducedBake> reduce_bake(const Clip& source, const CompiledGraph& graph,
                                const GraphFile* file, BakeResult& baked,
                                std::vector<ReportFoot> feet, ReduceTolerances tolerances) {
  const float joint_tolerance = tolerances.joint, contact_tolerance = tolerances.contact;
  auto measured = measure_bake(source, graph, file, baked, std::move(feet));
  if (!measured) return measured.error();
  const QualityReport& quality = measured->report;
  ReducedBake out;
  out.joint_tolerance = joint_tolerance;
  out.contact_tolerance = contact_tolerance;
  out.contacts_from = quality.contacts_from;
  KeyReductionInput in;
  in.skeleton = &graph.skeleton();
  in.frames = baked.clip.frames;
  in.times = baked.clip.times;
  in.joint_tolerance = joint_tolerance;
  in.contact_tolerance = contact_tolerance;
  for (const DetectedContact& c : quality.contacts) {
    if (c.foot < 0 || c.foot >= static_cast<int>(quality.feet.size())) continue;
    const ReportFoot& foot = quality.feet[static_cast<std::size_t>(c.foot)];
    for (const int joint : {foot.ankle, foot.toe})
      if (joint >= 0) in.contacts.push_back({joint, c.first, c.last});
    ++out.contacts;
  }
  out.held = in.contacts;
  const auto start = std::chrono::steady_clock::now();
  auto reduction = reduce_keys(in);
  out.milliseconds =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  if (!reduction) return reduction.error();
  out.reduction = std::move(*reduction);
  baked.clip.kept_keys.clear();
  out.keys_before = written_key_count(graph.skeleton(), baked.clip);
  baked.clip.kept_keys = out.reduction.kept;
  out.keys_after = written_key_count(graph.skeleton(), baked.clip);
  return out;
}

nlohmann::ordered_json reduction_json(const ReducedBake& r, const Skeleton& skeleton) {
  nlohmann::ordered_json held = nlohmann::ordered_json::array();
  for (const ReductionContact& c : r.held)
    held.push_back({{"joint", skeleton.names[static_cast<std::size_t>(c.joint)]},
                    {"first", c.first},
                    {"last", c.last}});
  return {{"joint_tolerance", r.joint_tolerance},
          {"contact_tolerance", r.contact_tolerance},
          {"joint_error", r.reduction.joint_error},
          {"contact_error", r.reduction.contact_error},
          {"contacts", r.contacts},
          {"contacts_from", r.contacts_from},
          {"held", std::move(held)},
          {"milliseconds", r.milliseconds}};
}

}  // namespace ikg::cli
