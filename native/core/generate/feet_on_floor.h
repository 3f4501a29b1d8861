// The contact step inside the generation loop (docs/TRAINING.md, "The contact step"): per
// variation, every sampled frame is decoded (its controlled channels at the animator's exact
// values, its root integrated from the last solved frame), its feet planted by contact_step,
// kept as solved (not as bin centres) and re-binned, so that the tokens the model sees next
// are those of what will be written. Contact and controlled channels keep their bins.
#pragma once
#include <string>
#include <vector>

#include "generate/contact_step.h"
#include "tokens/tokenizer.h"

namespace dancelm {

struct FeetOnFloorSetup {
  double floor = 0.0;  // the floor's world height the feet land on
  // The frame before the first generated one: the prompt's last frame (or the animator's at
  // that frame when the root is controlled), with the floor decoded heights are above.
  RootState start;
  ContactControls controls;
  // Generated frames x channels: a controlled channel's exact value, NaN where sampled.
  std::vector<double> keyed;
};

// What the contact step did over a generation: foot-frames planted, and of those the ones not
// the anchor (held by IK from the solved or the animator's root) with what is left of their
// error (the ankle's distance from its plant, metres).
struct ContactSummary {
  int frames = 0;
  int planted_foot_frames = 0;
  int anchored_frames = 0;   // frames whose root was solved from an anchor
  int held_foot_frames = 0;  // planted feet other than the anchor
  double mean_error = 0.0;   // over the held foot-frames
  double max_error = 0.0;
  std::string to_json() const;
};
ContactSummary summarize_contact(const std::vector<ContactReport>& reports);

class FeetOnFloor {
 public:
  // `setup` is shared by the variations and must outlive this.
  FeetOnFloor(const Tokenizer& tokenizer, const FeetOnFloorSetup& setup);

  // Generated frame g (frames in order from 0): `bins` (one per channel) in as sampled, out
  // with the solved root and legs re-binned.
  void step(int g, int* bins);

  const Clip& solved() const { return solved_; }  // the frames as solved, at the spec's fps
  const std::vector<ContactReport>& reports() const { return reports_; }

 private:
  const Tokenizer& tok_;
  const FeetOnFloorSetup& setup_;
  double height_floor_;  // what the height channel is above: the start's floor, or 0
  ContactState state_;
  double heading_;  // the last solved frame's heading and root position
  Vec3 position_;
  Clip solved_;
  std::vector<ContactReport> reports_;
  std::vector<double> row_;
};

}  // namespace dancelm
