// The bake's motion-quality report: metrics of the source and the baked clip on the same contacts,
// the JSON, the table, `ikgraph test` metric bounds, and the HTML page (rendered in headless
// Chromium where it is installed).
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "html_report.h"
#include "ikg/graph/baker.h"
#include "ikg/graph/compiler.h"
#include "ikg/graph/graph_file.h"
#include "ikg/graph/plugin_loader.h"
#include "ikg/graph/registry.h"
#include "ikg/graph/skeletal_control.h"
#include "ikg/runtime/exr.h"
#include "ikg/runtime/gltf.h"
#include "quality_report.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using ikg::test::run_ikgraph;

namespace {

using namespace ikg;

// Two floating feet under a root: root, foot_l, toe_l, foot_r, toe_r. The ankles stand 5 cm above
// the ground when planted, the toes 4 cm below their ankle and 10 cm ahead.
Skeleton two_feet() {
  Skeleton s;
  s.names = {"root", "foot_l", "toe_l", "foot_r", "toe_r"};
  s.parents = {-1, 0, 1, 0, 3};
  s.subtree_end = {5, 3, 3, 5, 5};
  const Vec3 rest[] = {Vec3::Zero(), Vec3(0.1f, 0.05f, 0), Vec3(0, -0.04f, 0.1f),
                       Vec3(-0.1f, 0.05f, 0), Vec3(0, -0.04f, 0.1f)};
  for (int j = 0; j < 5; ++j) {
    Transform t;
    t.translation = rest[j];
    s.rest.push_back(t);
    s.inverse_bind.push_back(Mat4::Identity());
    s.gltf_node.push_back(j);
    s.in_skin.push_back(1);
  }
  return s;
}

struct Motion {
  std::vector<float> times;
  std::vector<Transform> frames;
};

// A looping step-in-place cycle of 31 frames at 30 fps (frame 30 repeats frame 0). The left foot
// stands on frames 25..30 and 0..9 (across the seam), the right on 10..24; the other foot is 20 cm
// up. The planted left foot wobbles `slide` metres per frame forward (+Z) for 7 frames, then back
// for 7: skate that no constant ground velocity explains. The right foot stands still.
Motion step_in_place(const Skeleton& s, float slide) {
  Motion m;
  const int n = 31;
  for (int f = 0; f < n; ++f) {
    m.times.push_back(f / 30.0f);
    std::vector<Transform> pose = s.rest;
    const bool left_down = f >= 25 || f <= 9;
    const int left_step =
        f >= 25 ? f - 25 : f + 5;  // 0..14 over the contact; frames 0 and 30 agree
    const float wobble = slide * float(left_step <= 7 ? left_step : 14 - left_step);
    pose[1].translation = left_down ? Vec3(0.1f, 0.05f, wobble) : Vec3(0.1f, 0.25f, 0.0f);
    const bool right_down = f >= 10 && f <= 24;
    pose[3].translation = Vec3(-0.1f, right_down ? 0.05f : 0.25f, -0.2f);
    m.frames.insert(m.frames.end(), pose.begin(), pose.end());
  }
  return m;
}

cli::QualityReport measure(const Skeleton& s, const Motion& source, const Motion& baked) {
  auto feet = cli::parse_feet("foot_l:toe_l,foot_r:toe_r", s, "feet");
  REQUIRE(feet.ok());
  cli::QualityInput in;
  in.skeleton = &s;
  in.times = source.times;
  in.source_frames = source.frames;
  in.baked_frames = baked.frames;
  in.feet = *feet;
  auto r = cli::compute_quality_report(in);
  if (!r) FAIL(r.error().message);
  return *r;
}

std::string shell_quoted(const fs::path& p) {
  return "'" + p.string() + "'";
}

int line_count(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

int count(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE("quality report: a known slide is measured on every contact, the seam contact as one",
          "[tools][quality]") {
  const Skeleton s = two_feet();
  const Motion source = step_in_place(s, 0.001f);
  const cli::QualityReport r = measure(s, source, source);
  CHECK(r.looping);
  CHECK(r.feet_from == "--feet");
  CHECK(r.source_ground.velocity.norm() == 0.0f);  // the stance feet stay put on average
  REQUIRE(r.source.contacts.size() == 2);
  bool wrapped = false;
  for (const ContactMetrics& c : r.source.contacts) {
    // Every step of the planted left foot moves 1 mm: its skate is 1 mm per step of the contact,
    // none across the seam of the loop (frames 30 and 0 are one pose). The right foot stands.
    const int steps = c.last >= c.first ? c.last - c.first : (30 - c.first) + c.last;
    INFO("contact of foot " << c.foot << ": frames " << c.first << ".." << c.last);
    CHECK(steps >= 10);
    CHECK(c.skate == Approx(c.foot == 0 ? 0.001 * steps : 0.0).margin(1e-5));
    CHECK(c.max_float == Approx(0.0).margin(1e-6));
    if (c.foot == 0) {
      wrapped = c.last < c.first;
      CHECK((c.first >= 25 && c.last <= 9));
    } else {
      CHECK((c.first >= 10 && c.last <= 24));
    }
  }
  CHECK(wrapped);
  CHECK(r.source.total_skate == Approx(r.source.contacts[0].skate + r.source.contacts[1].skate));
  CHECK(cli::max_contact_skate(r.source) ==
        Approx(std::max(r.source.contacts[0].skate, r.source.contacts[1].skate)));
  CHECK(r.source.max_penetration == 0.0f);  // the toes stay 1 cm up
  REQUIRE(r.series.size() == 2);
  CHECK(r.series[0].source_height[0] == Approx(0.05f));
  CHECK(r.series[0].source_height[15] == Approx(0.25f));
  CHECK(r.planted_height[0] == Approx(0.05f));
}

TEST_CASE("quality report: an unchanged clip measures the same before and after",
          "[tools][quality]") {
  const Skeleton s = two_feet();
  const Motion source = step_in_place(s, 0.001f);
  const cli::QualityReport r = measure(s, source, source);
  for (const cli::MetricInfo& m : cli::metric_list()) {
    INFO(m.name);
    CHECK(*cli::metric_value(r.baked, m.name) == *cli::metric_value(r.source, m.name));
  }
  CHECK(r.baked.max_rotation_deviation == 0.0f);
  CHECK(cli::metric_value(r.baked, "no_such_metric") == std::nullopt);
  // The JSON states both, and the contacts on which both were measured.
  const auto j = cli::quality_json(r, s, cli::report_units(s));
  CHECK(j["source"] == j["baked"]);
  REQUIRE(j["contacts"].size() == 2);
  CHECK(j["contacts"][0]["source_skate"] == j["contacts"][0]["baked_skate"]);
  CHECK(j["feet"][0]["ankle"] == "foot_l");
  CHECK(j["feet"][0]["toe"] == "toe_l");
}

TEST_CASE("quality report: a fixed slide shows as skate before and none after",
          "[tools][quality]") {
  const Skeleton s = two_feet();
  const Motion source = step_in_place(s, 0.001f);
  const Motion fixed = step_in_place(s, 0.0f);
  const cli::QualityReport r = measure(s, source, fixed);
  REQUIRE(r.baked.contacts.size() == r.source.contacts.size());
  CHECK(r.source.total_skate > 0.01f);
  CHECK(r.baked.total_skate == Approx(0.0).margin(1e-6));
  CHECK(r.baked.max_rotation_deviation == 0.0f);  // translations only
  const std::string table = cli::quality_table(r, s, cli::report_units(s));
  CHECK(count(table, "\n") <= 14);  // short
  CHECK(table.find("skate, total") != std::string::npos);
  CHECK(table.find("foot_l, foot_r (--feet)") != std::string::npos);
}

namespace {

// A ramp rising 0.2 m per metre along +x, over x, z in [-1, 1].
Ground ramp() {
  Heightfield h;
  h.width = 2;
  h.height = 2;
  h.origin = Vec2(-1, -1);
  h.size = Vec2(2, 2);
  h.heights = {-0.2f, 0.2f, -0.2f, 0.2f};
  auto g = Ground::heightfield(std::move(h));
  REQUIRE(g.ok());
  return *g;
}

// The motion with every foot (and, through it, its toe) lifted by the ramp under its ankle: what
// foot planting on the ramp makes of a clip made on flat ground.
Motion lifted(const Skeleton& s, const Motion& m, const Ground& g) {
  Motion out = m;
  const int joints = s.joint_count();
  for (std::size_t f = 0; f < m.times.size(); ++f)
    for (int j : {1, 3}) {
      Vec3& t = out.frames[f * joints + j].translation;  // the feet hang from the root at 0
      t.y() += g.height_at(t.x(), t.z());
    }
  return out;
}

// A pass-through pose node that reports a ground, as a FootPlant or Ground node does.
class TerrainProbe final : public SkeletalControl {
 public:
  static const NodeDescriptor& descriptor() {
    static const NodeDescriptor d{.type = "TerrainProbe",
                                  .category = "Test",
                                  .doc = "Test node: reports a ramp as its ground",
                                  .inputs = input_pins({}),
                                  .outputs = output_pins({})};
    return d;
  }
  const Ground* ground() const override { return &ground_; }

 protected:
  void compile_control(NodeCompileContext&) override {}
  const char* can_evaluate(EvalContext&, GraphPose&, NodeState*) const noexcept override {
    return "only reports a ground";
  }
  void solve(EvalContext&, PoseEdit&, NodeState*) const noexcept override {}

 private:
  Ground ground_ = ramp();
};

}  // namespace

TEST_CASE("quality report: heights on a heightfield, given or reported by a node of the graph",
          "[tools][quality]") {
  const Skeleton s = two_feet();
  const Ground g = ramp();
  const Motion source = step_in_place(s, 0.0f);
  const Motion baked = lifted(s, source, g);
  auto feet = cli::parse_feet("foot_l:toe_l,foot_r:toe_r", s, "feet");
  REQUIRE(feet.ok());
  cli::QualityInput in;
  in.skeleton = &s;
  in.times = source.times;
  in.source_frames = source.frames;
  in.baked_frames = baked.frames;
  in.feet = *feet;

  SECTION("without a surface: the plane y = 0, where the lifted clip floats and penetrates") {
    auto r = cli::compute_quality_report(in);
    REQUIRE(r.ok());
    CHECK_FALSE(r->surface);
    CHECK(r->baked.max_penetration == Approx(0.01).epsilon(1e-4));  // right toe: 0.01 - 0.02
    CHECK(r->baked.max_float == Approx(0.02).epsilon(1e-4));        // left ankle: 0.05 + 0.02
  }
  SECTION("a given surface: the lifted clip stands on it, the source is measured on it too") {
    in.surface = &g;
    in.surface_label = "the spec's";
    auto r = cli::compute_quality_report(in);
    REQUIRE(r.ok());
    REQUIRE(r->surface);
    CHECK(r->ground_from == "the spec's heightfield 2 x 2");
    CHECK(r->baked.max_penetration == Approx(0.0).margin(1e-6));
    CHECK(r->baked.max_float == Approx(0.0).margin(1e-6));
    // The source on the ramp: the left toe (at x = 0.1, 0.01 up) is 1 cm inside it, the right
    // ankle (x = -0.1) 2 cm above its planted height.
    CHECK(r->source.max_penetration == Approx(0.01).epsilon(1e-4));
    CHECK(r->source.max_float == Approx(0.02).epsilon(1e-4));
    // Planted heights stay those on the source's own flat ground; plots are above the ramp.
    CHECK(r->planted_height[0] == Approx(0.05f));
    CHECK(r->series[0].baked_height[0] == Approx(0.05f));
    CHECK(r->series[0].source_height[0] == Approx(0.03f));
    const auto j = cli::quality_json(*r, s, cli::report_units(s));
    CHECK(j["ground"]["surface"]["kind"] == "heightfield");
    CHECK(j["ground"]["surface"]["width"] == 2);
    CHECK(cli::quality_table(*r, s, cli::report_units(s))
              .find("; ground: the spec's heightfield 2 x 2") != std::string::npos);
  }
  SECTION("the ground a node of the graph reports (Node::ground())") {
    NodeRegistry registry;
    register_core_nodes(registry);
    REQUIRE(registry.add<TerrainProbe>("tests").ok());
    Clip clip;
    clip.name = "Step";
    clip.end = 1.0f;
    const std::vector<Clip> clips{clip};
    auto file = parse_graph(R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip"},
        "terrain": {"type": "TerrainProbe", "pose": "@clip"},
        "out": {"type": "OutputPose", "pose": "@terrain"}}})",
                            "terrain_probe.json");
    REQUIRE(file.ok());
    auto graph = compile(*file, CompileTarget{&s, clips, 0}, registry);
    INFO((graph ? std::string() : graph.error().message));
    REQUIRE(graph.ok());
    in.graph = graph->get();
    auto r = cli::compute_quality_report(in);
    REQUIRE(r.ok());
    REQUIRE(r->surface);
    CHECK(r->ground_from == "TerrainProbe node \"terrain\" heightfield 2 x 2");
    CHECK(r->baked.max_penetration == Approx(0.0).margin(1e-6));
    CHECK(r->baked.max_float == Approx(0.0).margin(1e-6));
    CHECK(r->source.max_penetration == Approx(0.01).epsilon(1e-4));
  }
}

