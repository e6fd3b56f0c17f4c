#include "ikg/runtime/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>

namespace ikg {
namespace fs = std::filesystem;

namespace {
std::atomic<unsigned> temp_counter{0};
}  // namespace

fs::path temp_path_beside(const fs::path& target) {
  // Appended piecewise: GCC 12 warns (-Wrestrict, a false positive) on "." + string.
  std::string name(1, '.');
  name.append(target.filename().string());
  name.append(".tmp-");
  name.append(std::to_string(::getpid()));
  name.push_back('-');
  name.append(std::to_string(temp_counter++));
  return target.parent_path() / name;
}

PendingFile::PendingFile(fs::path target, std::string what)
    : target_(std::move(target)), temp_(temp_path_beside(target_)), what_(std::move(what)) {}

PendingFile::~PendingFile() {
  discard();
}

void PendingFile::discard() {
  if (done_) return;
  std::error_code ec;
  fs::remove(temp_, ec);
  done_ = true;
}

Error PendingFile::failed(const std::string& why) {
  discard();
  return Error{target_.string() + ": cannot write" + (what_.empty() ? "" : " " + what_) + ": " +
               why};
}

Status PendingFile::write(std::span<const std::string_view> parts) {
  std::ofstream out(temp_, std::ios::binary | std::ios::trunc);
  if (!out) return failed(std::strerror(errno));
  done_ = false;  // a file exists again (after a discard): it must go if not committed
  for (std::string_view part : parts)
    out.write(part.data(), static_cast<std::streamsize>(part.size()));
  out.close();
  if (!out) return failed("write failed");
  return Ok{};
}

Status PendingFile::commit() {
  std::error_code ec;
  fs::rename(temp_, target_, ec);
  if (ec) {
    const std::string message = ec.message();
    discard();
    return Error{target_.string() + ": cannot rename the temporary file into place: " + message};
  }
  done_ = true;
  return Ok{};
}

Status write_file_atomically(const fs::path& target, std::span<const std::string_view> parts,
                             std::string what) {
  PendingFile file(target, std::move(what));
  if (Status s = file.write(parts); !s) return s;
  return file.commit();
}

}  // namespace ikg
