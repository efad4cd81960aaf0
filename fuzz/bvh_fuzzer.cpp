// libFuzzer entry point for the BVH reader: any input either reads or throws
// posemap::Error; a clip that reads must write, read back to the same shape,
// and run through forward kinematics.  Anything else (a crash, a sanitizer
// report, another exception type, a mismatch) is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "base/error.h"
#include "motion/bvh.h"
#include "motion/fk.h"

using namespace posemap::motion;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  Clip clip;
  BvhReport report;
  try {
    clip = parse_bvh(text, "fuzz.bvh", {}, &report);
  } catch (const posemap::Error&) {
    return 0;
  }
  (void)first_frame_is_tpose(clip);
  // Keep each input cheap: FK over at most a few thousand joint-frames.
  if (static_cast<double>(clip.frame_count()) * static_cast<double>(clip.skeleton.joints.size()) < 5000) {
    (void)world_positions(clip);
    (void)skeleton_size(clip.skeleton);
  }
  Clip back;
  try {
    back = parse_bvh(format_bvh(clip), "written.bvh", BvhReadOptions{clip.skeleton.position_reading});
  } catch (const posemap::Error&) {
    std::abort();  // what we write must read
  }
  if (back.skeleton.joints.size() != clip.skeleton.joints.size() || back.frame_count() != clip.frame_count() ||
      back.skeleton.channel_count != clip.skeleton.channel_count || !(back.frames == clip.frames))
    std::abort();
  return 0;
}
