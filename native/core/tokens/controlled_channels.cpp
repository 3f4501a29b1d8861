#include "tokens/controlled_channels.h"

#include "base/error.h"

namespace dancelm {

std::vector<int> controlled_channels(const Tokenizer& tok, const std::string& joint) {
  if (joint == "root") {
    if (!tok.spec().root_channels)
      throw Error("cannot control 'root': this model's tokenizer has no root channels");
    std::vector<int> root(kRootChannels);
    // The first channels of a frame after the contact channels.
    for (int c = 0; c < kRootChannels; ++c) root[c] = tok.spec().root_channel_offset() + c;
    return root;
  }
  return tok.joint_channels(joint);
}

}  // namespace dancelm
