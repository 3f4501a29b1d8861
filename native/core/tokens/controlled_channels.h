// The channels a controlled joint owns: what generation forces from the animator's keys,
// what control_keys.h restores exactly, and what scoring reports per controlled joint.
#pragma once
#include <string>
#include <vector>

#include "tokens/tokenizer.h"

namespace dancelm {

// Channel indices of a controllable joint ("root" or a kept SMPL joint). Throws
// dancelm::Error for "root" when the tokenizer has no root channels, and naming the joint
// when it is not one of the tokenizer's.
std::vector<int> controlled_channels(const Tokenizer& tokenizer, const std::string& joint);

}  // namespace dancelm