namespace {

// The walker baked by a terrain sample graph and measured on the terrain it plants it on
// (terrain.exr, read here as the graph reads it, with the graph's ground_origin_z), and on the
// plane y = 0 (both given: left to itself the report measures on the FootPlant node's ground).
struct TerrainBake {
  cli::QualityReport on_terrain, on_plane, by_graph;  // by_graph: on the ground the graph reports
};

TerrainBake bake_on_terrain(const std::string& name) {
  const fs::path samples = IKG_SAMPLE_DIR;
  static NodeRegistry registry;
  static PluginSet plugins;
  if (registry.types().empty()) {
    register_core_nodes(registry);
    auto loaded = load_plugins({}, fs::path(IKGRAPH_EXE).parent_path(), registry);
    INFO((loaded ? std::string() : loaded.error().message));
    REQUIRE(loaded.ok());
    plugins = std::move(*loaded);
  }
  auto document = load_gltf(samples / "walker.glb");
  REQUIRE(document.ok());
  const Skeleton& skeleton = document->skeletons[0];
  std::vector<Clip> clips;
  for (const Clip& c : document->clips) clips.push_back(bind(c, skeleton));
  auto file = load_graph(samples / "graphs" / name);
  REQUIRE(file.ok());
  auto field = read_heightfield(samples / "terrain.exr");
  REQUIRE(field.ok());
  for (const NodeSpec& node : file->nodes)
    for (const NodeField& f : node.fields)
      if (f.key == "ground_origin_z") field->origin.y() = std::stof(f.literal);
  auto terrain = Ground::heightfield(std::move(*field));
  REQUIRE(terrain.ok());
  auto graph = compile(*file, CompileTarget{&skeleton, clips, 0}, registry);
  INFO((graph ? std::string() : graph.error().message));
  REQUIRE(graph.ok());
  const BakeResult baked = bake(*graph, clips[0], BakeOptions{});
  auto on_terrain = cli::measure_bake(clips[0], **graph, &*file, baked, {}, "--feet", &*terrain);
  REQUIRE(on_terrain.ok());
  const Ground flat = Ground::plane(0.0f, Vec3::UnitY());
  auto on_plane = cli::measure_bake(clips[0], **graph, &*file, baked, {}, "--feet", &flat);
  REQUIRE(on_plane.ok());
  auto by_graph = cli::measure_bake(clips[0], **graph, &*file, baked, {});
  REQUIRE(by_graph.ok());
  return TerrainBake{std::move(on_terrain->report), std::move(on_plane->report),
                     std::move(by_graph->report)};
}

const char* const terrain_graphs[] = {"walker_terrain_slope.json", "walker_terrain_steps.json"};

}  // namespace

