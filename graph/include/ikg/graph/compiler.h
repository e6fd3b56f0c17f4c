// Compiler: a parsed graph + a skeleton + clips → a checked, ordered, allocated program.
#pragma once

#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ikg/graph/graph_file.h"
#include "ikg/graph/node.h"
#include "ikg/graph/registry.h"
#include "ikg/runtime/clip.h"
#include "ikg/runtime/result.h"
#include "ikg/runtime/skeleton.h"

namespace ikg {

// What a graph is compiled against. Both must outlive the compiled graph (nodes keep pointers).
struct CompileTarget {
  const Skeleton* skeleton = nullptr;
  std::span<const Clip> clips;  // bound to the skeleton (bind()); SampleClip picks by name or index
  // The clip a SampleClip without a "clip" parameter samples: the one being baked or tested, so
  // that one graph serves every clip of a file (`bake --all-clips`). An index into clips.
  int main_clip = 0;
  // The rate main_clip will be evaluated at (bake --fps), for what nodes plan at compile from the
  // pose reaching them (NodeCompileContext::incoming_clip); 0: main_clip's key rate, as a bake.
  float fps = 0.0f;
};

// Where one input of a compiled node reads from.
struct InputBinding {
  int source_node = -1;    // the linked node (index in CompiledGraph::nodes()), -1 for a constant
  int source_output = -1;  // the output pin of source_node
  std::int32_t slot = -1;  // in the value buffer of the pin's storage class
};

struct CompiledNode {
  std::string id;
  std::string doc;
  const NodeType* type = nullptr;
  std::unique_ptr<Node> node;
  std::vector<InputBinding> inputs;        // per descriptor input
  std::vector<std::int32_t> output_slots;  // per descriptor output
  int order = -1;  // position in the schedule; -1 when culled (does not reach the output)

  const NodeDescriptor& descriptor() const { return *type->descriptor; }
  bool live() const { return order >= 0; }
};

// The immutable result of compiling: nodes bound to the skeleton, the schedule and the layout of
// every per-frame buffer. Evaluate it through a GraphInstance (evaluator.h); any number of
// instances may share one compiled graph.
class CompiledGraph {
 public:
  const std::string& file() const { return file_; }
  const std::string& doc() const { return doc_; }
  const Skeleton& skeleton() const { return *skeleton_; }
  std::span<const Clip> clips() const { return clips_; }

  // Every node of the file, in file order, live and culled.
  const std::vector<CompiledNode>& nodes() const { return nodes_; }
  // Indices into nodes(): the live nodes in evaluation order (producers before consumers).
  const std::vector<int>& schedule() const { return schedule_; }
  int output_node() const { return output_node_; }
  // The pose slot OutputPose reads: the graph's result.
  std::int32_t output_pose_slot() const { return output_pose_slot_; }
  int find_node(std::string_view id) const;

  // Every buffer but the poses, constants written in; an instance starts as a copy.
  const ValueStore& initial_values() const { return initial_; }
  int pose_count() const { return pose_count_; }

 private:
  friend class GraphCompiler;
  std::string file_;
  std::string doc_;
  const Skeleton* skeleton_ = nullptr;
  std::span<const Clip> clips_;
  std::vector<CompiledNode> nodes_;
  std::vector<int> schedule_;
  int output_node_ = -1;
  std::int32_t output_pose_slot_ = -1;
  ValueStore initial_;
  int pose_count_ = 0;
  // Clips made at compile from what reaches a node (NodeCompileContext::incoming_clip).
  std::vector<std::unique_ptr<const Clip>> incoming_clips_;
};

using CompiledGraphPtr = std::shared_ptr<const CompiledGraph>;

// parse → resolve types and links → check → bind bones → order and cull → lay out buffers. Every
// error of the graph is reported in one run, one line each ("FILE: nodes.ID.PIN: what is wrong"),
// in file order; the Error's message holds them separated by '\n'.
Result<CompiledGraphPtr> compile(const GraphFile& graph, const CompileTarget& target,
                                 const NodeRegistry& registry = core_registry());

// load_graph() then compile().
Result<CompiledGraphPtr> compile_file(const std::filesystem::path& path,
                                      const CompileTarget& target,
                                      const NodeRegistry& registry = core_registry());

// The lines of a compile or parse error (its message split at '\n').
std::vector<std::string> error_lines(const Error& error);

}  // namespace ikg
