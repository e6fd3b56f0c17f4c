// Atomic file writes: a temporary file beside the target, renamed over it once whole.
//
// A crash, a full disk or a failed rename leaves the previous target (or none), never a torn one,
// and no temporary file behind. The temporary file is in the target's folder because a rename
// across file systems fails.
#pragma once

#include <filesystem>
#include <initializer_list>
#include <span>
#include <string>
#include <string_view>

#include "ikg/runtime/result.h"

namespace ikg {

// A hidden name beside `target` (".<name>.tmp-<pid>-<n>"), unique to this process and call, so
// that it clashes with no user file and no other writer.
std::filesystem::path temp_path_beside(const std::filesystem::path& target);

// One target being replaced: write() (or a library given temp()) fills the temporary file, and
// commit() renames it over the target. Until then the target is untouched; destroyed or
// discarded before commit(), it removes the temporary file. Errors name the target.
class PendingFile {
 public:
  // `what` names the contents in messages ("the report"); empty: nothing.
  explicit PendingFile(std::filesystem::path target, std::string what = {});
  ~PendingFile();
  PendingFile(const PendingFile&) = delete;
  PendingFile& operator=(const PendingFile&) = delete;

  const std::filesystem::path& target() const { return target_; }
  const std::filesystem::path& temp() const { return temp_; }

  // Writes `parts` one after another as the whole temporary file. On failure the temporary file
  // is removed: "<target>: cannot write[ <what>]: <why>".
  Status write(std::span<const std::string_view> parts);
  Status write(std::initializer_list<std::string_view> parts) {
    return write(std::span(parts.begin(), parts.size()));
  }
  // Renames the temporary file over the target; on failure removes it: "<target>: cannot rename
  // the temporary file into place: <why>".
  Status commit();
  // Removes the temporary file, if any (idempotent).
  void discard();
  // An error naming the target for a failure the caller met while filling temp() (a library
  // writing it): "<target>: cannot write[ <what>]: <why>"; the temporary file is removed.
  Error failed(const std::string& why);

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  std::string what_;
  bool done_ = false;  // committed or discarded: nothing left to remove
};

// PendingFile(target, what).write(parts) then commit().
Status write_file_atomically(const std::filesystem::path& target,
                             std::span<const std::string_view> parts, std::string what = {});
inline Status write_file_atomically(const std::filesystem::path& target,
                                    std::initializer_list<std::string_view> parts,
                                    std::string what = {}) {
  return write_file_atomically(target, std::span(parts.begin(), parts.size()), std::move(what));
}

}  // namespace ikg
