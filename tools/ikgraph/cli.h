// The ikgraph command line: commands register themselves on the CLI11 app and return exit codes.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "ikg/runtime/clip.h"
#include "ikg/runtime/result.h"

namespace ikg::cli {

// Exit codes are a contract: scripts test them.
enum ExitCode : int {
  exit_ok = 0,
  exit_failed = 1,     // the command ran, and what it checked failed (e.g. `ikgraph test`)
  exit_bad_input = 2,  // a file, graph, bone name or parameter is wrong: one line on stderr
};

// Prints the error's one line on stderr and returns exit_bad_input.
int fail(const Error& error);

// Prints "warning: ..." lines on stderr.
void print_warnings(const std::vector<std::string>& warnings);

// For every option or argument naming a file or folder: "" is refused while parsing, as
// "ikgraph: --output: empty path (see ikgraph --help)", instead of being looked up as a file
// named "" (": file not found").
const CLI::Validator& non_empty_path();

// A subcommand's body runs after parsing; its result is the process's exit code.
using Run = std::function<int()>;

void add_info_command(CLI::App& app, Run& run);
void add_pose_command(CLI::App& app, Run& run);
void add_resample_command(CLI::App& app, Run& run);
void add_graph_command(CLI::App& app, Run& run);
void add_bake_command(CLI::App& app, Run& run);
void add_test_command(CLI::App& app, Run& run);

// Refuses a bake or resample of `clip` at `fps` whose frames would not fit in memory (more than
// 2^26 joint transforms, 2.7 GB): a damaged key time or a mistyped rate, not a request. Checked
// before frame_times(), which would itself allocate them.
Status check_frame_budget(const std::string& file, const Clip& clip, float fps, int joints);

// The frame rates a user may ask for (--fps, a graph test's "fps"), in frames per second. Below 1
// a clip of a few seconds bakes to little more than its end frames (1e-30 gave two); above 1000
// the frames outnumber any clip's keys many times over: both are typos, not requests.
inline constexpr float min_fps = 1.0f;
inline constexpr float max_fps = 1000.0f;

// Refuses a frame rate outside [min_fps, max_fps] (NaN too) with one line naming `option`
// ("--fps", or "spec.json: fps"). Only for a rate the user gave: 0 is refused like any other, so
// a command whose default is "the clip's key rate" checks only when the option was given
// (CLI::Option::count()), and never takes a bad value as that default.
Status check_fps(const char* option, float fps);

// ikg::write_file_atomically for one string: the previous file (or none) stays on failure, never a
// torn one. The error names `path` and `what` ("the snapshot", "the report").
Status write_file_atomically(const std::filesystem::path& path, std::string_view bytes,
                             std::string_view what);

// What tells whether two paths name one file, as std::filesystem::weakly_canonical gives it
// (symbolic links, "." and ".." resolved), with each folder resolved once per process: a bake of
// many inputs into one folder resolved the whole path of every file, several times each, a
// readlink per component (0.8 ms of a 16-input bake before its first load). Thread-safe.
std::filesystem::path file_key(const std::filesystem::path& path);

// Parses "0,0.5,1" into times; rejects empty items and non-finite values.
Result<std::vector<float>> parse_times(const std::string& text);

}  // namespace ikg::cli
