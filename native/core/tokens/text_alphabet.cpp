#include "tokens/text_alphabet.h"

#include <vector>

#include "tokens/tokenizer_spec.h"

namespace dancelm {

namespace {
const std::vector<char32_t>& alphabet() {
  static const std::vector<char32_t> letters = [] {
    std::vector<char32_t> out;
    auto add = [&](char32_t first, char32_t last) {
      for (char32_t c = first; c <= last && out.size() < kMaxBins; ++c)
        if (c != 0xD7 && c != 0xF7 && c != 0x3A2) out.push_back(c);  // ×, ÷, unassigned
    };
    add('0', '9');
    add('A', 'Z');
    add('a', 'z');
    add(0xC0, 0x24F);   // Latin-1 letters, Latin Extended-A and -B
    add(0x391, 0x3A9);  // Greek capitals
    add(0x3B1, 0x3C9);  // Greek small letters
    add(0x410, 0x44F);  // Cyrillic
    return out;
  }();
  return letters;
}
}  // namespace

char32_t alphabet_code_point(int bin) { return alphabet().at(bin); }

int alphabet_bin(char32_t code_point) {
  // Monotone list: binary search.
  const auto& a = alphabet();
  size_t lo = 0, hi = a.size();
  while (lo < hi) {
    const size_t mid = (lo + hi) / 2;
    if (a[mid] < code_point)
      lo = mid + 1;
    else
      hi = mid;
  }
  return (lo < a.size() && a[lo] == code_point) ? static_cast<int>(lo) : -1;
}

std::string utf8_encode(char32_t c) {
  std::string out;
  if (c < 0x80) {
    out += static_cast<char>(c);
  } else if (c < 0x800) {
    out += static_cast<char>(0xC0 | (c >> 6));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else if (c < 0x10000) {
    out += static_cast<char>(0xE0 | (c >> 12));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (c >> 18));
    out += static_cast<char>(0x80 | ((c >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  }
  return out;
}

bool utf8_decode(const std::string& text, size_t* pos, char32_t* code_point) {
  const auto byte = [&](size_t i) { return static_cast<unsigned char>(text[i]); };
  const unsigned char b0 = byte(*pos);
  int extra;
  char32_t c;
  if (b0 < 0x80) {
    extra = 0;
    c = b0;
  } else if ((b0 & 0xE0) == 0xC0) {
    extra = 1;
    c = b0 & 0x1F;
  } else if ((b0 & 0xF0) == 0xE0) {
    extra = 2;
    c = b0 & 0x0F;
  } else if ((b0 & 0xF8) == 0xF0) {
    extra = 3;
    c = b0 & 0x07;
  } else
    return false;
  if (*pos + extra >= text.size()) return false;  // the character is cut off
  for (int k = 1; k <= extra; ++k) {
    if ((byte(*pos + k) & 0xC0) != 0x80) return false;
    c = (c << 6) | (byte(*pos + k) & 0x3F);
  }
  *pos += extra + 1;
  *code_point = c;
  return true;
}

std::string alphabet_char(int bin) { return utf8_encode(alphabet_code_point(bin)); }

}  // namespace dancelm
