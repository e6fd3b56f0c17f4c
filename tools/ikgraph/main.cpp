// ikgraph: inspect glTF characters and clips, evaluate and bake animation graphs.
#include <cstdio>
#include <exception>

#include "cli.h"
#include "graph_job.h"
#include "ikg/runtime/batch_heap.h"

int main(int argc, char** argv) {
  // A batch process: see batch_heap.h (the threads of a bake reserve huge pages for their arenas).
  ikg::configure_batch_heap();
  CLI::App app{"ikgraph: an animation graph with IK nodes, over glTF characters and clips"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "ikgraph 0.1.0");

  app.fallthrough();  // --plugin may come after the command's own arguments
  std::vector<std::string> plugins;
  app.add_option("--plugin", plugins,
                 "Load a plugin: a *.plugin.json descriptor or a folder holding one (repeatable)")
      ->check(ikg::cli::non_empty_path());

  ikg::cli::Run run;
  ikg::cli::add_info_command(app, run);
  ikg::cli::add_pose_command(app, run);
  ikg::cli::add_resample_command(app, run);
  ikg::cli::add_graph_command(app, run);
  ikg::cli::add_bake_command(app, run);
  ikg::cli::add_test_command(app, run);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return ikg::cli::exit_ok;
  } catch (const CLI::CallForAllHelp&) {
    std::fputs(app.help("", CLI::AppFormatMode::All).c_str(), stdout);
    return ikg::cli::exit_ok;
  } catch (const CLI::CallForVersion&) {
    std::puts("ikgraph 0.1.0");
    return ikg::cli::exit_ok;
  } catch (const CLI::ParseError& e) {
    // One line, like every other bad input; `--help` shows the usage.
    std::fprintf(stderr, "ikgraph: %s (see ikgraph --help)\n", e.what());
    return ikg::cli::exit_bad_input;
  }
  for (const std::string& p : plugins) ikg::cli::plugin_paths().push_back(p);
  try {
    return run ? run() : ikg::cli::exit_bad_input;
  } catch (const std::exception& e) {
    // Commands report errors as values; reaching here is a bug, but it must not be a crash.
    std::fprintf(stderr, "ikgraph: internal error: %s\n", e.what());
    return ikg::cli::exit_failed;
  }
}
