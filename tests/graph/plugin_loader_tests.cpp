// Plugin loading: descriptors, modules and the third-party fixture plugin, good and bad.
#include <cstdlib>
#include <string>
#include <vector>

#include "graph/graph_test_util.h"
#include "ikg/graph/plugin_loader.h"

namespace ikg {
namespace {

namespace fs = std::filesystem;
using test::TempDir;
using test::write_file;

const fs::path plugins_dir = IKG_FIXTURE_PLUGINS_DIR;
const fs::path bad_plugins_dir = IKG_FIXTURE_BAD_PLUGINS_DIR;
const fs::path scale_float = plugins_dir / "ScaleFloat" / "ScaleFloat.plugin.json";

// Sets IKGRAPH_PLUGIN_PATH (or clears it, for nullptr) for one scope, so that a failed check
// cannot leak it into the next test.
class PluginPathGuard {
 public:
  explicit PluginPathGuard(const char* value) {
    if (value)
      ::setenv("IKGRAPH_PLUGIN_PATH", value, 1);
    else
      ::unsetenv("IKGRAPH_PLUGIN_PATH");
  }
  ~PluginPathGuard() { ::unsetenv("IKGRAPH_PLUGIN_PATH"); }
  PluginPathGuard(const PluginPathGuard&) = delete;
  PluginPathGuard& operator=(const PluginPathGuard&) = delete;
};

fs::path bad(const std::string& name) {
  return bad_plugins_dir / name / (name + ".plugin.json");
}

// The one-line messages of a failed load.
std::vector<std::string> load_errors(const fs::path& descriptor, NodeRegistry& registry) {
  PluginSet set;
  Status s = set.load(descriptor, registry);
  REQUIRE_FALSE(s.ok());
  return error_lines(s.error());
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// A descriptor written into a temporary folder, for the key-by-key checks.
std::string descriptor_json(const std::string& replace_key = "", const std::string& value = "") {
  std::vector<std::pair<std::string, std::string>> keys = {
      {"FileVersion", "1"},
      {"Name", "\"Scratch\""},
      {"Version", "1"},
      {"ApiVersion", std::to_string(plugin_api_version)},
      {"Modules", R"([{"Name": "m", "Type": "Runtime", "Library": "libm.so"}])"},
      {"NodeTypes", R"(["ScaleFloat"])"}};
  std::string json = "{";
  bool replaced = false;
  for (auto& [k, v] : keys) {
    if (k == replace_key) {
      replaced = true;
      if (value.empty()) continue;  // drop the key
      v = value;
    }
    json += (json.size() > 1 ? ", \"" : "\"") + k + "\": " + v;
  }
  if (!replaced && !replace_key.empty()) json += ", \"" + replace_key + "\": " + value;
  return json + "}";
}

TEST_CASE("The third-party plugin loads through its descriptor and its node compiles", "[plugin]") {
  NodeRegistry registry;
  register_core_nodes(registry);
  const std::size_t core_count = registry.types().size();
  PluginSet plugins;
  Status loaded = plugins.load(scale_float, registry);
  INFO((loaded ? std::string() : loaded.error().message));
  REQUIRE(loaded.ok());

  REQUIRE(registry.types().size() == core_count + 1);
  const NodeType* type = registry.find("ScaleFloat");
  REQUIRE(type != nullptr);
  CHECK(type->module == "ScaleFloat");  // the plugin's Name, not the module's own label
  REQUIRE(plugins.plugins().size() == 1);
  const PluginDescriptor& d = plugins.plugins()[0].descriptor;
  CHECK(d.name == "ScaleFloat");
  CHECK(d.friendly_name == "Scale Float (test plugin)");
  CHECK(d.version_name == "1.0.0");
  CHECK(d.node_types == std::vector<std::string>{"ScaleFloat"});

  // The plugin's node feeds a Blend's alpha, so it is live and evaluated each frame.
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  CompiledGraphPtr graph = test::compile_ok(R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": "Walk"},
      "half": {"type": "ScaleFloat", "value": 0.25, "scale": 2.0},
      "mix":  {"type": "Blend", "a": "@clip", "b": "@clip", "alpha": "@half"},
      "out":  {"type": "OutputPose", "pose": "@mix"}}})",
                                            skeleton, clips, registry);
  const int half = graph->find_node("half");
  REQUIRE(graph->nodes()[half].live());
  GraphInstance instance(graph);
  instance.evaluate(FrameContext{});
  CHECK(std::get<float>(instance.output_value(half, 0)) == 0.5f);
}

