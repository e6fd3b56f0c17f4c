// GraphFile: a graph file (JSON, docs/graph-format.md) parsed, before it meets a skeleton.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ikg/runtime/result.h"

namespace ikg {

// The version this build reads and writes: the value of the file's "ikgraph" key.
inline constexpr int graph_format_version = 1;

// "@id" or "@id.pin": another node's output.
struct Link {
  std::string node;
  std::string pin;  // empty: the node's first output
};

// One key of a node other than "type" and "doc": a pin or parameter and its value.
struct NodeField {
  std::string key;
  std::optional<Link> link;  // set when the value is a link
  std::string literal;  // otherwise the constant as compact JSON ("0.5", "[0,1,0]", "\"foot_l\"")
};

struct NodeSpec {
  std::string id;    // the key in "nodes": an identifier ([A-Za-z_][A-Za-z0-9_]*)
  std::string type;  // node type name, resolved by the compiler against a registry
  std::string doc;
  std::vector<NodeField> fields;  // in file order
};

// Parsing checks the shape only (version, object structure, ids, link syntax); the compiler checks
// everything that needs node types or a skeleton. Nodes stay in file order, so that everything
// derived from a graph (errors, schedule, DOT) is the same byte for byte on every run.
struct GraphFile {
  std::string name;  // how messages name the file: the path as given, or a caller's label
  // What relative paths inside the file (a heightfield, say) are relative to: the file's folder
  // when loaded from disk; empty for in-memory graphs, which resolve against the current folder.
  std::filesystem::path folder;
  int version = graph_format_version;
  std::string doc;
  std::vector<NodeSpec> nodes;

  // Index of the node with that id, or -1.
  int find(std::string_view id) const;
};

// Parses graph JSON. `name` prefixes every message. All shape errors are reported at once, one per
// line of the Error's message.
Result<GraphFile> parse_graph(std::string_view text, std::string name);

// Reads and parses a graph file; messages name the path as given.
Result<GraphFile> load_graph(const std::filesystem::path& path);

}  // namespace ikg
