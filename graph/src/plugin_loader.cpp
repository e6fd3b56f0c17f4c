// Plugin loader: descriptors (*.plugin.json), module loading (dlopen) and registration.
#include "ikg/graph/plugin_loader.h"

#include <dlfcn.h>

#include <algorithm>
#include <cassert>
#include <cctype>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <system_error>
#include <utility>

#include "ikg/runtime/json_limits.h"

namespace ikg {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

constexpr std::string_view descriptor_suffix = ".plugin.json";
constexpr int descriptor_file_version = 1;

// Collects "FILE: KEY: message" lines, the way the graph parser does.
class Errors {
 public:
  void add(std::string line) {
    if (!text_.empty()) text_ += '\n';
    text_ += std::move(line);
  }
  void add(const Error& error) { add(error.message); }
  bool empty() const { return text_.empty(); }
  Error error() const { return Error{text_}; }

 private:
  std::string text_;
};

bool is_identifier(std::string_view s) {
  if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
  });
}

bool is_descriptor(const fs::path& path) {
  const std::string name = path.filename().string();
  return name.size() > descriptor_suffix.size() && name.ends_with(descriptor_suffix);
}

// dlerror() text on one line: a message must stay one line even when the loader's is not.
std::string one_line(const char* text) {
  std::string s = text ? text : "unknown error";
  std::replace(s.begin(), s.end(), '\n', ' ');
  return s;
}

// The descriptor's keys, checked one at a time so that every problem is reported in one run.
class DescriptorReader {
 public:
  explicit DescriptorReader(const fs::path& file) : name_(file.string()) { desc_.file = file; }

  Result<PluginDescriptor> read(const std::string& text) {
    if (auto why = json_depth_problem(text)) return Error{name_ + ": " + *why};
    Json root;
    try {
      root = Json::parse(text);
    } catch (const Json::exception& e) {  // a syntax error, or a number beyond double (1e400)
      return Error{name_ + ": invalid JSON: " + json_error_text(e.what())};
    }
    if (!root.is_object()) return Error{name_ + ": a plugin descriptor must be a JSON object"};

    static const char* const known[] = {"FileVersion", "Name",        "FriendlyName", "Version",
                                        "VersionName", "Description", "CreatedBy",    "ApiVersion",
                                        "Modules",     "NodeTypes"};
    for (const auto& [key, value] : root.items()) {
      if (std::none_of(std::begin(known), std::end(known), [&](const char* k) { return key == k; }))
        error(key, "unknown key (see docs/plugins.md)");
    }

    if (integer(root, "FileVersion", desc_.file_version) &&
        desc_.file_version != descriptor_file_version) {
      error("FileVersion", "version " + std::to_string(desc_.file_version) +
                               ", this ikgraph reads version " +
                               std::to_string(descriptor_file_version));
    }
    if (string(root, "Name", desc_.name, true) && !is_identifier(desc_.name))
      error("Name",
            shortened(Json(desc_.name).dump()) + " is not an identifier ([A-Za-z_][A-Za-z0-9_]*)");
    string(root, "FriendlyName", desc_.friendly_name, false);
    if (integer(root, "Version", desc_.version) && desc_.version < 0)
      error("Version", "must be >= 0");
    string(root, "VersionName", desc_.version_name, false);
    string(root, "Description", desc_.description, false);
    std::string created_by;
    string(root, "CreatedBy", created_by, false);
    if (integer(root, "ApiVersion", desc_.api_version) && desc_.api_version != plugin_api_version) {
      error("ApiVersion", "plugin built for API " + std::to_string(desc_.api_version) +
                              ", this ikgraph has API " + std::to_string(plugin_api_version));
    }
    modules(root);
    node_types(root);
    if (!errors_.empty()) return errors_.error();
    return std::move(desc_);
  }

 private:
  void error(const std::string& key, const std::string& message) {
    errors_.add(name_ + ": " + key + ": " + message);
  }

