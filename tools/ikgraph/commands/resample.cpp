// `ikgraph resample FILE --output OUT`: a copy of the file with its clips re-keyed at a fixed rate.
#include <cstdio>
#include <string>

#include "cli.h"
#include "ikg/runtime/gltf.h"
#include "ikg/runtime/pose.h"
#include "ikg/runtime/sampling.h"

namespace ikg::cli {
namespace {

struct ResampleOptions {
  std::string file;
  std::string output;
  std::string skin;
  std::string clip;
  float fps = 0.0f;  // 0: not given, each clip's key rate
  bool fps_given = false;
};

int run_resample(const ResampleOptions& o) {
  if (o.fps_given)
    if (Status s = check_fps("--fps", o.fps); !s) return fail(s.error());
  auto loaded = load_gltf(o.file);
  if (!loaded) return fail(loaded.error());
  const GltfDocument& doc = *loaded;
  print_warnings(doc.warnings);
  auto chosen = doc.choose_skeleton(o.skin);
  if (!chosen) return fail(chosen.error());
  const int skeleton_index = *chosen;
  std::vector<int> clip_indices;
  if (!o.clip.empty()) {
    auto found = doc.find_clip(o.clip);
    if (!found) return fail(found.error());
    clip_indices.push_back(*found);
  } else {
    for (int i = 0; i < static_cast<int>(doc.clips.size()); ++i) clip_indices.push_back(i);
  }

  const Skeleton& skeleton = doc.skeletons[skeleton_index];
  std::vector<Clip> bound;
  bound.reserve(clip_indices.size());
  std::vector<BakedClip> baked;
  for (int index : clip_indices) {
    bound.push_back(bind(doc.clips[index], skeleton));
    const Clip& clip = bound.back();
    BakedClip out;
    out.name = clip.name;
    out.replaces = index;
    out.skeleton = skeleton_index;
    out.source_clip = &doc.clips[index];
    const float fps = o.fps > 0.0f ? o.fps : key_rate(clip);
    if (Status s = check_frame_budget(o.file, clip, fps, skeleton.joint_count()); !s)
      return fail(s.error());
    out.times = frame_times(clip, fps);
    out.frames.resize(out.times.size() * skeleton.joint_count());
    SamplingCache cache;
    cache.reset(clip);
    for (std::size_t f = 0; f < out.times.size(); ++f) {
      sample(clip, skeleton, out.times[f], cache,
             std::span(out.frames).subspan(f * skeleton.joint_count(), skeleton.joint_count()));
    }
    baked.push_back(std::move(out));
  }
  if (auto written = write_gltf(doc, baked, o.output); !written) return fail(written.error());
  for (const BakedClip& b : baked)
    std::printf("%s: \"%s\" resampled, %zu frames\n", o.output.c_str(), b.name.c_str(),
                b.times.size());
  return exit_ok;
}

}  // namespace

void add_resample_command(CLI::App& app, Run& run) {
  auto options = std::make_shared<ResampleOptions>();
  CLI::App* cmd = app.add_subcommand(
      "resample", "Write a copy of a glTF file with its clips re-keyed (LINEAR)");
  cmd->add_option("file", options->file, "glTF file (.gltf or .glb)")
      ->required()
      ->check(non_empty_path());
  cmd->add_option("--output,-o", options->output, "Output .glb or .gltf (never the input)")
      ->required()
      ->check(non_empty_path());
  cmd->add_option("--skin", options->skin, "Skeleton by skin name or index (default: 0)");
  cmd->add_option("--clip", options->clip, "Only this clip (default: all)");
  CLI::Option* fps = cmd->add_option("--fps", options->fps,
                                     "Key rate, 1 to 1000 (default: each clip's own key rate)");
  cmd->callback([&run, options, fps] {
    options->fps_given = fps->count() > 0;
    run = [options] { return run_resample(*options); };
  });
}

}  // namespace ikg::cli
