// libFuzzer harness: the tokenizer's text-form decoder (docs/FORMAT.md section 4) and the
// token-sequence decoder behind it.
//
// Input: one byte b choosing the bin count (2 + 2b, so the alphabet's last character, bin
// 511, is met; 127 gives the default 256), then the text. Seeds: real CMU takes tokenized with
// the spec of fuzz_text_spec.h (tests/fuzz/make_seeds.py writes them with its conditions);
// dictionary tests/fuzz/fuzz_text.dict.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fuzz_support.h"
#include "fuzz_text_spec.h"
#include "tokens/tokenizer.h"

using namespace dancelm;

namespace {

const Tokenizer& tokenizer_for(uint8_t selector) {
  static std::vector<std::unique_ptr<Tokenizer>> cache(256);
  auto& slot = cache[selector];
  if (!slot) slot = std::make_unique<Tokenizer>(fuzz::text_spec(fuzz::text_bins(selector)));
  return *slot;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const Tokenizer& tokenizer = tokenizer_for(data[0]);
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  std::vector<int> ids;
  try {
    ids = tokenizer.from_text(text);
  } catch (const Error& e) {
    fuzz::expect_message_starts_with(e, "text: ");
    return 0;
  }
  // Text <-> ids is exact: the ids of any accepted text survive a trip through text.
  if (tokenizer.from_text(tokenizer.to_text(ids)) != ids)
    fuzz::finding("ids -> text -> ids changed the ids");
  try {
    tokenizer.decode_conditions(ids);
    tokenizer.decode(ids);
  } catch (const Error& e) {
    fuzz::expect_message_starts_with(e, "token");
  }
  return 0;
}
