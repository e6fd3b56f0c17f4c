// Inputs made from the bundled walker by `ikgraph bake`, shared by the tool and plugin tests.
#pragma once

#include <filesystem>
#include <string>

#include "support/test_support.h"

namespace ikg::test {

// A path quoted for the shell command line run_ikgraph() builds.
std::string shell_quoted(const std::filesystem::path& p);

// `ikgraph bake GRAPH --input INPUT --output OUTPUT OPTIONS`, which must succeed (REQUIRE);
// returns OUTPUT. `options` starts with a space (" --all-clips").
std::filesystem::path bake_file(const std::filesystem::path& graph,
                                const std::filesystem::path& input,
                                const std::filesystem::path& output,
                                const std::string& options = "");

// The walker with its root held at the origin, its Walk clip replaced: its stance feet slide
// backwards at walking speed and the clip still loops, as an in-place clip comes from a DCC tool.
// Baked once per test program, into a folder removed at exit.
const std::filesystem::path& in_place_walker_file();

// The walker with 8 clips, no two alike, in `dir`: each bake with --all-clips doubles the clips (a
// baked twin beside each source clip, through a graph that changes it), so three give Walk,
// Walk_a, Walk_b, Walk_a_b, ...
std::filesystem::path walker_with_8_clips(const TempDir& dir);

}  // namespace ikg::test
