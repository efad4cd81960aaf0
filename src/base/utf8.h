// UTF-8 checks for names that end up in JSON: nlohmann::json
// throws on a string that is not UTF-8 when it writes one, so a Latin-1 joint
// name or file name once lost a whole training run at the final save.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace posemap {

// The byte offset of the first byte that does not start a valid UTF-8
// sequence (overlong forms, surrogates and code points above U+10FFFF are
// invalid), or std::string_view::npos when `s` is all valid UTF-8.
std::size_t utf8_invalid_at(std::string_view s);

inline bool is_utf8(std::string_view s) { return utf8_invalid_at(s) == std::string_view::npos; }

// `s` with every byte that is not part of a valid UTF-8 sequence written as
// the four characters \xHH (hex, upper case); valid text is unchanged.
// For names taken from file paths: "caf\xE9" for a Latin-1 "café.bvh".
std::string escape_non_utf8(std::string_view s);

}  // namespace posemap
