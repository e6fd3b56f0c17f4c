// `ikgraph bake GRAPH --input IN --output OUT [--exr OUT.exr]`: evaluates a graph over clips and
// writes the result (glTF, and on request an animation texture per clip).
#include <cctype>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cli.h"
#include "graph_job.h"
#include "ikg/graph/baker.h"
#include "html_report.h"
#include "ikg/runtime/exr.h"
#include "quality_report.h"
#include "reduce.h"

namespace ikg::cli {
namespace {

struct BakeCommandOptions {
  std::string graph;
  std::string input;
  std::string output;
  std::string exr;
  std::string skin;
  std::string clip;
  bool all_clips = false;
  float fps = 0.0f;
  std::string report;
  std::string html;  // --html: the quality report as a page
  std::string feet;  // --feet ANKLE[:TOE],...: the feet the quality report measures
  std::string reduce;  // --reduce TOL: key reduction, metres (not given: every frame a key)
  std::string reduce_contacts;  // --reduce-contacts TOL
  bool reduce_given = false, reduce_contacts_given = false;
  std::string suffix = "_ik";
  bool replace = false;
};

nlohmann::ordered_json node_report(const CompiledGraph& graph, const BakeResult& baked) {
  nlohmann::ordered_json nodes = nlohmann::ordered_json::array();
  for (std::size_t n = 0; n < graph.nodes().size(); ++n) {
    const CompiledNode& node = graph.nodes()[n];
    const NodeDiagnostics& d = baked.nodes[n];
    nlohmann::ordered_json reasons = nlohmann::ordered_json::object();
    for (const auto& r : d.reasons)
      if (r.text) reasons[r.text] = r.frames;
    if (d.other_reason_frames) reasons["other"] = d.other_reason_frames;
    // Per frame, the node's scalar outputs: a solver's reached / distance / iterations / error.
    nlohmann::ordered_json frames = nlohmann::ordered_json::object();
    for (const OutputTrace& trace : baked.traces) {
      if (trace.node != static_cast<int>(n)) continue;
      auto& values = frames[node.descriptor().outputs[trace.output].name];
      if (trace.width == 1) {
        values = trace.values;
        continue;
      }
      values = nlohmann::ordered_json::array();  // Vec3 outputs: [x, y, z] per frame
      for (std::size_t i = 0; i < trace.values.size(); i += trace.width)
        values.push_back(std::vector<float>(trace.values.begin() + i,
                                            trace.values.begin() + i + trace.width));
    }
    nodes.push_back({{"id", node.id},
                     {"type", node.descriptor().type},
                     {"live", node.live()},
                     {"frames_evaluated", d.frames_evaluated},
                     {"frames_passed_through", d.frames_passed_through},
                     {"pass_through_reasons", reasons},
                     {"milliseconds", d.nanoseconds * 1e-6},
                     {"per_frame", frames}});
  }
  return nodes;
}

// The animation texture path of each baked clip: `exr` itself for one clip; with --all-clips,
// one file per clip, the source clip's name appended to the stem ("crowd.exr" -> "crowd_Walk.exr";
// characters other than letters, digits, '-' and '_' become '_').
Result<std::vector<std::filesystem::path>> exr_paths(const std::string& exr, bool all_clips,
                                                     const std::vector<std::string>& clip_names) {
  const std::filesystem::path base(exr);
  if (!all_clips) return std::vector<std::filesystem::path>{base};
  std::vector<std::filesystem::path> paths;
  for (const std::string& name : clip_names) {
    std::string safe = name;
    for (char& c : safe)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) c = '_';
    std::filesystem::path p = base.parent_path() /
                              (base.stem().string() + "_" + safe + base.extension().string());
    for (const auto& q : paths)
      if (q == p)
        return Error{exr + ": clips \"" + name + "\" and another both map to " + p.string() +
                     "; bake them one at a time with --clip"};
    paths.push_back(std::move(p));
  }
  return paths;
}

Status write_text_atomically(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path temp = path.string() + ".tmp";
  {
    std::ofstream f(temp, std::ios::binary);
    f << text;
    if (!f) {
      std::error_code ec;
      std::filesystem::remove(temp, ec);
      return Error{path.string() + ": cannot write the report"};
    }
  }
  std::error_code ec;
  std::filesystem::rename(temp, path, ec);
  if (ec) {
    std::filesystem::remove(temp, ec);
    return Error{path.string() + ": cannot write the report"};
  }
  return Ok{};
}

// --report and --html name files of their own: not a folder, not another file of this bake.
int check_report_paths(const BakeCommandOptions& o) {
  std::error_code ec;
  for (const auto& [option, path] : {std::pair{"--report", &o.report}, std::pair{"--html", &o.html}}) {
    if (path->empty()) continue;
    const std::filesystem::path p(*path);
    if (p.filename().empty() || std::filesystem::is_directory(p))
      return fail(Error{std::string(option) + ": " + *path + " is not a file name"});
    const bool clash = p == std::filesystem::path(o.exr) ||
                       (option == std::string("--html") && p == o.report) ||
                       std::filesystem::equivalent(o.input, p, ec) || p == std::filesystem::path(o.output);
    if (clash)
      return fail(Error{std::string(option) + ": " + *path + " would overwrite another file of this bake"});
  }
  return exit_ok;
}

int run_bake(const BakeCommandOptions& o) {
  if (o.reduce_given || o.reduce_contacts_given)
    if (auto tolerances =
            parse_reduce_options(o.reduce_given ? &o.reduce : nullptr,
                                 o.reduce_contacts_given ? &o.reduce_contacts : nullptr);
        !tolerances)
      return fail(tolerances.error());
  if (o.fps < 0.0f || o.fps > 1000.0f)
    return fail(Error{"--fps: " + std::to_string(o.fps) + " is outside (0, 1000]"});
  if (!o.replace && o.suffix.empty())
    return fail(Error{"--suffix: empty; use --replace to overwrite the source clips"});
  std::error_code ec;
  if (std::filesystem::equivalent(o.input, o.output, ec))
    return fail(Error{o.output + ": the output would overwrite the input"});
  if (!o.exr.empty() && std::filesystem::path(o.exr).filename().empty())
    return fail(Error{"--exr: " + o.exr + " is not a file name"});
  if (const int code = check_report_paths(o); code != exit_ok) return code;

  auto prepared = prepare_graph(o.graph, o.input, o.skin);
  if (!prepared) return fail(prepared.error());
  const GraphJob& job = **prepared;
  print_warnings(job.document.warnings);
  if (job.clips.empty()) return fail(Error{o.input + ": no clips to bake"});

  std::vector<int> clip_indices;
  if (o.all_clips) {
    for (int i = 0; i < static_cast<int>(job.clips.size()); ++i) clip_indices.push_back(i);
  } else {
    int index = 0;
    if (!o.clip.empty()) {
      auto found = job.document.find_clip(o.clip);
      if (!found) return fail(found.error());
      index = *found;
    }
    clip_indices.push_back(index);
  }

  BakeOptions options;
  options.fps = o.fps;
  options.timing = !o.report.empty();
  std::vector<BakedClip> baked;
  std::vector<float> baked_fps;
  std::vector<std::string> source_names;
  nlohmann::ordered_json report;
  report["ikgraph"] = 1;
  report["graph"] = o.graph;
  report["input"] = o.input;
  report["output"] = o.output;
  report["skeleton"] = job.target_skeleton().name;
  report["clips"] = nlohmann::ordered_json::array();
  // Motion quality, source against baked: when a report or a page is asked for, or feet given.
  const bool measure = !o.report.empty() || !o.html.empty() || !o.feet.empty();
  std::vector<ReportFoot> feet;
  if (!o.feet.empty()) {
    auto parsed = parse_feet(o.feet, job.target_skeleton(), "--feet");
    if (!parsed) return fail(parsed.error());
    feet = std::move(*parsed);
  }
  std::vector<MeasuredBake> measured;
  for (int index : clip_indices) {
    const Clip& clip = job.clips[index];
    auto graph = index == 0 ? Result<CompiledGraphPtr>(job.graph) : job.compile_for(index);
    if (!graph) return fail(graph.error());
    BakeResult result = bake(*graph, clip, options);
    result.clip.name = o.replace ? clip.name : clip.name + o.suffix;
    result.clip.replaces = o.replace ? index : -1;
    result.clip.skeleton = job.skeleton;
    result.clip.source_clip = &job.document.clips[index];
    std::optional<ReducedBake> reduced;
    if (o.reduce_given) {
      auto r = reduce_bake(clip, **graph, &job.graph_file, result, feet,
                           parse_reduce_options(&o.reduce, o.reduce_contacts_given
                                                               ? &o.reduce_contacts
                                                               : nullptr)
                               .value());
      if (!r) return fail(Error{o.input + ": " + clip.name + ": " + r.error().message});
      reduced = std::move(*r);
    }
    report["clips"].push_back({{"source", clip.name},
                               {"baked", result.clip.name},
                               {"frames", result.clip.times.size()},
                               {"duration", clip.duration()},
                               {"seconds", result.seconds},
                               {"nodes", node_report(**graph, result)}});
    std::string keys_note;
    if (reduced) {
      report["clips"].back()["keys"] = {{"before", reduced->keys_before},
                                        {"after", reduced->keys_after}};
      report["clips"].back()["reduction"] = reduction_json(*reduced, job.target_skeleton());
      keys_note = ", keys " + std::to_string(reduced->keys_before) + " -> " +
                  std::to_string(reduced->keys_after);
    }
    std::printf("%s: \"%s\" -> \"%s\", %zu frames%s\n", o.output.c_str(), clip.name.c_str(),
                result.clip.name.c_str(), result.clip.times.size(), keys_note.c_str());
    if (measure) {
      auto m = measure_bake(clip, **graph, &job.graph_file, result, feet);
      if (!m) return fail(Error{o.input + ": " + clip.name + ": " + m.error().message});
      report["clips"].back()["quality"] = quality_json(m->report, job.target_skeleton());
      std::printf("%s", quality_table(m->report, job.target_skeleton()).c_str());
      measured.push_back(std::move(*m));
    }
    baked.push_back(std::move(result.clip));
    baked_fps.push_back(o.fps > 0.0f ? o.fps : key_rate(clip));
    source_names.push_back(clip.name);
  }

  std::vector<std::filesystem::path> exrs;
  if (!o.exr.empty()) {
    auto paths = exr_paths(o.exr, o.all_clips, source_names);
    if (!paths) return fail(paths.error());
    exrs = std::move(*paths);
    for (const auto& p : exrs)
      if (std::filesystem::equivalent(o.input, p, ec) || p == std::filesystem::path(o.output) ||
          (!o.report.empty() && p == std::filesystem::path(o.report)))
        return fail(Error{p.string() + ": the animation texture would overwrite another file of this bake"});
  }

  // All or nothing: on a failure, remove what this bake has written so far.
  std::vector<std::filesystem::path> written_paths;
  const auto undo = [&](const Error& error) {
    for (const auto& p : written_paths) std::filesystem::remove(p, ec);
    return fail(error);
  };
  if (auto written = write_gltf(job.document, baked, o.output); !written)
    return fail(written.error());
  written_paths.emplace_back(o.output);
  for (std::size_t i = 0; i < exrs.size(); ++i) {
    if (auto written = write_animation_texture(exrs[i], job.target_skeleton(), baked[i], baked_fps[i]);
        !written)
      return undo(written.error());
    written_paths.push_back(exrs[i]);
    std::printf("%s: \"%s\" -> animation texture, %zu frames x %d joints at %g fps\n",
                exrs[i].string().c_str(), baked[i].name.c_str(), baked[i].times.size(),
                job.target_skeleton().joint_count(), static_cast<double>(baked_fps[i]));
  }
  if (!o.report.empty()) {
    if (auto written = write_text_atomically(o.report, report.dump(2) + "\n"); !written)
      return undo(written.error());
    written_paths.emplace_back(o.report);
  }
  if (!o.html.empty()) {
    std::vector<HtmlClip> pages;
    for (std::size_t i = 0; i < measured.size(); ++i)
      pages.push_back(HtmlClip{source_names[i], baked[i].name, baked[i].times,
                               measured[i].source_frames, baked[i].frames, &measured[i].report});
    const std::string title = "ikgraph bake: " + std::filesystem::path(o.graph).filename().string() +
                              " on " + std::filesystem::path(o.input).filename().string();
    if (auto written = write_text_atomically(o.html, html_report(title, job.target_skeleton(), pages));
        !written)
      return undo(written.error());
    written_paths.emplace_back(o.html);
    std::printf("%s: quality report page\n", o.html.c_str());
  }
  return exit_ok;
}

}  // namespace