TEST_CASE("quality report on the terrain sample: planted feet stand on the heightfield",
          "[tools][quality][terrain]") {
  for (const char* name : terrain_graphs) {
    CAPTURE(name);
    const TerrainBake b = bake_on_terrain(name);
    const cli::QualityReport& r = b.on_terrain;
    CHECK(r.ground_from.find("given heightfield") == 0);
    REQUIRE(r.baked.contacts.size() >= 2);
    CHECK(cli::max_contact_skate(r.baked) <= 0.001f);
    // Planted feet keep the source's height above the ground: their float above the terrain is
    // the source's above its flat ground (on the steps a planted heel's toe lies 1 cm over the
    // next tread, and the contact moves back onto one tread rather than rising), and no planted
    // ankle is below its planted height.
    CHECK(r.baked.max_float == Approx(b.on_plane.source.max_float).margin(0.001));
    for (const ContactMetrics& c : r.baked.contacts)
      for (int f = c.first; f <= c.last; ++f)
        CHECK(r.series[c.foot].baked_height[f] >= r.planted_height[c.foot] - 0.001f);
    // What the terrain changes: the source walks into the slope and the steps, and on the plane
    // y = 0 the planted clip floats above it.
    CHECK(r.source.max_penetration > 0.01f);
    CHECK(b.on_plane.baked.max_float > 0.02f);
  }
}