  bool integer(const Json& object, const char* key, int& out) {
    if (!object.contains(key)) {
      error(key, "missing (an integer)");
      return false;
    }
    const Json& v = object[key];
    if (!v.is_number_integer()) {
      error(key, "must be an integer, not " + shortened(v.dump()));
      return false;
    }
    // Read as an int, 4294967297 wrapped to 1: a FileVersion of 1.
    const double d = v.get<double>();
    if (!(d >= std::numeric_limits<int>::min() && d <= std::numeric_limits<int>::max())) {
      error(key, shortened(v.dump()) + " is out of range (a 32-bit integer)");
      return false;
    }
    out = v.get<int>();
    return true;
  }

  bool string(const Json& object, const std::string& key, std::string& out, bool required,
              const std::string& where = "") {
    const std::string field = where.empty() ? key : where + "." + key;
    if (!object.contains(key)) {
      if (required) error(field, "missing (a string)");
      return false;
    }
    const Json& v = object[key];
    if (!v.is_string()) {
      error(field, "must be a string, not " + shortened(v.dump()));
      return false;
    }
    out = v.get<std::string>();
    if (required && out.empty()) {
      error(field, "must not be empty");
      return false;
    }
    return true;
  }

  void modules(const Json& root) {
    if (!root.contains("Modules")) return error("Modules", "missing (a list of modules)");
    const Json& list = root["Modules"];
    if (!list.is_array() || list.empty())
      return error("Modules", "must be a non-empty list of {\"Name\", \"Type\", \"Library\"}");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string where = "Modules[" + std::to_string(i) + "]";
      const Json& m = list[i];
      if (!m.is_object()) {
        error(where, "must be an object {\"Name\", \"Type\", \"Library\"}");
        continue;
      }
      for (const auto& [key, value] : m.items()) {
        if (key != "Name" && key != "Type" && key != "Library")
          error(where + "." + key, "unknown key (a module has Name, Type and Library)");
      }
      PluginModuleDesc module;
      string(m, "Name", module.name, true, where);
      if (string(m, "Type", module.type, true, where) && module.type != "Runtime")
        error(where + ".Type",
              shortened(Json(module.type).dump()) + ": this ikgraph loads \"Runtime\" modules");
      std::string library;
      if (string(m, "Library", library, true, where)) module.library = library;
      desc_.modules.push_back(std::move(module));
    }
  }

  void node_types(const Json& root) {
    if (!root.contains("NodeTypes")) return error("NodeTypes", "missing (a list of type names)");
    const Json& list = root["NodeTypes"];
    if (!list.is_array() || list.empty())
      return error("NodeTypes", "must be a non-empty list of node type names");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string where = "NodeTypes[" + std::to_string(i) + "]";
      if (!list[i].is_string()) {
        error(where, "must be a string, not " + shortened(list[i].dump()));
        continue;
      }
      std::string type = list[i].get<std::string>();
      if (std::find(desc_.node_types.begin(), desc_.node_types.end(), type) !=
          desc_.node_types.end()) {
        error(where, shortened(Json(type).dump()) + " is listed twice");
        continue;
      }
      desc_.node_types.push_back(std::move(type));
    }
  }

  std::string name_;
  PluginDescriptor desc_;
  Errors errors_;
};

// A node type a module registered, and which module of the plugin it came from.
struct StagedType {
  NodeType type;
  std::size_t module = 0;
};

}  // namespace

Result<PluginDescriptor> read_plugin_descriptor(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) {
    return Error{file.string() + ": " +
                 (fs::exists(file, ec) ? "not a file" : "no such plugin descriptor")};
  }
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in) return Error{file.string() + ": cannot be read"};
  return DescriptorReader(file).read(text.str());
}

PluginSet::PluginSet(PluginSet&& other) noexcept
    : plugins_(std::move(other.plugins_)), handles_(std::move(other.handles_)) {
  other.handles_.clear();
}

PluginSet& PluginSet::operator=(PluginSet&& other) noexcept {
  if (this != &other) {
    for (void* h : handles_) dlclose(h);
    plugins_ = std::move(other.plugins_);
    handles_ = std::move(other.handles_);
    other.handles_.clear();
  }
  return *this;
}

