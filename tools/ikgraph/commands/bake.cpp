// `ikgraph bake GRAPH --input IN... --output OUT|--output-dir DIR [--exr OUT.exr]`: evaluates a
// graph over clips, on every core, and writes the result (glTF, and on request an animation
// texture per clip). This file checks the options and plans each input's files; bake_inputs runs
// the inputs.
#include <cctype>
#include <filesystem>
#include <iterator>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "bake_inputs.h"
#include "cli.h"
#include "ikg/graph/bake_clips.h"
#include "quality_report.h"
#include "reduce.h"

namespace ikg::cli {
namespace {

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
    const auto key = file_key(output);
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

// The buffer write_gltf puts beside a .gltf output (any case of the extension): STEM.bin.
std::optional<std::filesystem::path> gltf_buffer_path(const std::string& output) {
  std::string extension = std::filesystem::path(output).extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (extension != ".gltf") return std::nullopt;
  return std::filesystem::path(output).replace_extension(".bin");
}

// --report and --html name files of their own: not a folder, not another file of this bake (any
// input's output, report, page or animation texture base name).
int check_report_paths(std::span<const BakeCommandOptions> per_input) {
  std::error_code ec;
  std::map<std::filesystem::path, std::string> claimed;  // planned file -> what writes it
  for (const BakeCommandOptions& o : per_input) {
    claimed.emplace(file_key(o.output), "--output");
    // A .gltf output brings its buffer, STEM.bin beside it (write_gltf): a side file of that name
    // would replace the buffer, leaving a .gltf that no longer loads.
    if (const auto bin = gltf_buffer_path(o.output)) claimed.emplace(file_key(*bin), "--output");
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
      const auto key = file_key(p);
      if (!(option == std::string("--exr") && o.all_clips))
        clash = clash || !claimed.emplace(key, option).second;
      if (clash)
        return fail(Error{std::string(option) + ": " + *path +
                          " would overwrite another file of this bake"});
    }
  return exit_ok;
}

int run_bake(const BakeCommandOptions& o) {
  if (o.fps_given)  // not given: each clip's key rate
    if (Status s = check_fps("--fps", o.fps); !s) return fail(s.error());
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

  return bake_inputs(per_input, o.jobs > 0 ? o.jobs : default_thread_count());
}

}  // namespace

void add_bake_command(CLI::App& app, Run& run) {
  auto o = std::make_shared<BakeCommandOptions>();
  CLI::App* cmd =
      app.add_subcommand("bake", "Evaluate a graph at every frame of clips; write glTF");
  cmd->add_option("graph", o->graph, "Graph file (.json)")->required()->check(non_empty_path());
  cmd->add_option("--input", o->inputs,
                  "Source glTF (.gltf or .glb); never modified; repeatable (with --output-dir)")
      ->required()
      ->check(non_empty_path());
  cmd->add_option("--output,-o", o->output, "Output .glb or .gltf (one input)")
      ->check(non_empty_path());
  cmd->add_option("--output-dir", o->output_dir,
                  "Existing folder for the baked copies, each named like its input")
      ->check(non_empty_path());
  cmd->add_option("--jobs,-j", o->jobs,
                  "Threads baking clips at once (default: every core); the output is the same "
                  "for any count");
  cmd->add_option("--exr", o->exr,
                  "Also write the baked clip as an OpenEXR animation texture (skinning matrices, "
                  "docs/exr-animation-texture.md); with --all-clips, one file per clip: "
                  "STEM_CLIP.exr")
      ->check(non_empty_path());
  cmd->add_option("--skin", o->skin, "Skeleton by skin name or index (default: 0)");
  auto* clip = cmd->add_option("--clip", o->clip, "The clip to bake (default: the first)");
  auto* all = cmd->add_flag("--all-clips", o->all_clips, "Bake every clip");
  clip->excludes(all);
  cmd->add_option("--fps", o->fps, "Frame rate (default: the clip's key rate, else 30)")
      ->each([o](const std::string&) { o->fps_given = true; });
  cmd->add_option("--report", o->report,
                  "Write a JSON report: per node and clip, and the motion-quality metrics of the "
                  "source and the baked clip")
      ->check(non_empty_path());
  cmd->add_option(
         "--html", o->html,
         "Write the motion-quality report as a self-contained HTML page (plots, filmstrip)")
      ->check(non_empty_path());
  cmd->add_option("--feet", o->feet,
                  "Feet the quality report measures, ANKLE[:TOE],... (default: the graph's "
                  "FootPlant node, else the legs guessed from the skeleton)");
  cmd->add_option("--units", o->units,
                  "The model's unit, for the quality report's lengths: m, cm, mm, model (shown "
                  "as is), or auto (default: m, unless the rest pose spans more than 20 units)")
      ->check(CLI::IsMember(
          std::vector<std::string>(std::begin(report_unit_names), std::end(report_unit_names))));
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
