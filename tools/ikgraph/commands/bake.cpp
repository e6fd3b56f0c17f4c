// `ikgraph bake GRAPH --input IN... --output OUT|--output-dir DIR [--exr OUT.exr]`: evaluates a
// graph over clips, on every core, and writes the result (glTF, and on request an animation
// texture per clip).
#include <cctype>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "cli.h"
#include "graph_job.h"
#include "ikg/graph/bake_clips.h"
#include "ikg/graph/baker.h"
#include "html_report.h"
#include "ikg/runtime/exr.h"
#include "progress.h"
#include "quality_report.h"
#include "reduce.h"

namespace ikg::cli {
namespace {

struct BakeCommandOptions {
  std::string graph;
  std::vector<std::string> inputs;  // --input, repeatable
  std::string input;                // the input being baked: each of `inputs` in turn
  std::string output;               // its output: --output, or DIR/<input's file name>
  std::string output_dir;
  int jobs = 0;  // threads; 0: every core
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

// The files a graph reads by name (a heightfield, say): its string parameters that name an existing
// file, resolved as the compiler resolves them, with the element that names each.
std::vector<std::pair<std::filesystem::path, std::string>> files_read_by(const GraphFile& graph) {
  std::vector<std::pair<std::filesystem::path, std::string>> files;
  std::error_code ec;
  for (const NodeSpec& node : graph.nodes)
    for (const NodeField& field : node.fields) {
      if (field.link) continue;
      const auto value = nlohmann::json::parse(field.literal, nullptr, false);
      if (!value.is_string() || value.get_ref<const std::string&>().empty()) continue;
      std::filesystem::path p(value.get<std::string>());
      if (p.is_relative() && !graph.folder.empty()) p = graph.folder / p;
      if (std::filesystem::is_regular_file(p, ec))
        files.emplace_back(p, "nodes." + node.id + "." + field.key);
    }
  return files;
}

// One input of a bake: its options (`input` and `output` set), the loaded job, the clips to bake.
struct InputBake {
  BakeCommandOptions o;
  std::unique_ptr<GraphJob> job;
  std::vector<int> clip_indices;
};

// Loads one input and picks its clips; nothing is baked yet.
int prepare_input(InputBake& in) {
  const BakeCommandOptions& o = in.o;
  auto prepared = prepare_graph(o.graph, o.input, o.skin);
  if (!prepared) return fail(prepared.error());
  in.job = std::move(*prepared);
  const GraphJob& job = *in.job;
  print_warnings(job.document.warnings);
  if (job.clips.empty()) return fail(Error{o.input + ": no clips to bake"});

  std::vector<int>& clip_indices = in.clip_indices;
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
  return exit_ok;
}

// Names and reports one input's baked clips (`baked_tasks`, in clip_indices order), then writes its
// files. What is written goes into `written_paths`, so that a failure here or in a later input
// removes everything this bake wrote.
int write_input(const InputBake& in, std::span<BakedTask> baked_tasks,
                std::vector<std::filesystem::path>& written_paths) {
  const BakeCommandOptions& o = in.o;
  const GraphJob& job = *in.job;
  const std::vector<int>& clip_indices = in.clip_indices;
  std::error_code ec;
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
  for (std::size_t k = 0; k < clip_indices.size(); ++k) {
    const int index = clip_indices[k];
    const Clip& clip = job.clips[index];
    const CompiledGraphPtr& graph = baked_tasks[k].graph;
    BakeResult& result = baked_tasks[k].result;
    result.clip.name = o.replace ? clip.name : clip.name + o.suffix;
    result.clip.replaces = o.replace ? index : -1;
    result.clip.skeleton = job.skeleton;
    result.clip.source_clip = &job.document.clips[index];
    std::optional<ReducedBake> reduced;
    if (o.reduce_given) {
      auto r = reduce_bake(clip, *graph, &job.graph_file, result, feet,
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
                               {"seconds", result.seconds}});
    // Every node's outputs at every frame: most of the report, and without one, most of a bake's
    // time outside the pool (44% of a 16-input bake's CPU when it was built regardless).
    if (!o.report.empty()) report["clips"].back()["nodes"] = node_report(*graph, result);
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
      auto m = measure_bake(clip, *graph, &job.graph_file, result, feet);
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
    for (const auto& p : exrs) {
      bool clash = std::filesystem::equivalent(o.input, p, ec) ||
                   std::filesystem::equivalent(o.graph, p, ec) ||
                   p == std::filesystem::path(o.output) ||
                   (!o.report.empty() && p == std::filesystem::path(o.report)) ||
                   (!o.html.empty() && p == std::filesystem::path(o.html));
      for (const auto& written : written_paths)
        clash = clash || std::filesystem::equivalent(written, p, ec);
      if (clash)
        return fail(Error{p.string() + ": the animation texture would overwrite another file of this bake"});
    }
  }

  // Nothing this input writes may replace a file its graph reads.
  {
    std::vector<std::filesystem::path> planned{o.output};
    if (std::filesystem::path(o.output).extension() == ".gltf")
      planned.push_back(std::filesystem::path(o.output).replace_extension(".bin"));
    planned.insert(planned.end(), exrs.begin(), exrs.end());
    for (const std::string* side : {&o.report, &o.html})
      if (!side->empty()) planned.emplace_back(*side);
    for (const auto& [read, element] : files_read_by(job.graph_file))
      for (const auto& p : planned)
        if (std::filesystem::equivalent(read, p, ec))
          return fail(Error{p.string() + ": would overwrite " + read.string() + ", which " +
                            o.graph + ": " + element + " reads"});
  }

  // All or nothing: on a failure, remove what this bake has written so far.
  const auto undo = [&](const Error& error) {
    for (const auto& p : written_paths) std::filesystem::remove(p, ec);
    return fail(error);
  };
  if (auto written = write_gltf(job.document, baked, o.output); !written)
    return fail(written.error());
  written_paths.emplace_back(o.output);
  if (std::filesystem::path(o.output).extension() == ".gltf")  // and its buffer, beside it
    written_paths.push_back(std::filesystem::path(o.output).replace_extension(".bin"));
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

// Each input's output: --output for one input, else the input's file name in --output-dir. Every
// clash is found here, before anything is loaded or baked.
Result<std::vector<std::string>> plan_outputs(const BakeCommandOptions& o) {
  if (o.output.empty() == o.output_dir.empty())
    return Error{o.output.empty() ? "bake: give --output OUT or --output-dir DIR"
                                  : "--output: give --output or --output-dir, not both"};
  if (!o.output.empty() && o.inputs.size() > 1)
    return Error{"--output: " + std::to_string(o.inputs.size()) +
                 " inputs need --output-dir DIR (each baked copy keeps its input's file name)"};
  if (!o.output_dir.empty() && !std::filesystem::is_directory(o.output_dir))
    return Error{"--output-dir: " + o.output_dir + " is not an existing folder"};
  if (!o.output_dir.empty())
    for (const auto& [option, name] : {std::pair{"--report", &o.report},
                                       std::pair{"--html", &o.html}, std::pair{"--exr", &o.exr}}) {
      const std::filesystem::path p(*name);
      if (!name->empty() &&
          (p.has_parent_path() || p.filename() != p || *name == "." || *name == ".."))
        return Error{std::string(option) + ": " + *name +
                     ": with --output-dir give a file name, not a path (each baked output gets "
                     "its own, DIR/STEM." +
                     p.filename().string() + ")"};
    }
  std::vector<std::string> outputs;
  std::map<std::filesystem::path, std::string> seen;  // output -> the input it comes from
  std::error_code ec;
  for (const std::string& input : o.inputs) {
    const std::string output =
        o.output_dir.empty()
            ? o.output
            : (std::filesystem::path(o.output_dir) / std::filesystem::path(input).filename())
                  .string();
    if (std::filesystem::equivalent(input, output, ec))
      return Error{output + ": the output would overwrite the input"};
    if (std::filesystem::equivalent(o.graph, output, ec))
      return Error{output + ": the output would overwrite the graph file"};
    const auto key = std::filesystem::weakly_canonical(output, ec);
    if (const auto it = seen.find(key); it != seen.end())
      return Error{output + ": inputs " + it->second + " and " + input +
                   " would both be baked to this file"};
    seen.emplace(key, input);
    outputs.push_back(output);
  }
  return outputs;
}

// A file that goes with a baked output in --output-dir: beside it, the output's stem and the
// option's file name ("out/walk.glb" and --report quality.json -> "out/walk.quality.json").
std::string side_file(const std::string& output, const std::string& name) {
  if (name.empty()) return name;
  const std::filesystem::path out(output);
  return (out.parent_path() / (out.stem().string() + "." + name)).string();
}

// Each input's --report, --html and --exr: as given for --output, else beside its output.
void plan_side_files(std::vector<BakeCommandOptions>& per_input) {
  for (BakeCommandOptions& in : per_input) {
    if (in.output_dir.empty()) continue;
    in.report = side_file(in.output, in.report);
    in.html = side_file(in.output, in.html);
    in.exr = side_file(in.output, in.exr);
  }
}

// --report and --html name files of their own: not a folder, not another file of this bake (any
// input's output, report, page or animation texture base name).
int check_report_paths(std::span<const BakeCommandOptions> per_input) {
  std::error_code ec;
  std::map<std::filesystem::path, std::string> claimed;  // planned file -> what writes it
  for (const BakeCommandOptions& o : per_input) {
    const auto key = std::filesystem::weakly_canonical(o.output, ec);
    claimed.emplace(key, "--output");
  }
  for (const BakeCommandOptions& o : per_input)
    for (const auto& [option, path] : {std::pair{"--report", &o.report},
                                       std::pair{"--html", &o.html}, std::pair{"--exr", &o.exr}}) {
      if (path->empty()) continue;
      const std::filesystem::path p(*path);
      if (option != std::string("--exr") &&
          (p.filename().empty() || std::filesystem::is_directory(p)))
        return fail(Error{std::string(option) + ": " + *path + " is not a file name"});
      bool clash = std::filesystem::equivalent(o.graph, p, ec);
      for (const std::string& input : o.inputs)
        clash = clash || std::filesystem::equivalent(input, p, ec);
      // An --exr given for one input is checked against the other files when the clips' names are
      // known (exr_paths); with --all-clips its base name is never written itself.
      const auto key = std::filesystem::weakly_canonical(p, ec);
      if (!(option == std::string("--exr") && o.all_clips))
        clash = clash || !claimed.emplace(key, option).second;
      if (clash)
        return fail(Error{std::string(option) + ": " + *path +
                          " would overwrite another file of this bake"});
    }
  return exit_ok;
}

int run_bake(const BakeCommandOptions& o) {
  if (!(o.fps >= 0.0f && o.fps <= 1000.0f))  // NaN too: never a silent default
    return fail(Error{"--fps: " + std::to_string(o.fps) + " is outside (0, 1000]"});
  if (!o.replace && o.suffix.empty())
    return fail(Error{"--suffix: empty; use --replace to overwrite the source clips"});
  if (!o.exr.empty() && std::filesystem::path(o.exr).filename().empty())
    return fail(Error{"--exr: " + o.exr + " is not a file name"});
  if (o.jobs < 0 || o.jobs > 1024)
    return fail(Error{"--jobs: " + std::to_string(o.jobs) + " is outside [1, 1024]"});
  if (o.reduce_given || o.reduce_contacts_given)
    if (auto tolerances =
            parse_reduce_options(o.reduce_given ? &o.reduce : nullptr,
                                 o.reduce_contacts_given ? &o.reduce_contacts : nullptr);
        !tolerances)
      return fail(tolerances.error());
  auto outputs = plan_outputs(o);
  if (!outputs) return fail(outputs.error());
  std::vector<BakeCommandOptions> per_input(o.inputs.size(), o);
  for (std::size_t i = 0; i < o.inputs.size(); ++i) {
    per_input[i].input = o.inputs[i];
    per_input[i].output = (*outputs)[i];
  }
  plan_side_files(per_input);
  if (const int code = check_report_paths(per_input); code != exit_ok) return code;

  std::vector<InputBake> inputs;
  inputs.reserve(o.inputs.size());
  for (std::size_t i = 0; i < o.inputs.size(); ++i) {
    InputBake& in = inputs.emplace_back(InputBake{per_input[i], nullptr, {}});
    if (const int code = prepare_input(in); code != exit_ok) return code;
  }

  // Every clip of every input is one task; compiling for a clip other than the first is part of
  // its task, so that it runs on the pool too.
  BakeOptions options;
  options.fps = o.fps;
  options.timing = !o.report.empty();
  std::vector<BakeTask> tasks;
  std::size_t frames = 0;
  for (const InputBake& in : inputs) {
    for (const int index : in.clip_indices) {
      const GraphJob* job = in.job.get();
      BakeTask& task = tasks.emplace_back();
      task.clip = &job->clips[index];
      if (index == 0) task.graph = job->graph;
      else task.compile = [job, index] { return job->compile_for(index); };
      const float fps = o.fps > 0.0f ? o.fps : key_rate(*task.clip);
      if (Status s =
              check_frame_budget(in.o.input, *task.clip, fps, job->target_skeleton().joint_count());
          !s)
        return fail(s.error());
      frames += frame_times(*task.clip, fps).size();
    }
  }
  ProgressBar bar(tasks.size(), frames);
  const BakeProgress progress{[&bar](std::size_t clips_done, std::size_t frames_done) {
    bar.update(clips_done, frames_done);
  }};
  auto baked = bake_clips(tasks, options, o.jobs > 0 ? o.jobs : default_thread_count(),
                          bar.enabled() ? &progress : nullptr);
  bar.clear();
  if (!baked) return fail(baked.error());

  std::vector<std::filesystem::path> written_paths;
  std::size_t first = 0;
  for (const InputBake& in : inputs) {
    const std::span<BakedTask> mine(baked->data() + first, in.clip_indices.size());
    first += in.clip_indices.size();
    if (const int code = write_input(in, mine, written_paths); code != exit_ok) {
      std::error_code ec;
      for (const auto& p : written_paths) std::filesystem::remove(p, ec);
      return code;
    }
  }
  return exit_ok;
}

}  // namespace

void add_bake_command(CLI::App& app, Run& run) {
  auto o = std::make_shared<BakeCommandOptions>();
  CLI::App* cmd = app.add_subcommand("bake", "Evaluate a graph at every frame of clips; write glTF");
  cmd->add_option("graph", o->graph, "Graph file (.json)")->required();
  cmd->add_option("--input", o->inputs,
                  "Source glTF (.gltf or .glb); never modified; repeatable (with --output-dir)")
      ->required();
  cmd->add_option("--output,-o", o->output, "Output .glb or .gltf (one input)");
  cmd->add_option("--output-dir", o->output_dir,
                  "Existing folder for the baked copies, each named like its input");
  cmd->add_option("--jobs,-j", o->jobs,
                  "Threads baking clips at once (default: every core); the output is the same "
                  "for any count");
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
