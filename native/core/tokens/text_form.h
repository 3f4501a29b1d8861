// The text form of a token sequence (docs/FORMAT.md 4), so a corpus can be fed to any text
// model: each bin is one character of the text alphabet (text_alphabet.h), each separator
// a space, and BOS and the conditioning tokens are the words <bos> and <group:value>.
#pragma once
#include <string>
#include <vector>

#include "tokens/tokenizer.h"

namespace dancelm {

// Token ids as text; throws dancelm::Error for an id outside the vocabulary.
std::string tokens_to_text(const Tokenizer& tokenizer, const std::vector<int>& ids);
// Text back to token ids; throws dancelm::Error naming the byte offset of anything that
// is not a bin character, a space, <bos> or a known <group:value>.
std::vector<int> tokens_from_text(const Tokenizer& tokenizer, const std::string& text);

}  // namespace dancelm
