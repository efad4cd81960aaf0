// BVH reading and writing.  The reader takes every rig in ../shared/mocap
// (see its README for the edge cases) and reports malformed input as a
// posemap::Error naming the file, the line and what was expected.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "motion/skeleton.h"

namespace posemap::motion {

struct BvhReadOptions {
  // Unset: detect (position channels that repeat the OFFSET in every frame
  // mean Replace; otherwise Add).  Set: force that reading.
  std::optional<PositionReading> position_reading;
};

// What the reader noticed, for `posemap inspect`.
struct BvhReport {
  bool position_reading_detected = true;  // false when forced by the options
  std::string position_reading_reason;    // why that reading was chosen
  std::vector<std::string> warnings;      // T-pose first frame, odd frame time, ...
};

// `name` is used in messages ("walk.bvh:12: expected ...").
Clip parse_bvh(std::string_view text, const std::string& name, const BvhReadOptions& options = {},
               BvhReport* report = nullptr);
Clip read_bvh(const std::filesystem::path& path, const BvhReadOptions& options = {},
              BvhReport* report = nullptr);

// Writes joint names, offsets, channel lists and orders and the frame time;
// every value as the shortest text that reads back to the same double (so a
// read file is written back with the digits it had); frame time with 10
// significant digits.
std::string format_bvh(const Clip& clip);
void write_bvh(const std::filesystem::path& path, const Clip& clip);  // atomic

// True when frame 0 looks like a reference T-pose rather than motion (the CMU
// MotionBuilder-friendly release: all rotations about zero except clavicles
// and thumbs, and unlike frame 1).
bool first_frame_is_tpose(const Clip& clip);

// "add" / "replace" (the CLI's --position-channels values).
std::string_view position_reading_name(PositionReading reading);
std::optional<PositionReading> position_reading_from_name(std::string_view name);

}  // namespace posemap::motion
