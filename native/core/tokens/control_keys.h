// Controlled joints come back exactly as the animator keyed them: the model is conditioned on
// their tokens (quantized, clamped to the model's ranges), but the Clip returned for them
// carries the control clip's own values.
#pragma once
#include <string>
#include <vector>

#include "motion/clip.h"
#include "tokens/tokenizer.h"

namespace dancelm {

// Replaces, in `generated` (frames decoded from tokens, integrated from `start`), the
// controlled channels by the control clip's exact channel values (control frame
// control_offset + g for generated frame g; both at the tokenizer's fps), rebuilds the Clip,
// then gives every controlled joint other than the pelvis, and every dropped joint folded
// into it, the control clip's own local rotation (the animator's bones, not their folded
// product). "root" names the root channels; a controlled root is integrated from the
// control clip's own state at the frame before the range.
Clip apply_control_keys(const Tokenizer& tokenizer, const Clip& generated, const Clip& control,
                        int control_offset, const std::vector<std::string>& joints,
                        const RootState& start);

// The second half of apply_control_keys: every controlled joint other than the pelvis, and
// every dropped joint folded into it, gets the control clip's own local rotation (world
// orientations are unchanged: the folded product is the same). For frames already carrying
// the controlled channels' exact values (the sampler's contact step builds them so).
void apply_control_bones(const Tokenizer& tokenizer, Clip& generated, const Clip& control,
                         int control_offset, const std::vector<std::string>& joints);

}  // namespace dancelm