// The last swing of a clip that does not loop eases toward the ground where the foot ends the
// clip, and a foot the blend would carry into a step rises onto it.
TEST_CASE("terrain sample: no foot point goes into the heightfield at any frame",
          "[tools][quality][terrain]") {
  for (const char* name : terrain_graphs) {
    CAPTURE(name);
    const TerrainBake b = bake_on_terrain(name);
    CHECK(b.on_terrain.baked.max_penetration <= 0.001f);
    // Left to itself the report measures on the FootPlant node's heightfield, the same one.
    CHECK(b.by_graph.ground_from.find("FootPlant node \"plant\" heightfield") == 0);
    CHECK(b.by_graph.baked.max_penetration == Approx(b.on_terrain.baked.max_penetration).margin(1e-6));
  }
}

TEST_CASE("quality report: --feet names bones of the skeleton", "[tools][quality]") {
  const Skeleton s = two_feet();
  CHECK(cli::parse_feet("foot_l", s, "--feet").ok());
  const auto unknown = cli::parse_feet("foot_l:toe_x", s, "--feet");
  REQUIRE_FALSE(unknown.ok());
  CHECK(unknown.error().message == "--feet: \"toe_x\" not in the skeleton");
  CHECK_FALSE(cli::parse_feet("foot_l,", s, "--feet").ok());
  CHECK_FALSE(cli::parse_feet("foot_l:", s, "--feet").ok());
  const auto not_below = cli::parse_feet("foot_l:toe_r", s, "--feet");
  REQUIRE_FALSE(not_below.ok());
  CHECK(not_below.error().message == "--feet: \"toe_r\" is not below the ankle \"foot_l\"");
  CHECK_FALSE(cli::parse_feet("foot_l:foot_l", s, "--feet").ok());
  const auto twice = cli::parse_feet("foot_l:toe_l,foot_l", s, "--feet");
  REQUIRE_FALSE(twice.ok());
  CHECK(twice.error().message == "--feet: \"foot_l\" is given twice");
}

TEST_CASE("html report: plots, shaded contacts and a filmstrip, self-contained and stable",
          "[tools][quality][html]") {
  const Skeleton s = two_feet();
  const Motion source = step_in_place(s, 0.001f);
  const Motion fixed = step_in_place(s, 0.0f);
  const cli::QualityReport r = measure(s, source, fixed);
  const cli::HtmlClip clip{"Step", "Step_ik", source.times, source.frames, fixed.frames, &r};
  const std::string page = cli::html_report("test", s, std::span(&clip, 1), cli::report_units(s));
  CHECK(page == cli::html_report("test", s, std::span(&clip, 1), cli::report_units(s)));
  for (const char* id : {"foot-height", "foot-speed", "skate-per-contact", "filmstrip"})
    CHECK(count(page, std::string("<svg id=\"") + id + "\"") == 1);
  // Two panels per plot (one per foot), each with a source and a baked line.
  CHECK(count(page, "<polyline class=\"source\"") == 4);
  CHECK(count(page, "<polyline class=\"baked\"") == 4);
  // Contacts shaded on both plots: the wrapping one as two intervals.
  CHECK(count(page, "<rect class=\"contact\"") == 2 * 3);
  CHECK(count(page, "<rect class=\"bar source\"") == 2);
  CHECK(count(page, "<g class=\"cell\"") == 10);
  CHECK(page.find("http") == std::string::npos);
  CHECK(page.find("<script") == std::string::npos);
  CHECK(page.find("nan") == std::string::npos);
}

