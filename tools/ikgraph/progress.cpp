#include "progress.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace ikg::cli {

std::string progress_line(const ProgressCounts& c, int width) {
  std::string counts = " ";  // appended piece by piece: GCC 12 misreads `" " + to_string()`
  if (c.inputs > 1) {
    counts += std::to_string(c.inputs_done);
    counts += "/";
    counts += std::to_string(c.inputs);
    counts += " inputs, ";
  }
  counts += std::to_string(c.clips_done);
  counts += "/";
  counts += std::to_string(c.clips);
  counts += " clips, ";
  counts += std::to_string(std::min(c.frames_done, c.frames));
  counts += "/";
  counts += std::to_string(c.frames);
  counts += " frames";
  // Frames measure the work better than clips, which can differ a hundredfold in length; until
  // every input is loaded their total is not known, and finished inputs measure it instead.
  double done = 1.0;
  if (c.inputs > 1 && c.inputs_done < c.inputs) done = static_cast<double>(c.inputs_done) / c.inputs;
  else if (c.frames > 0) done = static_cast<double>(std::min(c.frames_done, c.frames)) / c.frames;
  const std::string label = "baking ";
  // One column spare: writing the last column makes some terminals wrap.
  const int room = width - 1 - static_cast<int>(label.size() + counts.size()) - 2;
  if (room < 10) return (label + counts.substr(1)).substr(0, std::max(width - 1, 0));
  const int bar = std::min(room, 40);
  const int filled = static_cast<int>(done * bar);
  return label + "[" + std::string(filled, '#') + std::string(bar - filled, '.') + "]" + counts;
}

ProgressBar::ProgressBar() : enabled_(isatty(STDERR_FILENO) == 1) {
  if (!enabled_) return;
  winsize size{};
  if (ioctl(STDERR_FILENO, TIOCGWINSZ, &size) == 0 && size.ws_col > 0) width_ = size.ws_col;
}

ProgressBar::~ProgressBar() { clear(); }

void ProgressBar::update(const ProgressCounts& counts) {
  if (!enabled_) return;
  // \r and erase-to-end-of-line: the bar redraws in place.
  std::fprintf(stderr, "\r%s\033[K",
               progress_line(counts, width_).c_str());
  std::fflush(stderr);
  drawn_ = true;
}

void ProgressBar::clear() {
  if (!drawn_) return;
  std::fputs("\r\033[K", stderr);
  std::fflush(stderr);
  drawn_ = false;
}

}  // namespace ikg::cli
