// The UTF-8 checks that keep non-UTF-8 names out of JSON (issue 25).
#include "base/utf8.h"

#include <gtest/gtest.h>

#include <string>

namespace posemap {
namespace {

TEST(Utf8, ValidTextPasses) {
  EXPECT_TRUE(is_utf8(""));
  EXPECT_TRUE(is_utf8("Hips"));
  EXPECT_TRUE(is_utf8("caf\xC3\xA9"));             // café
  EXPECT_TRUE(is_utf8("\xE2\x82\xAC"));            // €
  EXPECT_TRUE(is_utf8("\xF0\x9F\x98\x80"));        // an emoji (4 bytes)
  EXPECT_TRUE(is_utf8(std::string("a\0b", 3)));    // NUL is UTF-8 (the BVH reader refuses it itself)
  EXPECT_EQ(escape_non_utf8("caf\xC3\xA9"), "caf\xC3\xA9");
}

TEST(Utf8, InvalidBytesAreFoundAndEscaped) {
  EXPECT_EQ(utf8_invalid_at("caf\xE9"), 3u);               // Latin-1 é
  EXPECT_EQ(utf8_invalid_at("\xC0\xAF"), 0u);               // overlong '/'
  EXPECT_EQ(utf8_invalid_at("x\xED\xA0\x80"), 1u);          // a surrogate
  EXPECT_EQ(utf8_invalid_at("\xF4\x90\x80\x80"), 0u);       // above U+10FFFF
  EXPECT_EQ(utf8_invalid_at("ab\xE2\x82"), 2u);             // cut short
  EXPECT_EQ(utf8_invalid_at("\x80"), 0u);                   // a lone continuation byte
  EXPECT_EQ(escape_non_utf8("caf\xE9"), "caf\\xE9");
  EXPECT_EQ(escape_non_utf8("\xE9t\xC3\xA9\xFF"), "\\xE9t\xC3\xA9\\xFF");
  EXPECT_TRUE(is_utf8(escape_non_utf8("\xC0\xAF\xED\xA0\x80")));
}

}  // namespace
}  // namespace posemap
