// `ikgraph info FILE`: the skeletons and clips of a glTF file.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "cli.h"
#include "ikg/runtime/gltf.h"

namespace ikg::cli {
namespace {

struct InfoOptions {
  std::string file;
  bool json = false;
};

std::vector<std::string> root_names(const Skeleton& s) {
  std::vector<std::string> roots;
  for (int j = 0; j < s.joint_count(); ++j)
    if (s.parents[j] < 0) roots.push_back(s.names[j]);
  return roots;
}

int count_skin_joints(const Skeleton& s) {
  int n = 0;
  for (auto in : s.in_skin) n += in ? 1 : 0;
  return n;
}

struct ClipSummary {
  int per_path[3] = {0, 0, 0};
  std::set<std::string> interpolations;
  std::size_t max_keys = 0;
};

ClipSummary summarize(const Clip& clip) {
  ClipSummary s;
  for (const Track& t : clip.tracks) {
    ++s.per_path[static_cast<int>(t.path)];
    s.interpolations.insert(to_string(t.interpolation));
  }
  for (const auto& times : clip.timelines) s.max_keys = std::max(s.max_keys, times.size());
  return s;
}

std::string join(const std::set<std::string>& items) {
  std::string out;
  for (const auto& i : items) out += (out.empty() ? "" : ", ") + i;
  return out.empty() ? "-" : out;
}

int run_info(const InfoOptions& o) {
  auto loaded = load_gltf(o.file);
  if (!loaded) return fail(loaded.error());
  const GltfDocument& doc = *loaded;
  print_warnings(doc.warnings);

  if (o.json) {
    nlohmann::ordered_json j;
    j["file"] = o.file;
    j["skeletons"] = nlohmann::ordered_json::array();
    for (std::size_t i = 0; i < doc.skeletons.size(); ++i) {
      const Skeleton& s = doc.skeletons[i];
      j["skeletons"].push_back({{"index", i},
                                {"name", s.name},
                                {"skin", s.gltf_skin},
                                {"joints", s.joint_count()},
                                {"skin_joints", count_skin_joints(s)},
                                {"roots", root_names(s)}});
    }
    j["clips"] = nlohmann::ordered_json::array();
    for (std::size_t i = 0; i < doc.clips.size(); ++i) {
      const Clip& c = doc.clips[i];
      const ClipSummary s = summarize(c);
      j["clips"].push_back({{"index", i},
                            {"name", c.name},
                            {"duration", c.duration()},
                            {"channels", c.tracks.size()},
                            {"translation", s.per_path[0]},
                            {"rotation", s.per_path[1]},
                            {"scale", s.per_path[2]},
                            {"interpolations", s.interpolations},
                            {"max_keys", s.max_keys}});
    }
    std::printf("%s\n", j.dump(2).c_str());
    return exit_ok;
  }

  std::printf("%s\n", o.file.c_str());
  std::printf("skeletons: %zu\n", doc.skeletons.size());
  for (std::size_t i = 0; i < doc.skeletons.size(); ++i) {
    const Skeleton& s = doc.skeletons[i];
    const auto roots = root_names(s);
    std::string root_list;
    for (const auto& r : roots) root_list += (root_list.empty() ? "\"" : ", \"") + r + "\"";
    std::printf("  [%zu] \"%s\": %d joints (%d in the skin), root %s\n", i, s.name.c_str(),
                s.joint_count(), count_skin_joints(s), root_list.c_str());
  }
  std::printf("clips: %zu\n", doc.clips.size());
  for (std::size_t i = 0; i < doc.clips.size(); ++i) {
    const Clip& c = doc.clips[i];
    const ClipSummary s = summarize(c);
    std::printf(
        "  [%zu] \"%s\": %.3f s, %zu channels (%d translation, %d rotation, %d scale), %s, up to "
        "%zu keys\n",
        i, c.name.c_str(), c.duration(), c.tracks.size(), s.per_path[0], s.per_path[1],
        s.per_path[2], join(s.interpolations).c_str(), s.max_keys);
  }
  return exit_ok;
}

}  // namespace

void add_info_command(CLI::App& app, Run& run) {
  auto options = std::make_shared<InfoOptions>();
  CLI::App* cmd = app.add_subcommand("info", "List a glTF file's skeletons and clips");
  cmd->add_option("file", options->file, "glTF file (.gltf or .glb)")
      ->required()
      ->check(non_empty_path());
  cmd->add_flag("--json", options->json, "Print JSON instead of text");
  cmd->callback([&run, options] { run = [options] { return run_info(*options); }; });
}

}  // namespace ikg::cli
