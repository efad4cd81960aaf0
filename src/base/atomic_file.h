// Output files appear whole or not at all: write to a temporary file beside
// the target, then rename over it.  A failed command leaves no partial output.
#pragma once

#include <filesystem>
#include <string_view>

namespace posemap {

// Writes `content` to `path` atomically; throws posemap::Error naming the
// path on failure.
void write_file_atomic(const std::filesystem::path& path, std::string_view content);

// Reads a whole file; throws posemap::Error naming the path on failure.
std::string read_file(const std::filesystem::path& path);

}  // namespace posemap
