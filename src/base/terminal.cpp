#include "base/terminal.h"

#include <fmt/format.h>

#include "base/utf8.h"

namespace posemap {

namespace {

// The length a UTF-8 sequence starting with `c` claims (0: not a lead byte).
std::size_t claimed_length(unsigned char c) {
  if (c < 0x80) return 1;
  if (c >= 0xC2 && c <= 0xDF) return 2;
  if (c >= 0xE0 && c <= 0xEF) return 3;
  if (c >= 0xF0 && c <= 0xF4) return 4;
  return 0;
}

char32_t decode(std::string_view seq) {
  const auto b = [&](std::size_t k) { return static_cast<char32_t>(static_cast<unsigned char>(seq[k])); };
  switch (seq.size()) {
    case 1: return b(0);
    case 2: return ((b(0) & 0x1F) << 6) | (b(1) & 0x3F);
    case 3: return ((b(0) & 0x0F) << 12) | ((b(1) & 0x3F) << 6) | (b(2) & 0x3F);
    default: return ((b(0) & 0x07) << 18) | ((b(1) & 0x3F) << 12) | ((b(2) & 0x3F) << 6) | (b(3) & 0x3F);
  }
}

// Characters a terminal or a text viewer acts on rather than shows: C1
// controls (some terminals take U+009B as CSI), line breaks outside C0 and
// the bidirectional controls that reorder what follows them.
bool is_invisible_control(char32_t c) {
  return (c >= 0x80 && c <= 0x9F) || c == 0x2028 || c == 0x2029 || (c >= 0x202A && c <= 0x202E) ||
         (c >= 0x2066 && c <= 0x2069);
}

}  // namespace

std::string printable(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    const std::size_t n = claimed_length(c);
    const bool valid = n > 0 && i + n <= s.size() && is_utf8(s.substr(i, n));
    if (!valid) {
      out += fmt::format("\\x{:02X}", c);
      ++i;
      continue;
    }
    if (n == 1) {
      if (c < 0x20 || c == 0x7F) out += fmt::format("\\x{:02X}", c);
      else out += static_cast<char>(c);
    } else {
      const char32_t cp = decode(s.substr(i, n));
      if (is_invisible_control(cp)) out += fmt::format("\\u{{{:04X}}}", static_cast<unsigned>(cp));
      else out.append(s.substr(i, n));
    }
    i += n;
  }
  return out;
}

std::string printable_text(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t from = 0; from <= s.size();) {
    const std::size_t nl = s.find('\n', from);
    out += printable(s.substr(from, nl == std::string_view::npos ? std::string_view::npos : nl - from));
    if (nl == std::string_view::npos) break;
    out += '\n';
    from = nl + 1;
  }
  return out;
}

}  // namespace posemap
