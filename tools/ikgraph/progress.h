// ProgressBar: one self-erasing line on stderr while clips bake, drawn only when stderr is a terminal.
#pragma once

#include <cstddef>
#include <string>

namespace ikg::cli {

// Where a bake stands. Inputs are loaded as the bake goes, so the clips and frames are those of
// the inputs loaded so far.
struct ProgressCounts {
  std::size_t inputs_done = 0, inputs = 0;
  std::size_t clips_done = 0, clips = 0;
  std::size_t frames_done = 0, frames = 0;
};

// The bar's text for a terminal `width` columns wide (no newline, no escape codes), e.g.
// "baking [#########...........] 2/5 clips, 1200/3000 frames", with several inputs
// "baking [####........] 3/16 inputs, 3/4 clips, 1200/1600 frames".
std::string progress_line(const ProgressCounts& counts, int width);

class ProgressBar {
 public:
  // Enabled when stderr is a terminal: scripts and logs see nothing extra.
  ProgressBar();
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  bool enabled() const { return enabled_; }
  void update(const ProgressCounts& counts);
  // Erases the line, so that what follows on the terminal starts on a clean line.
  void clear();

 private:
  bool enabled_;
  bool drawn_ = false;
  int width_ = 80;
};

}  // namespace ikg::cli
