#include "base/terminal.h"

#include <gtest/gtest.h>

namespace posemap {
namespace {

TEST(Printable, KeepsPrintableText) {
  EXPECT_EQ(printable("walk_01.bvh"), "walk_01.bvh");
  EXPECT_EQ(printable("caf\xC3\xA9 \\ path/x"), "caf\xC3\xA9 \\ path/x");
  EXPECT_EQ(printable(""), "");
}

TEST(Printable, EscapesC0AndDel) {
  // The terminal title sequence of issue 25 item 8, and a forged log line.
  EXPECT_EQ(printable("\x1b]0;pwned\x07"), "\\x1B]0;pwned\\x07");
  EXPECT_EQ(printable("a\r\nGET /x -> 200"), "a\\x0D\\x0AGET /x -> 200");
  EXPECT_EQ(printable(std::string_view("a\0b\tc\x7f", 6)), "a\\x00b\\x09c\\x7F");
}

TEST(Printable, EscapesC1BidiAndInvalidBytes) {
  EXPECT_EQ(printable("\xC2\x9B" "2J"), "\\u{009B}2J");             // C1 CSI
  EXPECT_EQ(printable("a\xE2\x80\xAE" "b"), "a\\u{202E}b");          // right-to-left override
  EXPECT_EQ(printable("caf\xE9"), "caf\\xE9");                        // Latin-1
  EXPECT_EQ(printable("\xE2\x82"), "\\xE2\\x82");                     // a cut sequence
  EXPECT_EQ(printable("\xC0\xAF"), "\\xC0\\xAF");                     // overlong '/'
}

TEST(Terminal, PrintableTextKeepsLineBreaksAndEscapesTheRest) {
  EXPECT_EQ(printable_text("wrote a.bvh: 3 frames\nwrote b.png\n"), "wrote a.bvh: 3 frames\nwrote b.png\n");
  EXPECT_EQ(printable_text("wrote \x1b]0;owned\x07.bvh\n\rx\n"), "wrote \\x1B]0;owned\\x07.bvh\n\\x0Dx\n");
  EXPECT_EQ(printable_text("\n\n"), "\n\n");
  EXPECT_EQ(printable_text(""), "");
}

}  // namespace
}  // namespace posemap