TEST_CASE("bake --report keeps a written contact's start and says where it is held from",
          "[tools][quality][cli]") {
  // The walker's right foot lands at 0.6 s: written from 0.53 s, FootPlant holds it from 0.6 s.
  ikg::test::TempDir dir;
  const auto bake = [&](const std::string& start, const std::string& tag) {
    auto graph = nlohmann::json::parse(
        ikg::test::read_file(fs::path(IKG_SOURCE_DIR) / "samples/graphs/walker_foot_plant.json"));
    graph["nodes"]["plant"]["contacts"] =
        nlohmann::json::parse(R"([{"foot": 1, "start": )" + start + R"(, "end": 1.1}])");
    ikg::test::write_file(dir / (tag + ".json"), graph.dump());
    return run_ikgraph("bake " + shell_quoted(dir / (tag + ".json")) + " --input " +
                       shell_quoted(ikg::test::sample_character()) + " --output " +
                       shell_quoted(dir / (tag + ".glb")) + " --report " +
                       shell_quoted(dir / (tag + ".report.json")));
  };
  for (const std::string start : {"0.53", "0.6"}) {
    INFO("written from " << start);
    const auto r = bake(start, "g" + start.substr(2));
    INFO(r.out << r.err);
    REQUIRE(r.exit_code == 0);
    const auto q = nlohmann::json::parse(ikg::test::read_file(
        dir / ("g" + start.substr(2) + ".report.json")))["clips"][0]["quality"];
    int written = 0;
    for (const auto& c : q["contacts"]) {
      if (!c.contains("written_start")) {
        CHECK(c["foot"] == "foot_l");  // detected, not written
        continue;
      }
      ++written;
      CHECK(c["foot"] == "foot_r");
      CHECK(c["written_start"].get<double>() == Approx(std::stod(start)).margin(1e-6));
      CHECK(c["held_from"].get<double>() == Approx(0.6).margin(1e-4));
    }
    CHECK(written == 1);
    const std::string line =
        "  written contacts held from where the source foot lands: foot_r 0.530 -> 0.600 s\n";
    CHECK((r.out.find(line) != std::string::npos) == (start == "0.53"));
  }
}

TEST_CASE("bake --report and --html measure the walker before and after", "[tools][quality][cli]") {
  ikg::test::TempDir dir;
  const auto input = ikg::test::sample_character();
  const std::string identity = std::string(IKG_SOURCE_DIR) + "/samples/graphs/identity.json";
  const auto bake = [&](const std::string& graph, const std::string& tag) {
    return run_ikgraph("bake " + shell_quoted(fs::path(graph)) + " --input " + shell_quoted(input) +
                       " --output " + shell_quoted(dir / (tag + ".glb")) + " --report " +
                       shell_quoted(dir / (tag + ".json")) + " --html " +
                       shell_quoted(dir / (tag + ".html")));
  };
  const auto r = bake(identity, "id");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.out.find("skate, total") != std::string::npos);
  CHECK(r.out.find("guessed from the skeleton") != std::string::npos);
  const auto report = nlohmann::json::parse(ikg::test::read_file(dir / "id.json"));
  const auto& q = report["clips"][0]["quality"];
  // The bundled walker slides its planted feet by centimetres on purpose (samples/README.md).
  CHECK(q["feet"].size() == 2);
  CHECK(q["source"]["contacts"].get<int>() >= 2);
  CHECK(q["source"]["max_contact_skate"].get<double>() > 0.02);
  CHECK(q["ground_velocity"]["source_speed"] == q["ground_velocity"]["baked_speed"]);
  // The identity graph changes nothing: the same numbers after.
  for (const char* m : {"total_skate", "max_contact_skate", "max_penetration", "max_float",
                        "peak_angular_acceleration", "max_leg_extension", "max_bone_length_change"})
    CHECK(q["baked"][m] == q["source"][m]);
  CHECK(q["baked"]["max_rotation_deviation"].get<double>() == Approx(0.0).margin(1e-6));

  const std::string page = ikg::test::read_file(dir / "id.html");
  CHECK(page.find("<svg id=\"foot-height\"") != std::string::npos);
  CHECK(page.find("http") == std::string::npos);
  // Same input, same bytes.
  REQUIRE(bake(identity, "again").exit_code == 0);
  CHECK(ikg::test::read_file(dir / "again.html") == page);

  // A graph that moves the feet: the baked clip deviates from the source.
  const auto fixed =
      bake(std::string(IKG_SOURCE_DIR) + "/samples/graphs/walker_legs_fixed.json", "fixed");
  REQUIRE(fixed.exit_code == 0);
  const auto f =
      nlohmann::json::parse(ikg::test::read_file(dir / "fixed.json"))["clips"][0]["quality"];
  CHECK(f["baked"]["max_rotation_deviation"].get<double>() > 0.01);
  CHECK(f["baked"]["total_skate"] != f["source"]["total_skate"]);
}

