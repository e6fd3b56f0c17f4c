// Graph files: JSON text → GraphFile, checking the shape (docs/graph-format.md).
#include "ikg/graph/graph_file.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "ikg/runtime/json_limits.h"

namespace ikg {

namespace {

using Json = nlohmann::ordered_json;  // keeps the file's key order: deterministic everything

bool is_identifier(std::string_view s) {
  if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  for (char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  }
  return true;
}

class Parser {
 public:
  explicit Parser(std::string name) : name_(std::move(name)) {}

  void error(const std::string& path, const std::string& message) {
    if (!errors_.empty()) errors_ += '\n';
    errors_ += name_ + ": " + (path.empty() ? "" : path + ": ") + message;
  }

  Result<GraphFile> parse(std::string_view text) {
    Json root;
    // nlohmann keeps the last of two equal keys silently: a second node with the same id, or a
    // pin given twice, would vanish without a word. The keys seen in each open object, in order.
    std::vector<std::vector<std::string>> open_objects;
    std::string duplicate;
    const auto find_duplicates = [&](int, Json::parse_event_t event, Json& parsed) {
      if (event == Json::parse_event_t::object_start) {
        open_objects.emplace_back();
      } else if (event == Json::parse_event_t::object_end) {
        if (!open_objects.empty()) open_objects.pop_back();
      } else if (event == Json::parse_event_t::key && !open_objects.empty()) {
        std::vector<std::string>& keys = open_objects.back();
        const std::string key = parsed.get<std::string>();
        if (duplicate.empty() && std::find(keys.begin(), keys.end(), key) != keys.end()) {
          for (std::size_t d = 0; d + 1 < open_objects.size(); ++d)
            if (!open_objects[d].empty()) duplicate += open_objects[d].back() + ".";
          duplicate += key;
        }
        keys.push_back(key);
      }
      return true;
    };
    if (auto why = json_depth_problem(text)) return Error{name_ + ": " + *why};
    try {
      root = Json::parse(text.begin(), text.end(), find_duplicates);
    } catch (const Json::exception& e) {  // a syntax error, or a number beyond double (1e400)
      return Error{name_ + ": invalid JSON: " + json_error_text(e.what())};
    }
    if (!duplicate.empty())
      return Error{name_ + ": " + duplicate + ": given twice (keys of an object must differ)"};
    GraphFile graph;
    graph.name = name_;
    if (!root.is_object()) return Error{name_ + ": the graph must be a JSON object"};

    for (const auto& [key, value] : root.items()) {
      if (key != "ikgraph" && key != "doc" && key != "nodes")
        error(key, "unknown key (a graph has \"ikgraph\", \"doc\" and \"nodes\")");
    }
    if (!root.contains("ikgraph")) {
      error("ikgraph", "missing: the format version, " + std::to_string(graph_format_version));
    } else if (!root["ikgraph"].is_number_integer()) {
      error("ikgraph", "must be an integer version, " + std::to_string(graph_format_version));
    } else if (root["ikgraph"].get<long long>() != graph_format_version) {
      error("ikgraph", "version " + root["ikgraph"].dump() +
                           " is not supported (this build reads " +
                           std::to_string(graph_format_version) + ")");
    }
    if (root.contains("doc")) {
      if (root["doc"].is_string())
        graph.doc = root["doc"].get<std::string>();
      else
        error("doc", "must be a string");
    }
    if (!root.contains("nodes")) {
      error("nodes", "missing: an object of nodes keyed by id");
    } else if (!root["nodes"].is_object()) {
      error("nodes", "must be an object of nodes keyed by id");
    } else {
      for (const auto& [id, node] : root["nodes"].items()) parse_node(id, node, graph);
    }
    if (!errors_.empty()) return Error{errors_};
    return graph;
  }

 private:
  void parse_node(const std::string& id, const Json& node, GraphFile& graph) {
    const std::string path = "nodes." + id;
    if (!is_identifier(id)) {
      error(path, "node id must be an identifier (letters, digits, _; not starting with a digit)");
      return;
    }
    if (!node.is_object()) {
      error(path, "a node must be an object with a \"type\"");
      return;
    }
    NodeSpec spec;
    spec.id = id;
    for (const auto& [key, value] : node.items()) {
      const std::string field_path = path + "." + key;
      if (key == "type") {
        if (value.is_string())
          spec.type = value.get<std::string>();
        else
          error(field_path, "must be a string naming a node type");
        continue;
      }
      if (key == "doc") {
        if (value.is_string())
          spec.doc = value.get<std::string>();
        else
          error(field_path, "must be a string");
        continue;
      }
      NodeField field;
      field.key = key;
      if (value.is_string()) {
        const auto& s = value.get_ref<const std::string&>();
        if (s.rfind("@@", 0) == 0) {
          field.literal = Json(s.substr(1)).dump();  // "@@x" is the literal text "@x"
        } else if (s.rfind('@', 0) == 0) {
          Link link;
          const auto dot = s.find('.');
          link.node = s.substr(1, dot == std::string::npos ? std::string::npos : dot - 1);
          if (dot != std::string::npos) link.pin = s.substr(dot + 1);
          if (!is_identifier(link.node) || (dot != std::string::npos && !is_identifier(link.pin))) {
            error(field_path,
                  "bad link " + shortened(value.dump()) + " (expected \"@id\" or \"@id.pin\")");
            continue;
          }
          field.link = std::move(link);
        } else {
          field.literal = value.dump();
        }
      } else {
        field.literal = value.dump();
      }
      spec.fields.push_back(std::move(field));
    }
    if (!node.contains("type")) error(path, "missing \"type\"");
    graph.nodes.push_back(std::move(spec));
  }

  std::string name_;
  std::string errors_;
};

}  // namespace

int GraphFile::find(std::string_view id) const {
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    if (nodes[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

Result<GraphFile> parse_graph(std::string_view text, std::string name) {
  return Parser(std::move(name)).parse(text);
}

Result<GraphFile> load_graph(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    return Error{path.string() + ": not a regular file (a graph file)"};
  std::ifstream file(path, std::ios::binary);
  if (!file) return Error{path.string() + ": cannot open the graph file"};
  std::ostringstream text;
  text << file.rdbuf();
  if (!file && !file.eof()) return Error{path.string() + ": cannot read the graph file"};
  Result<GraphFile> graph = parse_graph(text.str(), path.string());
  if (graph) graph->folder = path.parent_path();
  return graph;
}

}  // namespace ikg