TEST_CASE("Plugins are found beside the executable, on IKGRAPH_PLUGIN_PATH and by path",
          "[plugin]") {
  SECTION("a plugins folder holding plugin folders") {
    // executable_dir/plugins is IKG_FIXTURE_PLUGINS_DIR's parent's "plugins": the fixture layout.
    const fs::path exe_dir = plugins_dir.parent_path();
    PluginPathGuard env(nullptr);
    NodeRegistry registry;
    Result<PluginSet> set = load_plugins({}, exe_dir, registry);
    INFO((set ? std::string() : set.error().message));
    REQUIRE(set.ok());
    CHECK(set->plugins().size() == 1);
    CHECK(registry.find("ScaleFloat") != nullptr);
  }
  SECTION("IKGRAPH_PLUGIN_PATH, ':'-separated, empty entries ignored") {
    TempDir exe("ikg_exe");
    const std::string env = "::" + (plugins_dir / "ScaleFloat").string() + ":";
    PluginPathGuard guard(env.c_str());
    const std::vector<fs::path> folders = plugin_search_folders(exe.path());
    REQUIRE(folders.size() == 2);
    CHECK(folders[0] == exe.path() / "plugins");
    CHECK(folders[1] == plugins_dir / "ScaleFloat");
    NodeRegistry registry;
    Result<PluginSet> set = load_plugins({}, exe.path(), registry);
    INFO((set ? std::string() : set.error().message));
    REQUIRE(set.ok());
    CHECK(registry.find("ScaleFloat") != nullptr);
  }
  SECTION("a missing IKGRAPH_PLUGIN_PATH folder is an error, a missing default folder is not") {
    TempDir exe("ikg_exe");
    NodeRegistry registry;
    {
      PluginPathGuard env((exe.path() / "nowhere").c_str());
      Result<PluginSet> set = load_plugins({}, exe.path(), registry);
      REQUIRE_FALSE(set.ok());
      CHECK(set.error().message ==
            "IKGRAPH_PLUGIN_PATH: " + (exe.path() / "nowhere").string() + ": no such folder");
    }
    CHECK(load_plugins({}, exe.path(), registry).ok());
  }
  SECTION("explicit paths: a descriptor, or a folder holding one; each file once") {
    TempDir exe("ikg_exe");
    PluginPathGuard env(nullptr);
    const std::vector<fs::path> paths{scale_float, plugins_dir / "ScaleFloat"};
    Result<std::vector<fs::path>> found =
        find_plugin_descriptors(plugin_search_folders(exe.path()), paths);
    REQUIRE(found.ok());
    CHECK(found->size() == 1);
    NodeRegistry registry;
    CHECK(load_plugins(paths, exe.path(), registry).ok());
    CHECK(registry.find("ScaleFloat") != nullptr);
  }
}

TEST_CASE("Missing plugin files are one line each, naming the path", "[plugin]") {
  TempDir dir("ikg_plugins");
  const fs::path nowhere = dir / "Nowhere.plugin.json";
  const fs::path not_descriptor = dir / "notes.txt";
  write_file(not_descriptor, "hello");
  const std::vector<fs::path> paths{nowhere, dir.path(), not_descriptor};
  NodeRegistry registry;
  Result<PluginSet> set = load_plugins(paths, dir.path(), registry);
  REQUIRE_FALSE(set.ok());
  const std::vector<std::string> lines = error_lines(set.error());
  REQUIRE(lines.size() == 3);
  CHECK(lines[0] == nowhere.string() + ": no such plugin descriptor or folder");
  CHECK(lines[1] == dir.path().string() + ": no *.plugin.json in this folder or its subfolders");
  CHECK(lines[2] == not_descriptor.string() + ": not a plugin descriptor (*.plugin.json)");

  // Loading a descriptor directly reports it too.
  CHECK(load_errors(nowhere, registry) ==
        std::vector<std::string>{nowhere.string() + ": no such plugin descriptor"});
  // A module the descriptor names but that is not there.
  const std::vector<std::string> missing = load_errors(bad("MissingModule"), registry);
  REQUIRE(missing.size() == 1);
  CHECK(missing[0] ==
        bad("MissingModule").string() + ": Modules[0].Library: " +
            (bad_plugins_dir / "MissingModule" / "libikg_fixture_missing.so").string() +
            ": module not found");
  CHECK(registry.types().empty());
}

TEST_CASE("A plugin for another API version is refused, by descriptor or by module", "[plugin]") {
  NodeRegistry registry;
  CHECK(load_errors(bad("WrongApi"), registry) ==
        std::vector<std::string>{bad("WrongApi").string() +
                                 ": ApiVersion: plugin built for API 3, this ikgraph has API " +
                                 std::to_string(plugin_api_version)});
  // The descriptor claims our version; the module's entry point says otherwise.
  const std::vector<std::string> stale = load_errors(bad("StaleModule"), registry);
  REQUIRE(stale.size() == 1);
  CHECK(stale[0] == bad("StaleModule").string() +
                        ": Modules[0]: libikg_fixture_stale_module.so: module built for API 3, "
                        "this ikgraph has API " +
                        std::to_string(plugin_api_version));
  CHECK(registry.types().empty());
}