TEST_CASE("bake --html and --report path problems: one line, exit 2, nothing written",
          "[tools][quality][cli]") {
  ikg::test::TempDir dir;
  const auto input = ikg::test::sample_character();
  const std::string identity = std::string(IKG_SOURCE_DIR) + "/samples/graphs/identity.json";
  const auto bake = [&](const std::string& extra) {
    return run_ikgraph("bake " + shell_quoted(fs::path(identity)) + " --input " +
                       shell_quoted(input) + " --output " + shell_quoted(dir / "out.glb") + " " +
                       extra);
  };
  SECTION("a page in a folder that does not exist") {
    const auto r = bake("--report " + shell_quoted(dir / "r.json") + " --html " +
                        shell_quoted(dir / "missing" / "r.html"));
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("r.html") != std::string::npos);
  }
  SECTION("a report in a folder that does not exist") {
    const auto r = bake("--report " + shell_quoted(dir / "missing" / "r.json") + " --html " +
                        shell_quoted(dir / "r.html"));
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("r.json") != std::string::npos);
  }
  SECTION("a page over the output") {
    const auto r = bake("--html " + shell_quoted(dir / "out.glb"));
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("--html") != std::string::npos);
  }
  SECTION("a page that is a folder") {
    const auto r = bake("--html " + shell_quoted(dir.path()));
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
  }
  SECTION("an unknown foot") {
    const auto r = bake("--html " + shell_quoted(dir / "r.html") + " --feet foot_l:toe_x");
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("toe_x") != std::string::npos);
  }
  CHECK_FALSE(fs::exists(dir / "out.glb"));
  CHECK_FALSE(fs::exists(dir / "r.json"));
  CHECK_FALSE(fs::exists(dir / "r.html"));
}

TEST_CASE("ikgraph test: metric bounds pass and fail, one line each with the value and the bound",
          "[tools][quality][graph_tests]") {
  ikg::test::TempDir dir;
  const std::string head =
      R"({"ikgraph_test": 1, "input": ")" + ikg::test::sample_character().string() +
      R"(", "graph": ")" + std::string(IKG_SOURCE_DIR) +
      R"(/samples/graphs/identity.json", "clip": "Walk", "feet": "foot_l:toe_l,foot_r:toe_r", "expect": )";
  ikg::test::write_file(dir / "pass.test.json", head + R"([
      {"metric": "max_rotation_deviation", "max": 1e-6},
      {"metric": "peak_angular_acceleration", "max_ratio_to_source": 1.0},
      {"metric": "max_contact_skate", "min": 0.01, "max": 0.5},
      {"metric": "max_leg_extension", "max": 1.0}]})");
  const auto pass = run_ikgraph("test " + shell_quoted(dir / "pass.test.json"));
  INFO(pass.out << pass.err);
  CHECK(pass.exit_code == 0);
  CHECK(pass.out.find("5 passed, 0 failed") != std::string::npos);

  ikg::test::write_file(dir / "fail.test.json", head + R"([
      {"metric": "total_skate", "max": 0.001},
      {"metric": "total_skate", "reduction_at_least": 0.9},
      {"metric": "max_penetration", "max": 0.001}]})");
  const auto fail = run_ikgraph("test " + shell_quoted(dir / "fail.test.json"));
  INFO(fail.out << fail.err);
  CHECK(fail.exit_code == 1);
  CHECK(fail.out.find("1 passed, 2 failed") != std::string::npos);
  CHECK(count(fail.out, "FAIL ") == 2);
  CHECK(fail.out.find("expect[0] total_skate") != std::string::npos);
  CHECK(fail.out.find("max 0.001") != std::string::npos);
  CHECK(fail.out.find("reduction_at_least 90%") != std::string::npos);

  ikg::test::write_file(dir / "bad.test.json", head + R"([{"metric": "skate"}]})");
  const auto bad = run_ikgraph("test " + shell_quoted(dir / "bad.test.json"));
  CHECK(bad.exit_code == 2);
  CHECK(line_count(bad.err) == 1);
  CHECK(bad.err.find("\"skate\" is not a metric") != std::string::npos);
  ikg::test::write_file(dir / "nobound.test.json", head + R"([{"metric": "total_skate"}]})");
  const auto nobound = run_ikgraph("test " + shell_quoted(dir / "nobound.test.json"));
  CHECK(nobound.exit_code == 2);
  CHECK(line_count(nobound.err) == 1);
}

TEST_CASE("html report renders in headless Chromium with its plots", "[tools][html][chromium]") {
  if (std::system("command -v chromium >/dev/null 2>&1") != 0)
    IKG_SKIP("chromium not installed (Debian package chromium)");
  ikg::test::TempDir dir;
  const std::string graph = std::string(IKG_SOURCE_DIR) + "/samples/graphs/walker_legs_fixed.json";
  const auto r =
      run_ikgraph("bake " + shell_quoted(fs::path(graph)) + " --input " +
                  shell_quoted(ikg::test::sample_character()) + " --output " +
                  shell_quoted(dir / "o.glb") + " --html " + shell_quoted(dir / "page.html"));
  REQUIRE(r.exit_code == 0);
  // --dump-dom prints the DOM after parsing and layout: what a browser made of the page.
  const std::string command =
      "chromium --headless --no-sandbox --disable-gpu --no-first-run --user-data-dir=" +
      shell_quoted(dir / "profile") + " --dump-dom " +
      shell_quoted("file://" + (dir / "page.html").string()) + " > " +
      shell_quoted(dir / "dom.html") + " 2> " + shell_quoted(dir / "chromium.log");
  const int status = std::system(command.c_str());
  INFO(ikg::test::read_file(dir / "chromium.log"));
  REQUIRE(status == 0);
  const std::string dom = ikg::test::read_file(dir / "dom.html");
  for (const char* id : {"foot-height", "foot-speed", "skate-per-contact", "filmstrip"})
    CHECK(dom.find(std::string("<svg id=\"") + id + "\"") != std::string::npos);
  CHECK(count(dom, "<polyline class=\"baked\"") >= 4);
  CHECK(count(dom, "<rect class=\"contact\"") >= 2);
  CHECK(count(dom, "class=\"stick baked\"") == 10);
}

