// Atomic file writes (runtime/include/ikg/runtime/atomic_file.h): whole files or none, no
// temporary file left behind, the temporary file in the target's folder.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <random>
#include <set>
#include <string>

#include "ikg/runtime/atomic_file.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using ikg::test::read_file;
using ikg::test::TempDir;
using ikg::test::write_file;

namespace {

std::set<std::string> listing(const fs::path& folder) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder))
    names.insert(entry.path().filename().string());
  return names;
}

// Bytes of every value 0-255, NULs and newlines included, of a length drawn from `rng`.
std::string random_bytes(std::mt19937& rng, std::size_t max_size) {
  std::uniform_int_distribution<std::size_t> size(0, max_size);
  std::uniform_int_distribution<int> byte(0, 255);
  std::string out(size(rng), '\0');
  for (char& c : out) c = static_cast<char>(byte(rng));
  return out;
}

}  // namespace

TEST_CASE("atomic file: writes the parts in order and nothing else", "[runtime][atomic_file]") {
  TempDir dir;
  std::mt19937 rng(20261215);
  for (int round = 0; round < 20; ++round) {
    const std::string a = random_bytes(rng, 5000), b = random_bytes(rng, 70000);
    const fs::path target = dir / "out.bin";
    REQUIRE(ikg::write_file_atomically(target, {a, b}).ok());
    CHECK(read_file(target) == a + b);
    CHECK(listing(dir.path()) == std::set<std::string>{"out.bin"});
  }
  // No parts: an empty file.
  REQUIRE(ikg::write_file_atomically(dir / "empty", {}).ok());
  CHECK(fs::file_size(dir / "empty") == 0);
}

TEST_CASE("atomic file: replaces the target by a rename", "[runtime][atomic_file]") {
  TempDir dir;
  const fs::path target = dir / "report.json";
  write_file(target, "old contents, longer than the new ones");
  // A hard link keeps the old inode: a rename leaves it whole, writing in place would change it.
  fs::create_hard_link(target, dir / "link");
  REQUIRE(ikg::write_file_atomically(target, {"new"}).ok());
  CHECK(read_file(target) == "new");
  CHECK(read_file(dir / "link") == "old contents, longer than the new ones");
  CHECK(listing(dir.path()) == std::set<std::string>{"report.json", "link"});
}

TEST_CASE("atomic file: the target is untouched until commit", "[runtime][atomic_file]") {
  TempDir dir;
  const fs::path target = dir / "clip.glb";
  write_file(target, "previous");
  {
    ikg::PendingFile file(target, "the clip");
    // Beside the target (a rename across file systems fails), hidden, not the target.
    CHECK(file.temp().parent_path() == target.parent_path());
    CHECK(file.temp().filename().string().front() == '.');
    CHECK(file.temp() != target);
    REQUIRE(file.write({"next ", "bytes"}).ok());
    CHECK(read_file(target) == "previous");
    CHECK(read_file(file.temp()) == "next bytes");
    REQUIRE(file.commit().ok());
    CHECK(read_file(target) == "next bytes");
  }
  CHECK(listing(dir.path()) == std::set<std::string>{"clip.glb"});

  // Dropped before commit: the temporary file goes, the target stays as it was.
  {
    ikg::PendingFile file(target);
    REQUIRE(file.write({"abandoned"}).ok());
    CHECK(fs::exists(file.temp()));
  }
  CHECK(read_file(target) == "next bytes");
  CHECK(listing(dir.path()) == std::set<std::string>{"clip.glb"});

  // A library that failed while writing temp() itself: failed() removes what it wrote.
  {
    ikg::PendingFile file(target, "the texture");
    write_file(file.temp(), "half a fi");
    const ikg::Error e = file.failed("disk full");
    CHECK(e.message == target.string() + ": cannot write the texture: disk full");
    CHECK_FALSE(fs::exists(file.temp()));
  }
  CHECK(listing(dir.path()) == std::set<std::string>{"clip.glb"});
}

TEST_CASE("atomic file: temporary names are unique", "[runtime][atomic_file]") {
  std::set<fs::path> names;
  for (int i = 0; i < 100; ++i) names.insert(ikg::temp_path_beside("dir/a.txt"));
  CHECK(names.size() == 100);
  CHECK(ikg::temp_path_beside("a.txt").parent_path().empty());  // the current folder
}

TEST_CASE("atomic file: failures name the file and leave nothing", "[runtime][atomic_file]") {
  TempDir dir;
  SECTION("no such folder") {
    const fs::path target = dir / "missing" / "out.gltf";
    const ikg::Status s = ikg::write_file_atomically(target, {"x"}, "the copy");
    REQUIRE_FALSE(s.ok());
    CHECK_THAT(s.error().message, Catch::StartsWith(target.string() + ": cannot write the copy: "));
    CHECK(listing(dir.path()).empty());
  }
  SECTION("the rename fails: the target is a folder that is not empty") {
    const fs::path target = dir / "taken.glb";
    fs::create_directories(target / "inside");
    const ikg::Status s = ikg::write_file_atomically(target, {"bytes"});
    REQUIRE_FALSE(s.ok());
    CHECK_THAT(
        s.error().message,
        Catch::StartsWith(target.string() + ": cannot rename the temporary file into place: "));
    CHECK(listing(dir.path()) == std::set<std::string>{"taken.glb"});
    CHECK(listing(target) == std::set<std::string>{"inside"});
  }
  SECTION("an unwritable folder") {
    const fs::path locked = dir / "locked";
    fs::create_directory(locked);
    write_file(locked / "out.json", "kept");
    fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
    const bool root = ::access(locked.c_str(), W_OK) == 0;  // root ignores permissions
    if (!root) {
      const ikg::Status s = ikg::write_file_atomically(locked / "out.json", {"new"});
      REQUIRE_FALSE(s.ok());
      CHECK_THAT(s.error().message, Catch::Contains("out.json"));
      CHECK(listing(locked) == std::set<std::string>{"out.json"});
      CHECK(read_file(locked / "out.json") == "kept");
    }
    fs::permissions(locked, fs::perms::owner_all);
    if (root) IKG_SKIP("running as root, which may write into a read-only folder");
  }
}
