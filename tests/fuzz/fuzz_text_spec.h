// The tokenizer spec of the fuzz_text harness, shared with the GoogleTest suite that
// replays its regression inputs (tests/native/test_fuzz_regressions.cpp). Keep in step with
// TEXT_CONDITIONS in tests/fuzz/make_seeds.py.
#pragma once
#include <cstdint>

#include "tokens/tokenizer.h"

namespace dancelm::fuzz {

// The default spec with a few values per conditioning group and `bins` bins.
inline TokenizerSpec text_spec(int bins) {
  TokenizerSpec spec = TokenizerSpec::default_spec();
  spec.bins = bins;
  spec.conditions["dancer"] = {"none", "cmu5", "cmu60", "cmu61", "cmu94", "cmu131"};
  spec.conditions["genre"] = {"none", "indian", "mj_style", "modern", "salsa"};
  spec.conditions["music"] = {"none", "mBR0"};
  spec.conditions["source"] = {"none", "cmu", "aist"};
  return spec;
}

// An input's first byte b picks the bin count 2 + 2b: 2 to 512, the whole alphabet (127: the
// default 256).
inline int text_bins(uint8_t selector) { return 2 + 2 * selector; }

}  // namespace dancelm::fuzz