namespace {

// `s` and `m` with every length `factor` times larger; with `armature`, under a root scaled by
// 1 / factor instead, so that model space is unchanged (a rig in cm under a 0.01 armature).
std::pair<Skeleton, Motion> scaled(const Skeleton& s, const Motion& m, float factor,
                                   bool armature) {
  Skeleton out = s;
  Motion motion = m;
  const auto scale = [&](Transform& t, int joint) {
    if (joint != 0) t.translation *= factor;
    if (joint == 0 && armature) t.scale = Vec3::Constant(1.0f / factor);
    if (joint == 0 && !armature) t.translation *= factor;
  };
  for (int j = 0; j < s.joint_count(); ++j) scale(out.rest[j], j);
  for (std::size_t i = 0; i < motion.frames.size(); ++i)
    scale(motion.frames[i], static_cast<int>(i % s.joint_count()));
  return {out, motion};
}

// The text of a table row's source and baked values, e.g. "14.00 mm".
std::pair<std::string, std::string> row(const std::string& table, const std::string& label) {
  const std::size_t at = table.find("  " + label + " ");
  if (at == std::string::npos) return {};
  const std::string line = table.substr(at, table.find('\n', at) - at);
  // Columns: label (30), source (16), baked (16), right-aligned.
  const auto trim = [](std::string t) { return t.substr(t.find_first_not_of(' ')); };
  return {trim(line.substr(33, 16)), trim(line.substr(50, 16))};
}

}  // namespace

TEST_CASE("quality table: millimetres for a model in metres, model units for a larger one",
          "[tools][quality]") {
  const Skeleton s = two_feet();
  const Motion source = step_in_place(s, 0.001f), baked = step_in_place(s, 0.0002f);
  const std::string metres = cli::quality_table(measure(s, source, baked), s, cli::report_units(s));
  INFO(metres);
  CHECK(cli::report_units(s).metres);
  CHECK(row(metres, "skate, total").first == "14.00 mm");  // 1 mm per step, 14 steps
  CHECK(row(metres, "skate, total").second == "2.80 mm");
  CHECK(metres.find("units") == std::string::npos);
  CHECK(metres.find(" m/s source") != std::string::npos);

  SECTION("the same rig in cm under a 0.01 armature: model space in metres, the same table") {
    const auto [a, motion] = scaled(s, source, 100.0f, true);
    const Motion baked_motion = scaled(s, baked, 100.0f, true).second;
    CHECK(cli::report_units(a).metres);
    const std::string table =
        cli::quality_table(measure(a, motion, baked_motion), a, cli::report_units(a));
    INFO(table);
    for (const char* label :
         {"skate, total", "skate, max per contact", "penetration", "float while planted"})
      CHECK(row(table, label) == row(metres, label));
  }
  SECTION("the rig modelled 100 times larger, no armature: lengths in model units, labelled") {
    const auto [big, motion] = scaled(s, source, 100.0f, false);
    const Motion baked_motion = scaled(s, baked, 100.0f, false).second;
    const cli::ReportUnits units = cli::report_units(big);
    CHECK_FALSE(units.metres);
    CHECK(units.extent == Approx(100.0f * cli::report_units(s).extent).epsilon(1e-4));
    const cli::QualityReport r = measure(big, motion, baked_motion);
    const std::string table = cli::quality_table(r, big, units);
    INFO(table);
    CHECK(table.find(" mm") == std::string::npos);
    CHECK(table.find(" m/s") == std::string::npos);
    CHECK(table.find(" units/s source") != std::string::npos);
    CHECK(table.find("lengths in model units") != std::string::npos);
    char expected[32];
    std::snprintf(expected, sizeof expected, "%.3f units", double(r.source.total_skate));
    CHECK(row(table, "skate, total").first == expected);
    CHECK(cli::quality_json(r, big, units)["length_units"] == "model units");
    CHECK(cli::quality_json(measure(s, source, baked), s, cli::report_units(s))["length_units"] ==
          "m");
  }
  SECTION("--units cm: the rig 100 times larger shows the metre rig's millimetres and speeds") {
    const auto [big, motion] = scaled(s, source, 100.0f, false);
    const Motion baked_motion = scaled(s, baked, 100.0f, false).second;
    const cli::ReportUnits cm = cli::report_units(big, "cm");
    CHECK(cm.metres);
    CHECK(cm.given);
    const cli::QualityReport r = measure(big, motion, baked_motion);
    const std::string table = cli::quality_table(r, big, cm);
    INFO(table);
    // Float is measured above thresholds in model units, which the two rigs do not share.
    for (const char* label : {"skate, total", "skate, max per contact", "penetration"})
      CHECK(row(table, label) == row(metres, label));
    const auto speeds = [](const std::string& t) { return t.substr(0, t.find('\n')); };
    CHECK(speeds(table).substr(speeds(table).find("ground speed")) ==
          speeds(metres).substr(speeds(metres).find("ground speed")));
    CHECK(table.find("the model in cm (--units cm)") != std::string::npos);
    CHECK(cli::quality_json(r, big, cm)["length_units"] == "cm");
    // The page too: its metrics table and ground speeds as the metre rig's page has them.
    const cli::QualityReport small = measure(s, source, baked);
    const cli::HtmlClip a{"Step", "Step_ik", source.times, source.frames, baked.frames, &small};
    const cli::HtmlClip b{"Step", "Step_ik", motion.times, motion.frames, baked_motion.frames, &r};
    const auto skate_row = [](const std::string& page) {
      const std::size_t from = page.find("<tr><td>skate, total</td>");
      return from == std::string::npos ? "" : page.substr(from, page.find("</tr>", from) - from);
    };
    const auto speed_note = [](const std::string& page) {
      const std::size_t from = page.find("ground speed");
      return page.substr(from, page.find(" baked", from) - from);
    };
    const std::string page_m = cli::html_report("t", s, std::span(&a, 1), cli::report_units(s));
    const std::string page_cm = cli::html_report("t", big, std::span(&b, 1), cm);
    CHECK(skate_row(page_cm) == "<tr><td>skate, total</td><td>14.00 mm</td><td>2.80 mm</td>");
    CHECK(skate_row(page_cm) == skate_row(page_m));
    CHECK(speed_note(page_cm) == speed_note(page_m));
    // Given in mm, the same lengths read ten times smaller.
    CHECK(row(cli::quality_table(r, big, cli::report_units(big, "mm")), "skate, total").first ==
          "1.40 mm");
  }
  SECTION("--units model: a rig in metres shown as is") {
    const cli::ReportUnits model = cli::report_units(s, "model");
    CHECK_FALSE(model.metres);
    const std::string table = cli::quality_table(measure(s, source, baked), s, model);
    CHECK(row(table, "skate, total").first == "0.014 units");
    CHECK(table.find("lengths in model units (--units model)") != std::string::npos);
    CHECK(cli::quality_json(measure(s, source, baked), s, model)["length_units"] == "model units");
  }
}

