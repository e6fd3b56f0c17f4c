// Plugin loader: finds *.plugin.json descriptors, loads their modules, registers their node types.
#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "ikg/graph/registry.h"
#include "ikg/runtime/result.h"

namespace ikg {

// The plugin ABI version of this build. A module is C++ code handed our NodeRegistry,
// NodeDescriptor and Node types across the entry point, so any change to their layout or virtual
// functions bumps it; a module built for another version is refused before it touches the registry.
inline constexpr int plugin_api_version = 2;

// The C entry point every plugin module exports (docs/plugins.md):
//   extern "C" int ikg_register_nodes(ikg::NodeRegistry* registry, int api_version);
// `api_version` is the host's plugin_api_version. The module returns the plugin_api_version it was
// built with; it calls registry->add() for its node types only when the two are equal, and returns
// -1 when an add() failed (a bug in one of its descriptors). Define it with IKG_DEFINE_PLUGIN.
inline constexpr const char* plugin_entry_point = "ikg_register_nodes";
using PluginEntryPoint = int (*)(NodeRegistry* registry, int api_version);

// One "Modules" entry of a descriptor.
struct PluginModuleDesc {
  std::string name;               // "ikg_ik_plugin": for messages
  std::string type;               // "Runtime", the only type this build loads
  std::filesystem::path library;  // as written; relative paths are from the descriptor's folder
};

// A *.plugin.json file, read and checked (the keys are documented in docs/plugins.md).
struct PluginDescriptor {
  std::filesystem::path file;  // the descriptor's path as found; messages name it
  int file_version = 1;
  std::string name;  // "IK": the module name of its node types in the registry
  std::string friendly_name;
  int version = 0;
  std::string version_name;
  std::string description;
  int api_version = 0;
  std::vector<PluginModuleDesc> modules;
  std::vector<std::string> node_types;  // exactly the types its modules register
};

// Reads and checks a descriptor: JSON, known keys, types, values (FileVersion 1, ApiVersion equal
// to plugin_api_version). Every problem is one line, "FILE: KEY: what is wrong", all in one Error.
Result<PluginDescriptor> read_plugin_descriptor(const std::filesystem::path& file);

// One loaded plugin: its descriptor and the module handles (dlopen) it holds.
struct LoadedPlugin {
  PluginDescriptor descriptor;
  std::vector<std::filesystem::path> libraries;  // resolved module paths, in descriptor order
};

// The plugins loaded into a registry. A module's code stays mapped until the process exits, even
// after this object is gone (modules are opened RTLD_NODELETE): the registry holds pointers to the
// module's descriptors and factories, and compiled graphs hold its nodes, so unloading is never
// safe while either lives, and the order in which callers destroy them does not matter.
class PluginSet {
 public:
  PluginSet() = default;
  PluginSet(PluginSet&& other) noexcept;
  PluginSet& operator=(PluginSet&& other) noexcept;
  PluginSet(const PluginSet&) = delete;
  PluginSet& operator=(const PluginSet&) = delete;
  ~PluginSet();

  // Reads the descriptor, opens each module, calls its entry point on a staging registry, checks
  // the registered types against the descriptor's NodeTypes, then adds them to `registry` under the
  // plugin's Name — all or nothing: on any error `registry` is unchanged. Errors: the descriptor's
  // (read_plugin_descriptor), module not found, dlopen failure (with dlerror's text), entry point
  // missing, module built for another API version, registration failed, NodeTypes mismatch, a node
  // type already in `registry` (naming both plugins).
  Status load(const std::filesystem::path& descriptor_file, NodeRegistry& registry);

  const std::vector<LoadedPlugin>& plugins() const { return plugins_; }

 private:
  std::vector<LoadedPlugin> plugins_;
  std::vector<void*> handles_;
};

// Where plugins are looked for when none is named: `executable_dir`/plugins, then each folder of
// the IKGRAPH_PLUGIN_PATH environment variable (':'-separated, empty entries ignored), in order.
std::vector<std::filesystem::path> plugin_search_folders(
    const std::filesystem::path& executable_dir);

// The descriptors to load, in order: those in each search folder (directly in it, or one folder
// down, like Plugins/<Name>/<Name>.uplugin; sorted by path), then the explicit paths (a descriptor
// file, or a folder holding one or more). The same file found twice is listed once. A missing
// default folder (`executable_dir`/plugins) is skipped; a missing IKGRAPH_PLUGIN_PATH folder, a
// missing explicit path, or an explicit folder without a descriptor is an error line.
Result<std::vector<std::filesystem::path>> find_plugin_descriptors(
    std::span<const std::filesystem::path> search_folders,
    std::span<const std::filesystem::path> explicit_paths, bool first_folder_optional = true);

// What the CLI calls: find_plugin_descriptors(plugin_search_folders(executable_dir),
// explicit_paths) and load each into `registry`. Every error of every plugin is reported, one line
// each, in one Error (the CLI prints it and exits 2); plugins that loaded stay registered.
Result<PluginSet> load_plugins(std::span<const std::filesystem::path> explicit_paths,
                               const std::filesystem::path& executable_dir, NodeRegistry& registry);

// The folder of the running executable (/proc/self/exe), or empty when it cannot be read.
std::filesystem::path executable_dir();

}  // namespace ikg

// Defines a module's entry point over `register_fn`, a `ikg::Status(ikg::NodeRegistry&)` that adds
// the module's types (under any module name: the loader renames them to the plugin's Name).
// Exported with default visibility so that modules built with hidden visibility still expose it.
#define IKG_DEFINE_PLUGIN(register_fn)                                      \
  extern "C" __attribute__((visibility("default"))) int ikg_register_nodes( \
      ::ikg::NodeRegistry* registry, int api_version) {                     \
    if (api_version != ::ikg::plugin_api_version || registry == nullptr)    \
      return ::ikg::plugin_api_version;                                     \
    return register_fn(*registry).ok() ? ::ikg::plugin_api_version : -1;    \
  }
