// Text that is safe to print on a terminal: a request path
// or a clip name with ESC/BEL bytes once retitled and cleared the terminal
// of whoever ran `posemap serve`, and an encoded newline forged log lines.
#pragma once

#include <string>
#include <string_view>

namespace posemap {

// `s` with every byte or character that a terminal would act on written as
// visible escapes: C0 controls (including ESC, BEL, CR, LF, TAB), DEL and
// bytes that are not valid UTF-8 as \xHH; C1 controls (U+0080..U+009F),
// the line/paragraph separators and the bidirectional overrides as \u{HHHH}.
// Printable text, including valid non-ASCII UTF-8 and backslashes, is kept
// as it is.
std::string printable(std::string_view s);

// Several lines of text (a command's summary): each line as printable()
// writes it, the line breaks kept.
std::string printable_text(std::string_view s);

}  // namespace posemap
