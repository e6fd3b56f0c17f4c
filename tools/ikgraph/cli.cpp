#include "cli.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>

#include "ikg/graph/baker.h"
#include "ikg/runtime/atomic_file.h"

namespace ikg::cli {

int fail(const Error& error) {
  std::fprintf(stderr, "%s\n", error.message.c_str());
  return exit_bad_input;
}

const CLI::Validator& non_empty_path() {
  // No description: the help text shows the option's own.
  static const CLI::Validator validator(
      [](const std::string& value) { return value.empty() ? std::string("empty path") : ""; }, "");
  return validator;
}

void print_warnings(const std::vector<std::string>& warnings) {
  for (const std::string& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
}

Status check_frame_budget(const std::string& file, const Clip& clip, float fps, int joints) {
  if (auto why = bake_too_large(clip, fps, joints))
    return Error{file + ": clip \"" + clip.name + "\": " + *why};
  return Ok{};
}

Status check_fps(const char* option, float fps) {
  if (fps >= min_fps && fps <= max_fps) return Ok{};
  char text[160];
  std::snprintf(text, sizeof text, ": %g is not a frame rate in [%g, %g] (frames per second)",
                static_cast<double>(fps), static_cast<double>(min_fps),
                static_cast<double>(max_fps));
  return Error{option + std::string(text)};
}

std::filesystem::path file_key(const std::filesystem::path& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path name = path.filename();
  // A name that is itself a link, or that moves up or stays ("..", "."), needs the whole path.
  if (name.empty() || name == "." || name == ".." || fs::is_symlink(fs::symlink_status(path, ec)))
    return fs::weakly_canonical(path, ec);
  static std::mutex mutex;
  static std::map<fs::path, fs::path> folders;  // as given -> resolved
  const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::lock_guard lock(mutex);
  auto it = folders.find(folder);
  if (it == folders.end()) it = folders.emplace(folder, fs::weakly_canonical(folder, ec)).first;
  return it->second / name;
}

Status write_file_atomically(const std::filesystem::path& path, std::string_view bytes,
                             std::string_view what) {
  return ikg::write_file_atomically(path, {bytes}, std::string(what));
}

Result<std::vector<float>> parse_times(const std::string& text) {
  std::vector<float> times;
  std::size_t begin = 0;
  while (begin <= text.size()) {
    std::size_t end = text.find(',', begin);
    if (end == std::string::npos) end = text.size();
    const std::string item = text.substr(begin, end - begin);
    char* stop = nullptr;
    const double t = std::strtod(item.c_str(), &stop);
    // Times are floats: 1e39 is finite as a double but infinite once stored.
    if (item.empty() || stop != item.c_str() + item.size() ||
        !std::isfinite(static_cast<float>(t))) {
      return Error{"--times: \"" + item + "\" is not a finite time in seconds (item " +
                   std::to_string(times.size()) + ")"};
    }
    times.push_back(static_cast<float>(t));
    begin = end + 1;
  }
  return times;
}

}  // namespace ikg::cli
