#include "support/test_support.h"

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace ikg::test {

namespace fs = std::filesystem;

std::optional<fs::path> assets_dir() {
  fs::path dir = IKG_ASSETS_DIR;
  if (const char* env = std::getenv("IKG_ASSETS_DIR")) dir = env;
  std::error_code ec;
  if (fs::is_directory(dir, ec)) return dir;
  return std::nullopt;
}

std::optional<fs::path> asset(const std::string& relative) {
  auto dir = assets_dir();
  if (!dir) return std::nullopt;
  fs::path p = *dir / relative;
  std::error_code ec;
  if (!fs::exists(p, ec)) return std::nullopt;
  return p;
}

fs::path sample_character() { return fs::path(IKG_SAMPLE_DIR) / "walker.glb"; }

TempDir::TempDir(const std::string& tag) {
  static std::atomic<int> counter{0};
  std::random_device rd;
  path_ = fs::temp_directory_path() /
          (tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + "-" +
           std::to_string(rd() % 100000));
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

void write_file(const fs::path& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!f) throw std::runtime_error("cannot write " + path.string());
}

std::string read_file(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

std::optional<std::string> validate_gltf(const std::vector<fs::path>& files) {
  const fs::path script = fs::path(IKG_SOURCE_DIR) / "tests/node/validate.mjs";
  // The stamp is written by tests/node/npm_ci.cmake once `npm ci` has finished.
  const fs::path stamp = fs::path(IKG_SOURCE_DIR) / "tests/node/node_modules/.ikg-lock-sha256";
  if (!fs::exists(script) || !fs::exists(stamp) ||
      std::system("node --version >/dev/null 2>&1") != 0) {
    return std::nullopt;
  }
  TempDir dir("ikg-validate");
  std::string command = "node '" + script.string() + "'";
  for (const auto& file : files) command += " '" + file.string() + "'";
  command += " >'" + (dir / "out.txt").string() + "' 2>&1";
  const int status = std::system(command.c_str());
  const std::string out = read_file(dir / "out.txt");
  return status == 0 ? std::string() : out;
}

CommandResult run_ikgraph(const std::string& args) {
  TempDir dir("ikg-run");
  const fs::path out = dir / "out.txt";
  const fs::path err = dir / "err.txt";
  const std::string command = std::string("'") + IKGRAPH_EXE + "' " + args + " >'" + out.string() +
                              "' 2>'" + err.string() + "' </dev/null";
  const int status = std::system(command.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = read_file(out);
  r.err = read_file(err);
  return r;
}

}  // namespace ikg::test
