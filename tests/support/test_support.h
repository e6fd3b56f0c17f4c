// Helpers shared by the tests: sample asset paths, temporary folders, running the CLI.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ikg::test {

// The shared glTF sample asset folder, or nullopt (the caller skips with a message).
std::optional<std::filesystem::path> assets_dir();
// Path of a shared asset, e.g. asset("CesiumMan/CesiumMan.glb"), or nullopt when absent.
std::optional<std::filesystem::path> asset(const std::string& relative);
// The bundled sample character built by samples/.
std::filesystem::path sample_character();

// A fresh empty folder under the system temp folder, removed when the object dies.
class TempDir {
 public:
  explicit TempDir(const std::string& tag = "ikg");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

struct CommandResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};
// Runs the ikgraph executable with the given argument string (shell-quoted by the caller).
CommandResult run_ikgraph(const std::string& args);

// The Khronos glTF-Validator over `files` (one node process), when the node side of the tests is
// installed (tests/node, `npm ci`): "" when every file has zero errors, otherwise its report;
// nullopt when node or the validator is absent (the caller skips with a message).
std::optional<std::string> validate_gltf(const std::vector<std::filesystem::path>& files);

void write_file(const std::filesystem::path& path, const std::string& bytes);
std::string read_file(const std::filesystem::path& path);

}  // namespace ikg::test

// Catch2 v2 has no SKIP: report why, then leave the test case.
#define IKG_SKIP(message)        \
  do {                           \
    WARN("skipped: " << message); \
    return;                      \
  } while (false)
