#include "progress.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace ikg::cli {

std::string progress_line(std::size_t clips_done, std::size_t clips, std::size_t frames_done,
                          std::size_t frames, int width) {
  // Frames measure the work better than clips, which can differ a hundredfold in length.
  frames_done = std::min(frames_done, frames);
  std::string counts = " ";  // appended piece by piece: GCC 12 misreads `" " + to_string()`
  counts += std::to_string(clips_done);
  counts += "/";
  counts += std::to_string(clips);
  counts += " clips, ";
  counts += std::to_string(frames_done);
  counts += "/";
  counts += std::to_string(frames);
  counts += " frames";
  const std::string label = "baking ";
  // One column spare: writing the last column makes some terminals wrap.
  const int room = width - 1 - static_cast<int>(label.size() + counts.size()) - 2;
  if (room < 10) return (label + counts.substr(1)).substr(0, std::max(width - 1, 0));
  const int bar = std::min(room, 40);
  const int filled =
      frames == 0 ? bar : static_cast<int>(static_cast<double>(frames_done) / frames * bar);
  return label + "[" + std::string(filled, '#') + std::string(bar - filled, '.') + "]" + counts;
}

ProgressBar::ProgressBar(std::size_t clips, std::size_t frames)
    : clips_(clips), frames_(frames), enabled_(isatty(STDERR_FILENO) == 1) {
  if (!enabled_) return;
  winsize size{};
  if (ioctl(STDERR_FILENO, TIOCGWINSZ, &size) == 0 && size.ws_col > 0) width_ = size.ws_col;
}

ProgressBar::~ProgressBar() { clear(); }

void ProgressBar::update(std::size_t clips_done, std::size_t frames_done) {
  if (!enabled_) return;
  // \r and erase-to-end-of-line: the bar redraws in place.
  std::fprintf(stderr, "\r%s\033[K",
               progress_line(clips_done, clips_, frames_done, frames_, width_).c_str());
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
