// Which tokens the model sees when a dance is longer than its window (docs/FORMAT.md 5,
// "Windows longer than block_size"; generation and scoring follow the same rule): the
// window holds the prefix (BOS + conditioning), the newest whole frames from
// `first_frame()` on, and the frame being predicted. The window is chosen per frame: frame
// k is predicted, all of its tokens, with one window. When frame k's last token would need
// more than block_size inputs, the window slides to keep the newest `keep_frames()` whole
// frames before k and the cache is re-filled in one batched pass. Generation and scoring
// share this rule, so a score measures exactly the contexts that sampling uses.
#pragma once
#include <vector>

namespace dancelm {

class ContextWindow {
 public:
  // keep_frames <= 0 picks the default: three quarters of the whole frames that fit.
  // Throws dancelm::Error when not even one whole frame and a frame in progress fit.
  ContextWindow(int block_size, int prefix_length, int tokens_per_frame, int keep_frames = 0);

  // Whether frame k (0-based, after the prefix) can be predicted with the current window.
  bool frame_fits(int k) const;
  // Slides (never back) so that frame k fits; returns whether the window moved.
  bool slide_for_frame(int k);
  // Sequence index of the first token after the prefix that the window holds.
  int first_token() const { return prefix_ + first_frame_ * tpf_; }
  int first_frame() const { return first_frame_; }
  int keep_frames() const { return keep_; }
  // The most whole frames before the predicted one that the window can hold.
  int max_whole_frames() const { return capacity_; }

 private:
  int block_, prefix_, tpf_, capacity_, keep_;
  int first_frame_ = 0;
};

// One window of a whole pass: it holds the prefix and frames first_frame..last_frame, and
// predicts frames first_predicted..last_frame (those before first_predicted are context).
struct WindowSpan {
  int first_frame;
  int first_predicted;
  int last_frame;
};

// The windows with which frames 0..frames-1 are predicted, in order: `window` (one that has
// not slid yet) slid frame by frame, as generation and scoring slide it. Bound as
// dancelm_native.ContextWindow.windows, which the PyTorch scorers use.
std::vector<WindowSpan> window_spans(ContextWindow window, int frames);

}  // namespace dancelm
