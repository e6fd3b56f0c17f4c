// `ikgraph pose FILE --times ...`: world matrices of a skeleton's nodes, sampled from a clip.
#include "ikg/runtime/pose.h"

#include <cstdio>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "cli.h"
#include "ikg/runtime/forward_kinematics.h"
#include "ikg/runtime/gltf.h"
#include "ikg/runtime/sampling.h"

namespace ikg::cli {
namespace {

struct PoseOptions {
  std::string file;
  std::string skin;
  std::string clip;
  std::string times;
  bool json = false;
};

int run_pose(const PoseOptions& o) {
  auto times = parse_times(o.times);
  if (!times) return fail(times.error());
  auto loaded = load_gltf(o.file);
  if (!loaded) return fail(loaded.error());
  const GltfDocument& doc = *loaded;
  print_warnings(doc.warnings);
  auto chosen = doc.choose_skeleton(o.skin);
  if (!chosen) return fail(chosen.error());
  const int skeleton_index = *chosen;
  const Skeleton& skeleton = doc.skeletons[skeleton_index];

  // Without clips the rest pose is the answer at every time.
  std::optional<Clip> clip;
  if (!o.clip.empty() || !doc.clips.empty()) {
    int clip_index = 0;
    if (!o.clip.empty()) {
      auto found = doc.find_clip(o.clip);
      if (!found) return fail(found.error());
      clip_index = *found;
    }
    clip = bind(doc.clips[clip_index], skeleton);
  }

  Pose pose(skeleton);
  SamplingCache cache;
  if (clip) cache.reset(*clip);

  nlohmann::ordered_json out;
  out["clip"] = clip ? nlohmann::ordered_json(clip->name) : nlohmann::ordered_json(nullptr);
  out["frames"] = nlohmann::ordered_json::array();
  for (float t : *times) {
    if (clip) sample(*clip, skeleton, t, cache, pose.local);
    local_to_model(skeleton, pose.local, pose.model);
    if (o.json) {
      nlohmann::ordered_json nodes = nlohmann::ordered_json::object();
      // Ascending glTF node index, so the output reads in file order.
      std::vector<int> order(skeleton.joint_count());
      for (int j = 0; j < skeleton.joint_count(); ++j) order[j] = j;
      std::sort(order.begin(), order.end(),
                [&](int a, int b) { return skeleton.gltf_node[a] < skeleton.gltf_node[b]; });
      for (int j : order) {
        const Mat4& m = pose.model[j];
        nodes[std::to_string(skeleton.gltf_node[j])] = {
            {"name", skeleton.names[j]}, {"world", std::vector<float>(m.data(), m.data() + 16)}};
      }
      out["frames"].push_back({{"t", t}, {"nodes", std::move(nodes)}});
    } else {
      std::printf("t = %.4f s%s%s\n", t, clip ? ", clip " : "", clip ? clip->name.c_str() : "");
      std::printf("  %-5s %-24s %10s %10s %10s\n", "node", "joint", "x", "y", "z");
      for (int j = 0; j < skeleton.joint_count(); ++j) {
        const Mat4& m = pose.model[j];
        std::printf("  %-5d %-24s %10.4f %10.4f %10.4f\n", skeleton.gltf_node[j],
                    skeleton.names[j].c_str(), m(0, 3), m(1, 3), m(2, 3));
      }
    }
  }
  if (o.json) std::printf("%s\n", out.dump().c_str());
  return exit_ok;
}

}  // namespace

void add_pose_command(CLI::App& app, Run& run) {
  auto options = std::make_shared<PoseOptions>();
  CLI::App* cmd =
      app.add_subcommand("pose", "Print the world matrices of a skeleton at given times");
  cmd->add_option("file", options->file, "glTF file (.gltf or .glb)")
      ->required()
      ->check(non_empty_path());
  cmd->add_option("--skin", options->skin, "Skeleton by skin name or index (default: 0)");
  cmd->add_option("--clip", options->clip, "Clip by name or index (default: 0)");
  cmd->add_option("--times", options->times, "Comma-separated times in seconds")->required();
  cmd->add_flag("--json", options->json,
                "Print {\"clip\", \"frames\": [{\"t\", \"nodes\": {index: {name, world}}}]}");
  cmd->callback([&run, options] { run = [options] { return run_pose(*options); }; });
}

}  // namespace ikg::cli
