// GraphJob: a glTF input and a graph compiled against one of its skeletons, as commands use them.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "ikg/graph/compiler.h"
#include "ikg/graph/plugin_loader.h"
#include "ikg/graph/registry.h"
#include "ikg/runtime/gltf.h"

namespace ikg::cli {

struct GraphJob {
  GltfDocument document;
  int skeleton = 0;
  std::vector<Clip> clips;  // every clip of the document, bound to the skeleton
  GraphFile graph_file;
  const NodeRegistry* registry = nullptr;
  int clip = 0;            // the clip `graph` is compiled for (its main clip)
  CompiledGraphPtr graph;  // compiled with clips[clip] as the main clip
  float fps = 0.0f;        // the rate its clips are baked at (CompileTarget::fps); 0: key rates

  const Skeleton& target_skeleton() const { return document.skeletons[skeleton]; }
  // The graph compiled with clips[clip] as the main clip (what SampleClip without "clip" plays).
  Result<CompiledGraphPtr> compile_for(int clip) const;
};

// A job's two files, loaded: what needs no plugins, so a thread can read them while another is
// still loading the plugins.
struct JobFiles {
  Result<GraphFile> graph_file;
  Result<GltfDocument> document;  // not loaded when the graph file failed
};
JobFiles load_job_files(const std::filesystem::path& graph_path,
                        const std::filesystem::path& input);

// Loads `input`, picks the skeleton (`skin`: name or index, empty for 0), binds its clips and
// compiles `graph_path` against them, the first clip as the main clip. Errors: one line per
// problem, the file named in each. The job is heap-allocated because the compiled graph points
// into it.
Result<std::unique_ptr<GraphJob>> prepare_graph(const std::filesystem::path& graph_path,
                                                const std::filesystem::path& input,
                                                const std::string& skin);
// The same from files already loaded, with `clip` as the main clip (name or index, empty for the
// first), for baking at `fps` (0: each clip's key rate).
Result<std::unique_ptr<GraphJob>> prepare_graph(JobFiles files, const std::string& skin,
                                                const std::string& clip, float fps);

// The files a graph reads by name (a heightfield, say): its string parameters that name an existing
// file, resolved as the compiler resolves them, with the element that names each. Commands that
// write files refuse to write over these.
std::vector<std::pair<std::filesystem::path, std::string>> files_read_by(const GraphFile& graph);

// `--plugin PATH` values, set while parsing the command line.
std::vector<std::filesystem::path>& plugin_paths();

// The registry commands compile with: the core nodes, then every plugin found beside the
// executable, on IKGRAPH_PLUGIN_PATH and given with --plugin. Loaded once.
Result<const NodeRegistry*> node_registry();
// Whether node_registry() has finished loading, so that a call returns without waiting.
bool node_registry_loaded();

}  // namespace ikg::cli
