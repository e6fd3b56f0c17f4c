#include "graph_job.h"

#include <atomic>
#include <nlohmann/json.hpp>
#include <optional>

namespace ikg::cli {

JobFiles load_job_files(const std::filesystem::path& graph_path,
                        const std::filesystem::path& input) {
  auto graph_file = load_graph(graph_path);
  auto document = graph_file ? load_gltf(input) : Result<GltfDocument>(graph_file.error());
  return JobFiles{std::move(graph_file), std::move(document)};
}

Result<std::unique_ptr<GraphJob>> prepare_graph(const std::filesystem::path& graph_path,
                                                const std::filesystem::path& input,
                                                const std::string& skin) {
  // The files first: another thread may still be loading the plugins.
  return prepare_graph(load_job_files(graph_path, input), skin, "", 0.0f);
}

Result<std::unique_ptr<GraphJob>> prepare_graph(JobFiles files, const std::string& skin,
                                                const std::string& clip, float fps) {
  // A plugin that failed to load is the error reported first.
  auto registry = node_registry();
  if (!registry) return registry.error();
  auto& graph_file = files.graph_file;
  auto& loaded = files.document;
  if (!graph_file) return graph_file.error();
  if (!loaded) return loaded.error();

  auto job = std::make_unique<GraphJob>();
  job->document = std::move(*loaded);
  auto chosen = job->document.choose_skeleton(skin);
  if (!chosen) return chosen.error();
  job->skeleton = *chosen;
  for (const Clip& c : job->document.clips) job->clips.push_back(bind(c, job->target_skeleton()));
  if (!clip.empty()) {
    auto found = job->document.find_clip(clip);
    if (!found) return found.error();
    job->clip = *found;
  }

  job->graph_file = std::move(*graph_file);
  job->registry = *registry;
  job->fps = fps;
  // Only for the clip asked for: another clip, too long to plan over at `fps`, cannot fail it.
  auto compiled = job->compile_for(job->clip);
  if (!compiled) return compiled.error();
  job->graph = std::move(*compiled);
  return job;
}

Result<CompiledGraphPtr> GraphJob::compile_for(int clip) const {
  CompileTarget target;
  target.skeleton = &target_skeleton();
  target.clips = clips;
  target.main_clip = clip;
  target.fps = fps;
  return compile(graph_file, target, *registry);
}

std::vector<std::filesystem::path>& plugin_paths() {
  static std::vector<std::filesystem::path> paths;
  return paths;
}

namespace {
std::atomic<bool> registry_loaded{false};
}

bool node_registry_loaded() {
  return registry_loaded.load(std::memory_order_acquire);
}

Result<const NodeRegistry*> node_registry() {
  struct Loaded {
    NodeRegistry registry;
    PluginSet plugins;
    std::optional<Error> error;
  };
  // Loaded by the first thread that asks (a bake's first task); the others wait for it. Never
  // destroyed: the plugins stay loaded for the process, and their descriptors and factories live
  // in the modules.
  static const Loaded* const loaded = [] {
    auto* l = new Loaded;
    register_core_nodes(l->registry);
    auto found = load_plugins(plugin_paths(), executable_dir(), l->registry);
    if (found)
      l->plugins = std::move(*found);
    else
      l->error = found.error();
    registry_loaded.store(true, std::memory_order_release);
    return l;
  }();
  if (loaded->error) return *loaded->error;
  return &loaded->registry;
}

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

}  // namespace ikg::cli
