// ProgressBar: one self-erasing line on stderr while clips bake, drawn only when stderr is a terminal.
#pragma once

#include <cstddef>
#include <string>

namespace ikg::cli {

// The bar's text for a terminal `width` columns wide (no newline, no escape codes), e.g.
// "baking [#########...........] 2/5 clips, 1200/3000 frames".
std::string progress_line(std::size_t clips_done, std::size_t clips, std::size_t frames_done,
                          std::size_t frames, int width);

class ProgressBar {
 public:
  // Enabled when stderr is a terminal: scripts and logs see nothing extra.
  ProgressBar(std::size_t clips, std::size_t frames);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  bool enabled() const { return enabled_; }
  void update(std::size_t clips_done, std::size_t frames_done);
  // Erases the line, so that what follows on the terminal starts on a clean line.
  void clear();

 private:
  std::size_t clips_;
  std::size_t frames_;
  bool enabled_;
  bool drawn_ = false;
  int width_ = 80;
};

}  // namespace ikg::cli