TEST_CASE("A library without the entry point is refused", "[plugin]") {
  NodeRegistry registry;
  const std::vector<std::string> lines = load_errors(bad("NoEntryPoint"), registry);
  REQUIRE(lines.size() == 1);
  CHECK(lines[0] == bad("NoEntryPoint").string() +
                        ": Modules[0]: libikg_fixture_no_entry_point.so has no entry point "
                        "ikg_register_nodes (define it with IKG_DEFINE_PLUGIN)");
  CHECK(registry.types().empty());
}

TEST_CASE("dlopen failures carry dlerror's text on one line", "[plugin]") {
  TempDir dir("ikg_plugins");
  write_file(dir / "libm.so", "not an ELF file");
  write_file(dir / "Scratch.plugin.json", descriptor_json());
  NodeRegistry registry;
  const std::vector<std::string> lines = load_errors(dir / "Scratch.plugin.json", registry);
  REQUIRE(lines.size() == 1);
  CHECK(lines[0].starts_with((dir / "Scratch.plugin.json").string() +
                             ": Modules[0].Library: dlopen failed: "));
  CHECK(contains(lines[0], "libm.so"));
}

TEST_CASE("A node type registered twice names both modules, the registry is unchanged",
          "[plugin]") {
  NodeRegistry registry;
  PluginSet plugins;
  REQUIRE(plugins.load(scale_float, registry).ok());
  const std::size_t count = registry.types().size();
  const std::vector<std::string> lines = load_errors(scale_float, registry);
  REQUIRE(lines.size() == 1);
  CHECK(lines[0] == scale_float.string() +
                        ": NodeTypes: \"ScaleFloat\" of module ikg_fixture_scale_float is already "
                        "registered by module ScaleFloat");
  CHECK(registry.types().size() == count);

  // The same module under another descriptor, into another registry: its types take that
  // plugin's Name, so messages and the palette name the plugin a user installed.
  NodeRegistry with_core;
  register_core_nodes(with_core);
  TempDir dir("ikg_plugins");
  const std::string so = (plugins_dir / "ScaleFloat" / "libikg_fixture_scale_float.so").string();
  std::string json = descriptor_json(
      "Modules", R"([{"Name": "acme", "Type": "Runtime", "Library": ")" + so + R"("}])");
  write_file(dir / "Scratch.plugin.json", json);
  REQUIRE(plugins.load(dir / "Scratch.plugin.json", with_core).ok());
  CHECK(with_core.find("ScaleFloat")->module == "Scratch");
}

TEST_CASE("The registered types must match the descriptor's NodeTypes", "[plugin]") {
  TempDir dir("ikg_plugins");
  const std::string so = (plugins_dir / "ScaleFloat" / "libikg_fixture_scale_float.so").string();
  const std::string modules =
      R"([{"Name": "acme", "Type": "Runtime", "Library": ")" + so + R"("}])";
  std::string json = descriptor_json("Modules", modules);
  json.replace(json.find(R"(["ScaleFloat"])"), 14, R"(["OffsetFloat"])");
  const fs::path file = dir / "Scratch.plugin.json";
  write_file(file, json);
  NodeRegistry registry;
  CHECK(
      load_errors(file, registry) ==
      std::vector<std::string>{
          file.string() + ": NodeTypes: module acme registers \"ScaleFloat\", which is not listed",
          file.string() + ": NodeTypes: \"OffsetFloat\" is listed but no module registers it"});
  CHECK(registry.types().empty());
}