void add_bake_command(CLI::App& app, Run& run) {
  auto o = std::make_shared<BakeCommandOptions>();
  CLI::App* cmd = app.add_subcommand("bake", "Evaluate a graph at every frame of clips; write glTF");
  cmd->add_option("graph", o->graph, "Graph file (.json)")->required();
  cmd->add_option("--input", o->input, "Source glTF (.gltf or .glb); never modified")->required();
  cmd->add_option("--output,-o", o->output, "Output .glb or .gltf")->required();
  cmd->add_option("--exr", o->exr,
                  "Also write the baked clip as an OpenEXR animation texture (skinning matrices, "
                  "docs/exr-animation-texture.md); with --all-clips, one file per clip: "
                  "STEM_CLIP.exr");
  cmd->add_option("--skin", o->skin, "Skeleton by skin name or index (default: 0)");
  auto* clip = cmd->add_option("--clip", o->clip, "The clip to bake (default: the first)");
  auto* all = cmd->add_flag("--all-clips", o->all_clips, "Bake every clip");
  clip->excludes(all);
  cmd->add_option("--fps", o->fps, "Frame rate (default: the clip's key rate, else 30)");
  cmd->add_option("--report", o->report,
                  "Write a JSON report: per node and clip, and the motion-quality metrics of the "
                  "source and the baked clip");
  cmd->add_option("--html", o->html,
                  "Write the motion-quality report as a self-contained HTML page (plots, filmstrip)");
  cmd->add_option("--feet", o->feet,
                  "Feet the quality report measures, ANKLE[:TOE],... (default: the graph's "
                  "FootPlant node, else the legs guessed from the skeleton)");
  cmd->add_option("--reduce", o->reduce,
                  "Key reduction: keep only the keys needed for every joint to stay within TOL "
                  "metres of the baked clip (docs/key-reduction.md)")
      ->each([o](const std::string&) { o->reduce_given = true; });
  cmd->add_option("--reduce-contacts", o->reduce_contacts,
                  "With --reduce: the tolerance at the feet during their contacts, metres "
                  "(default: TOL / 10)")
      ->each([o](const std::string&) { o->reduce_contacts_given = true; });
  auto* suffix = cmd->add_option("--suffix", o->suffix,
                                 "Add baked clips beside the source, named source + suffix")
                     ->capture_default_str();
  auto* replace = cmd->add_flag("--replace", o->replace, "Replace the source clips instead");
  suffix->excludes(replace);
  cmd->callback([&run, o] { run = [o] { return run_bake(*o); }; });
}

}  // namespace ikg::cli
