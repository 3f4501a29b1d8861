#include "generate/context_window.h"

#include <algorithm>
#include <string>

#include "base/error.h"

namespace dancelm {

ContextWindow::ContextWindow(int block_size, int prefix_length, int tokens_per_frame,
                             int keep_frames)
    : block_(block_size), prefix_(prefix_length), tpf_(tokens_per_frame) {
  // Whole frames that fit beside the prefix and the inputs of a frame's last token.
  capacity_ = (block_ - prefix_ - (tpf_ - 1)) / tpf_;
  if (capacity_ < 1)
    throw Error("the model's window of " + std::to_string(block_size) +
                " tokens cannot hold the conditioning prefix and two frames of " +
                std::to_string(tokens_per_frame) + " tokens");
  keep_ = keep_frames > 0 ? std::min(keep_frames, capacity_)
                          : std::max(1, capacity_ - std::max(1, capacity_ / 4));
}

bool ContextWindow::frame_fits(int k) const {
  // Inputs of frame k's last token: prefix, frames first_frame_..k-1, tpf - 1 of frame k.
  return prefix_ + (k - first_frame_) * tpf_ + tpf_ - 1 <= block_;
}

bool ContextWindow::slide_for_frame(int k) {
  if (frame_fits(k)) return false;
  first_frame_ = std::max(first_frame_, k - keep_);
  return true;
}

std::vector<WindowSpan> window_spans(ContextWindow window, int frames) {
  std::vector<WindowSpan> spans;
  for (int k = 0; k < frames; ++k) {
    if (spans.empty() || window.slide_for_frame(k))
      spans.push_back({window.first_frame(), k, k});
    else
      spans.back().last_frame = k;
  }
  return spans;
}

}  // namespace dancelm