TEST_CASE("Descriptor JSON and keys are checked, every problem reported", "[plugin]") {
  TempDir dir("ikg_plugins");
  const fs::path file = dir / "Scratch.plugin.json";
  auto errors_of = [&](const std::string& json) {
    write_file(file, json);
    Result<PluginDescriptor> d = read_plugin_descriptor(file);
    REQUIRE_FALSE(d.ok());
    return error_lines(d.error());
  };
  const std::string f = file.string() + ": ";

  CHECK(errors_of("{\"FileVersion\": 1,")[0].starts_with(f + "invalid JSON: "));
  // A number beyond double: an out_of_range exception, which escaped to the CLI's last resort.
  CHECK(errors_of("{\"FileVersion\": 1e400}")[0].starts_with(f + "invalid JSON: "));
  CHECK(errors_of("[1]") ==
        std::vector<std::string>{f + "a plugin descriptor must be a JSON object"});
  CHECK(errors_of(descriptor_json("ApiVerison", "1")) ==
        std::vector<std::string>{f + "ApiVerison: unknown key (see docs/plugins.md)"});
  CHECK(errors_of(descriptor_json("ApiVersion", "")) ==
        std::vector<std::string>{f + "ApiVersion: missing (an integer)"});
  CHECK(errors_of(descriptor_json("ApiVersion", "\"1\"")) ==
        std::vector<std::string>{f + "ApiVersion: must be an integer, not \"1\""});
  // Beyond 32 bits: read as an int, 4294967297 wrapped to 1, a version this ikgraph reads.
  CHECK(errors_of(descriptor_json("FileVersion", "4294967297")) ==
        std::vector<std::string>{f + "FileVersion: 4294967297 is out of range (a 32-bit integer)"});
  CHECK(errors_of(descriptor_json("Version", "18446744073709551615")) ==
        std::vector<std::string>{
            f + "Version: 18446744073709551615 is out of range (a 32-bit integer)"});
  CHECK(errors_of(descriptor_json("FileVersion", "2")) ==
        std::vector<std::string>{f + "FileVersion: version 2, this ikgraph reads version 1"});
  CHECK(errors_of(descriptor_json("Name", "\"my plugin\"")) ==
        std::vector<std::string>{
            f + "Name: \"my plugin\" is not an identifier ([A-Za-z_][A-Za-z0-9_]*)"});
  CHECK(errors_of(descriptor_json("Modules", "[]")) ==
        std::vector<std::string>{
            f + "Modules: must be a non-empty list of {\"Name\", \"Type\", \"Library\"}"});
  CHECK(errors_of(descriptor_json("Modules", R"([{"Name": "m", "Type": "Editor", "Lib": "x"}])")) ==
        std::vector<std::string>{
            f + "Modules[0].Lib: unknown key (a module has Name, Type and Library)",
            f + "Modules[0].Type: \"Editor\": this ikgraph loads \"Runtime\" modules",
            f + "Modules[0].Library: missing (a string)"});
  CHECK(errors_of(descriptor_json("NodeTypes", R"(["A", 2, "A"])")) ==
        std::vector<std::string>{f + "NodeTypes[1]: must be a string, not 2",
                                 f + "NodeTypes[2]: \"A\" is listed twice"});
  // Several problems at once, in key order.
  CHECK(errors_of(R"({"FileVersion": 1, "Version": -1, "ApiVersion": 2, "NodeTypes": ["A"]})") ==
        std::vector<std::string>{f + "Name: missing (a string)", f + "Version: must be >= 0",
                                 f + "Modules: missing (a list of modules)"});

  // The good descriptor reads back field for field.
  write_file(file, descriptor_json());
  Result<PluginDescriptor> d = read_plugin_descriptor(file);
  REQUIRE(d.ok());
  CHECK(d->name == "Scratch");
  CHECK(d->api_version == plugin_api_version);
  REQUIRE(d->modules.size() == 1);
  CHECK(d->modules[0].name == "m");
  CHECK(d->modules[0].type == "Runtime");
  CHECK(d->modules[0].library == "libm.so");
}

TEST_CASE("A descriptor nested too deep, or with huge values, is one short line", "[plugin]") {
  TempDir dir("ikg_plugins");
  const fs::path file = dir / "Deep.plugin.json";
  // 100000 levels overflowed the stack in the JSON library (found by fuzzing under ASan).
  write_file(file, std::string(100000, '[') + std::string(100000, ']'));
  Result<PluginDescriptor> deep = read_plugin_descriptor(file);
  REQUIRE_FALSE(deep.ok());
  CHECK(deep.error().message == file.string() + ": invalid JSON: nested deeper than 256 levels");
  // A value of a megabyte where an integer or a string belongs is quoted in 40 characters.
  std::string huge = "[1";
  for (int i = 0; i < (1 << 18); ++i) huge += ",1";
  huge += "]";
  const std::string huge_name = "\"" + std::string(1 << 20, '-') + "\"";
  for (const auto& [key, value] :
       std::vector<std::pair<std::string, std::string>>{{"ApiVersion", huge},
                                                        {"Name", huge},
                                                        {"Name", huge_name},
                                                        {"NodeTypes", "[" + huge + "]"}}) {
    INFO(key);
    write_file(file, descriptor_json(key, value));
    Result<PluginDescriptor> d = read_plugin_descriptor(file);
    REQUIRE_FALSE(d.ok());
    const std::vector<std::string> lines = error_lines(d.error());
    REQUIRE(lines.size() == 1);
    CHECK(lines[0].starts_with(file.string() + ": " + key));
    CHECK(lines[0].size() < file.string().size() + 120);
  }
  // A number of a million digits: the JSON library's message quotes all of it.
  write_file(file, descriptor_json("Version", std::string(1 << 20, '9')));
  Result<PluginDescriptor> overflow = read_plugin_descriptor(file);
  REQUIRE_FALSE(overflow.ok());
  CHECK(overflow.error().message.starts_with(file.string() + ": invalid JSON: "));
  CHECK(overflow.error().message.size() < file.string().size() + 240);
}

}  // namespace
}  // namespace ikg