// RTLD_NODELETE keeps the code mapped after dlclose (see the class comment), so closing here only
// releases the handles' reference counts.
PluginSet::~PluginSet() {
  for (void* h : handles_) dlclose(h);
}

Status PluginSet::load(const fs::path& descriptor_file, NodeRegistry& registry) {
  Result<PluginDescriptor> read = read_plugin_descriptor(descriptor_file);
  if (!read) return read.error();
  PluginDescriptor& desc = *read;
  const std::string file = descriptor_file.string();

  Errors errors;
  std::vector<void*> opened;
  LoadedPlugin loaded;
  std::vector<StagedType> staged;
  // Each module registers into a registry of its own first: nothing reaches `registry` until the
  // whole plugin has been checked, and each type is known to come from one module.
  std::vector<NodeRegistry> staging(desc.modules.size());
  for (std::size_t i = 0; i < desc.modules.size(); ++i) {
    const PluginModuleDesc& module = desc.modules[i];
    const std::string where = file + ": Modules[" + std::to_string(i) + "]";
    const fs::path library = module.library.is_absolute()
                                 ? module.library
                                 : descriptor_file.parent_path() / module.library;
    std::error_code ec;
    if (!fs::is_regular_file(library, ec)) {
      errors.add(where + ".Library: " + library.string() + ": module not found");
      continue;
    }
    // A path with a '/' makes dlopen take it as is instead of searching LD_LIBRARY_PATH.
    const fs::path open_path = library.has_parent_path() ? library : fs::path(".") / library;
    void* handle = dlopen(open_path.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (handle == nullptr) {
      errors.add(where + ".Library: dlopen failed: " + one_line(dlerror()));
      continue;
    }
    opened.push_back(handle);
    loaded.libraries.push_back(library);
    dlerror();
    auto entry = reinterpret_cast<PluginEntryPoint>(dlsym(handle, plugin_entry_point));
    if (entry == nullptr) {
      errors.add(where + ": " + library.filename().string() + " has no entry point " +
                 plugin_entry_point + " (define it with IKG_DEFINE_PLUGIN)");
      continue;
    }
    const int built_for = entry(&staging[i], plugin_api_version);
    if (built_for == -1) {
      errors.add(where + ": " + library.filename().string() +
                 ": the module failed to register its node types");
      continue;
    }
    if (built_for != plugin_api_version) {
      errors.add(where + ": " + library.filename().string() + ": module built for API " +
                 std::to_string(built_for) + ", this ikgraph has API " +
                 std::to_string(plugin_api_version));
      continue;
    }
    for (const NodeType& t : staging[i].types()) staged.push_back({t, i});
  }

  if (errors.empty()) {
    for (const StagedType& s : staged) {
      const std::string& type = s.type.descriptor->type;
      const std::string& module = desc.modules[s.module].name;
      if (std::find(desc.node_types.begin(), desc.node_types.end(), type) == desc.node_types.end())
        errors.add(file + ": NodeTypes: module " + module + " registers \"" + type +
                   "\", which is not listed");
      for (const StagedType& other : staged) {
        if (&other == &s) break;
        if (other.type.descriptor->type == type)
          errors.add(file + ": NodeTypes: \"" + type + "\" is registered by both module " +
                     desc.modules[other.module].name + " and module " + module);
      }
      if (const NodeType* existing = registry.find(type)) {
        errors.add(file + ": NodeTypes: \"" + type + "\" of module " + module +
                   " is already registered by module " + existing->module);
      }
    }
    for (const std::string& listed : desc.node_types) {
      if (std::none_of(staged.begin(), staged.end(),
                       [&](const StagedType& s) { return s.type.descriptor->type == listed; }))
        errors.add(file + ": NodeTypes: \"" + listed + "\" is listed but no module registers it");
    }
  }

  if (!errors.empty()) {
    for (void* h : opened) dlclose(h);
    return errors.error();
  }
  for (const StagedType& s : staged) {
    // Checked above: the descriptor passed the module's own add() and the name is free.
    Status added = registry.add(*s.type.descriptor, s.type.factory, desc.name);
    assert(added.ok());
    (void)added;
  }
  loaded.descriptor = std::move(desc);
  plugins_.push_back(std::move(loaded));
  handles_.insert(handles_.end(), opened.begin(), opened.end());
  return Ok{};
}

std::vector<fs::path> plugin_search_folders(const fs::path& executable_dir) {
  std::vector<fs::path> folders;
  folders.push_back(executable_dir / "plugins");
  if (const char* env = std::getenv("IKGRAPH_PLUGIN_PATH")) {
    std::string_view rest = env;
    for (;;) {
      const std::size_t colon = rest.find(':');
      const std::string_view entry = rest.substr(0, colon);
      if (!entry.empty()) folders.emplace_back(entry);
      if (colon == std::string_view::npos) break;
      rest.remove_prefix(colon + 1);
    }
  }
  return folders;
}

Result<std::vector<fs::path>> find_plugin_descriptors(std::span<const fs::path> search_folders,
                                                      std::span<const fs::path> explicit_paths,
                                                      bool first_folder_optional) {
  Errors errors;
  std::vector<fs::path> found;
  std::vector<fs::path> seen;  // canonical paths, so that one file is loaded once
  auto add = [&](const fs::path& path) {
    std::error_code ec;
    fs::path canonical = fs::weakly_canonical(path, ec);
    if (ec) canonical = path;
    if (std::find(seen.begin(), seen.end(), canonical) != seen.end()) return;
    seen.push_back(canonical);
    found.push_back(path);
  };
  // Descriptors directly in `folder` and one level down, sorted so that loading order (and so the
  // palette's order) is the same on every machine.
  auto scan = [&](const fs::path& folder) {
    std::vector<fs::path> here;
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(folder, ec)) {
      if (e.is_regular_file(ec) && is_descriptor(e.path())) {
        here.push_back(e.path());
      } else if (e.is_directory(ec)) {
        std::error_code sub_ec;
        for (const fs::directory_entry& s : fs::directory_iterator(e.path(), sub_ec)) {
          if (s.is_regular_file(sub_ec) && is_descriptor(s.path())) here.push_back(s.path());
        }
      }
    }
    std::sort(here.begin(), here.end());
    for (const fs::path& p : here) add(p);
    return here.size();
  };

  for (std::size_t i = 0; i < search_folders.size(); ++i) {
    std::error_code ec;
    if (fs::is_directory(search_folders[i], ec)) {
      scan(search_folders[i]);
    } else if (!(i == 0 && first_folder_optional)) {
      errors.add("IKGRAPH_PLUGIN_PATH: " + search_folders[i].string() + ": no such folder");
    }
  }
  for (const fs::path& path : explicit_paths) {
    std::error_code ec;
    if (fs::is_directory(path, ec)) {
      if (scan(path) == 0)
        errors.add(path.string() + ": no *.plugin.json in this folder or its subfolders");
    } else if (fs::is_regular_file(path, ec)) {
      if (is_descriptor(path))
        add(path);
      else
        errors.add(path.string() + ": not a plugin descriptor (*.plugin.json)");
    } else {
      errors.add(path.string() + ": no such plugin descriptor or folder");
    }
  }
  if (!errors.empty()) return errors.error();
  return found;
}

Result<PluginSet> load_plugins(std::span<const fs::path> explicit_paths,
                               const fs::path& executable_dir, NodeRegistry& registry) {
  const std::vector<fs::path> folders = plugin_search_folders(executable_dir);
  Result<std::vector<fs::path>> descriptors = find_plugin_descriptors(folders, explicit_paths);
  if (!descriptors) return descriptors.error();
  PluginSet set;
  Errors errors;
  for (const fs::path& d : *descriptors) {
    if (Status s = set.load(d, registry); !s) errors.add(s.error());
  }
  if (!errors.empty()) return errors.error();
  return set;
}

fs::path executable_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

}  // namespace ikg