TEST_CASE("bake --report: the Fox (in cm) in model units, CesiumMan (in m) in mm",
          "[tools][quality]") {
  const auto fox = ikg::test::asset("Fox/Fox.glb");
  const auto cesium = ikg::test::asset("CesiumMan/CesiumMan.glb");
  if (!fox || !cesium) IKG_SKIP("the shared glTF assets (../shared/assets/gltf) are absent");
  ikg::test::TempDir dir;
  const std::string graphs = std::string(IKG_SOURCE_DIR) + "/samples/graphs/";
  struct Case {
    fs::path input;
    std::string graph, clip, units;
  };
  for (const Case& c : {Case{*fox, "fox_foot_plant.json", "Walk", "units"},
                        Case{*fox, "fox_foot_plant.json", "Walk", "cm"},
                        Case{*cesium, "cesiumman_foot_plant.json", "0", "mm"}}) {
    INFO(c.graph << " " << c.units);
    // "cm": the Fox with --units cm, its table in mm as a metre rig's.
    const std::string given = c.units == "cm" ? " --units cm" : "";
    const auto r =
        run_ikgraph("bake " + shell_quoted(graphs + c.graph) + " --input " + shell_quoted(c.input) +
                    " --clip " + c.clip + " --output " + shell_quoted(dir / "out.glb") +
                    " --report " + shell_quoted(dir / "q.json") + given);
    INFO(r.out << r.err);
    REQUIRE(r.exit_code == 0);
    const auto q =
        nlohmann::json::parse(ikg::test::read_file(dir / "q.json"))["clips"][0]["quality"];
    const auto [source, baked] = row(r.out, "skate, total");
    const std::string shown_unit = c.units == "cm" ? "mm" : c.units;
    REQUIRE(source.size() > shown_unit.size());
    CHECK(source.substr(source.size() - shown_unit.size()) == shown_unit);
    CHECK(baked.substr(baked.size() - shown_unit.size()) == shown_unit);
    // The table shows the JSON's model-unit value, times 1000 for mm: the Fox's walk slides tens
    // of cm (it printed 50029.81 mm for 50 cm), CesiumMan's tens of mm.
    const double json_skate = q["source"]["total_skate"].get<double>();
    const double shown = std::stod(source);
    const double per_unit = c.units == "mm" ? 1000.0 : c.units == "cm" ? 10.0 : 1.0;
    CHECK(shown == Approx(json_skate * per_unit).margin(0.01));
    CHECK(shown > 1.0);
    CHECK(shown < (c.units == "cm" ? 10000.0 : 1000.0));
    CHECK(q["length_units"] == (c.units == "mm" ? "m" : c.units == "cm" ? "cm" : "model units"));
    // The ground speed too: the Fox walks in place at about 1 m/s, 100 cm/s in its own units.
    const std::size_t at = r.out.find("ground speed ") + 13;
    const double speed = std::stod(r.out.substr(at));
    const double json_speed = q["ground_velocity"]["source_speed"].get<double>();
    CHECK(speed == Approx(c.units == "cm" ? json_speed / 100.0 : json_speed).margin(0.001));
    CHECK(r.out.substr(r.out.find(' ', at), 5) == (c.units == "units" ? " unit" : " m/s "));
  }
}
