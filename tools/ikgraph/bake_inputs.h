// bake_inputs: the inputs of one `ikgraph bake` as a pipeline on a pool — load, bake, write each.
#pragma once

#include <span>
#include <string>
#include <vector>

namespace ikg::cli {

// What `ikgraph bake` was asked, for one input: the command's options with `input` and `output`
// (and the side files, --report, --html and --exr) resolved for it.
struct BakeCommandOptions {
  std::string graph;
  std::vector<std::string> inputs;  // --input, repeatable
  std::string input;                // the input being baked: each of `inputs` in turn
  std::string output;               // its output: --output, or DIR/<input's file name>
  std::string output_dir;
  int jobs = 0;  // threads; 0: every core
  std::string exr;
  std::string skin;
  std::string clip;
  bool all_clips = false;
  float fps = 0.0f;
  bool fps_given = false;
  std::string report;
  std::string html;  // --html: the quality report as a page
  std::string feet;  // --feet ANKLE[:TOE],...: the feet the quality report measures
  std::string units = "auto";  // --units: the model's unit for the report (report_units())
  std::string reduce;  // --reduce TOL: key reduction, metres (not given: every frame a key)
  std::string reduce_contacts;  // --reduce-contacts TOL
  bool reduce_given = false, reduce_contacts_given = false;
  std::string suffix = "_ik";
  bool replace = false;
};

// Bakes every input on `threads` threads and prints what a bake prints: on success each input's
// lines on stdout and warnings on stderr, in input order whatever the thread count; on failure
// the warnings up to the first failed input (in input order) and its one error line, after
// removing every file this bake wrote. Each input is loaded, its clips baked (each clip a task),
// and its files written as soon as its clips are done, lowest input first: a library of many
// inputs keeps about one input per thread in memory. Returns the exit code.
int bake_inputs(std::span<const BakeCommandOptions> inputs, int threads);

}  // namespace ikg::cli
