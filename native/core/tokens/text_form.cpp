// The text form of a token sequence (docs/FORMAT.md 4): one alphabet character per bin,
// a space per separator, <bos> and <group:value> words for the prefix.
#include "tokens/text_form.h"

#include <cstdio>

#include "base/error.h"
#include "tokens/text_alphabet.h"

namespace dancelm {

std::string tokens_to_text(const Tokenizer& tok, const std::vector<int>& ids) {
  std::string text;
  text.reserve(ids.size() * 2);
  for (int id : ids) {
    if (tok.is_bin(id))
      text += alphabet_char(id);
    else if (id == tok.sep_id())
      text += ' ';
    else
      text += tok.token_name(id) + ' ';  // <bos> and <group:value> (throws if out of range)
  }
  return text;
}

std::vector<int> tokens_from_text(const Tokenizer& tok, const std::string& text) {
  std::vector<int> ids;
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t at = pos;
    if (text[pos] == ' ') {
      ids.push_back(tok.sep_id());
      ++pos;
    } else if (text[pos] == '<') {
      const size_t close = text.find('>', pos);
      if (close == std::string::npos)
        throw Error("text: '<' at byte " + std::to_string(at) + " is never closed by '>'");
      const std::string word = text.substr(pos + 1, close - pos - 1);
      if (word == "bos") {
        ids.push_back(tok.bos_id());
      } else {
        const size_t colon = word.find(':');
        if (colon == std::string::npos)
          throw Error("text: '<" + word + ">' at byte " + std::to_string(at) +
                      " is neither <bos> nor <group:value>");
        try {
          ids.push_back(tok.condition_id(word.substr(0, colon), word.substr(colon + 1)));
        } catch (const Error& e) {  // say where, as every other text error does
          throw Error("text: '<" + word + ">' at byte " + std::to_string(at) + ": " + e.what());
        }
      }
      pos = close + 1;
      if (pos < text.size()) {
        if (text[pos] != ' ')
          throw Error("text: expected a space after '<" + word + ">' at byte " +
                      std::to_string(pos));
        ++pos;
      }
    } else {
      char32_t cp;
      if (!utf8_decode(text, &pos, &cp))
        throw Error("text: invalid UTF-8 at byte " + std::to_string(at));
      const int bin = alphabet_bin(cp);
      if (bin < 0 || bin >= tok.bins())
        throw Error("text: character U+" +
                    [&] {
                      char buf[16];
                      std::snprintf(buf, sizeof buf, "%04X", static_cast<unsigned>(cp));
                      return std::string(buf);
                    }() +
                    " at byte " + std::to_string(at) + " is not one of the " +
                    std::to_string(tok.bins()) + " bin characters");
      ids.push_back(bin);
    }
  }
  return ids;
}

}  // namespace dancelm
