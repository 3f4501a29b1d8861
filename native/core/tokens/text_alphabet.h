// The text form's alphabet: bin b is the b-th character of a fixed list of alphanumeric
// Unicode characters (str.isalnum() is true for each, and each is NFC-stable), so a
// corpus can be fed to any text model as words of letters.
#pragma once
#include <string>

namespace dancelm {

// Unicode code point of bin `bin` (0 <= bin < kMaxBins); the ranges are listed in
// docs/FORMAT.md.
char32_t alphabet_code_point(int bin);
// Bin of a code point, or -1 when it is not in the alphabet.
int alphabet_bin(char32_t code_point);
std::string utf8_encode(char32_t code_point);
// UTF-8 character of bin b in the text alphabet.
std::string alphabet_char(int bin);
// Decodes one UTF-8 character at text[*pos] and advances *pos; returns false on bad UTF-8.
bool utf8_decode(const std::string& text, size_t* pos, char32_t* code_point);

}  // namespace dancelm
