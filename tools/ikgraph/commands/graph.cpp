// `ikgraph graph nodes|check|dot`: the node palette, compile-only checks, and Graphviz output.
#include <cstdio>
#include <string>

#include "cli.h"
#include "graph_job.h"
#include "ikg/graph/dot.h"
#include "ikg/graph/palette.h"

namespace ikg::cli {
namespace {

struct GraphOptions {
  bool json = false;
  std::string graph;
  std::string input;
  std::string skin;
};

int run_nodes(const GraphOptions& o) {
  auto registry = node_registry();
  if (!registry) return fail(registry.error());
  const std::string text = o.json ? palette_json(**registry) : palette_text(**registry);
  std::fputs(text.c_str(), stdout);
  if (!text.empty() && text.back() != '\n') std::fputc('\n', stdout);
  return exit_ok;
}

int run_check(const GraphOptions& o) {
  auto job = prepare_graph(o.graph, o.input, o.skin);
  if (!job) return fail(job.error());
  const CompiledGraph& g = *(*job)->graph;
  int live = 0;
  for (const CompiledNode& n : g.nodes()) live += n.live();
  std::printf("%s: ok, %zu nodes (%d evaluated, %zu culled) against skeleton \"%s\"\n",
              o.graph.c_str(), g.nodes().size(), live, g.nodes().size() - live,
              (*job)->target_skeleton().name.c_str());
  return exit_ok;
}

int run_dot(const GraphOptions& o) {
  if (!o.input.empty()) {
    auto job = prepare_graph(o.graph, o.input, o.skin);
    if (!job) return fail(job.error());
    std::fputs(to_dot(*(*job)->graph).c_str(), stdout);
    return exit_ok;
  }
  auto file = load_graph(o.graph);
  if (!file) return fail(file.error());
  std::fputs(to_dot(*file).c_str(), stdout);
  return exit_ok;
}

}  // namespace

void add_graph_command(CLI::App& app, Run& run) {
  auto o = std::make_shared<GraphOptions>();
  CLI::App* cmd = app.add_subcommand("graph", "Inspect node types and graph files");
  cmd->require_subcommand(1);

  CLI::App* nodes = cmd->add_subcommand("nodes", "List every node type: pins, parameters, docs");
  nodes->add_flag("--json", o->json, "Print JSON");
  nodes->callback([&run, o] { run = [o] { return run_nodes(*o); }; });

  CLI::App* check =
      cmd->add_subcommand("check", "Compile a graph against a file; report every error");
  check->add_option("graph", o->graph, "Graph file (.json)")->required()->check(non_empty_path());
  check->add_option("--input", o->input, "glTF file whose skeleton and clips the graph uses")
      ->required()
      ->check(non_empty_path());
  check->add_option("--skin", o->skin, "Skeleton by skin name or index (default: 0)");
  check->callback([&run, o] { run = [o] { return run_check(*o); }; });

  CLI::App* dot = cmd->add_subcommand("dot", "Print a graph as Graphviz DOT");
  dot->add_option("graph", o->graph, "Graph file (.json)")->required()->check(non_empty_path());
  dot->add_option("--input", o->input, "Compile first and show the schedule and culled nodes")
      ->check(non_empty_path());
  dot->add_option("--skin", o->skin, "Skeleton by skin name or index (default: 0)");
  dot->callback([&run, o] { run = [o] { return run_dot(*o); }; });
}

}  // namespace ikg::cli
