// posemap samples [-o DIR]: (re)generate the built-in sample motions as BVH.
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "app/cli_options.h"
#include "app/commands.h"
#include "base/error.h"
#include "motion/bvh.h"
#include "motion/samples.h"

namespace posemap::app {

void add_samples_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "samples", "Write the built-in procedural sample motions (walk, jump down, ladder climb) as BVH files");
  auto dir = std::make_shared<std::string>("samples");
  cmd->add_option("-o,--output", *dir, "Folder to write walk.bvh, jump_down.bvh, climb_ladder.bvh into")
      ->capture_default_str();
  cmd->callback([dir] {
    std::filesystem::path out(*dir);
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) fail("cannot create folder '{}': {}", out.string(), ec.message());
    auto clips = motion::sample_clips();
    auto names = motion::sample_file_names();
    for (size_t i = 0; i < clips.size(); ++i) {
      std::filesystem::path p = out / names[i];
      motion::write_bvh(p, clips[i]);
      size_t joints = 0;
      for (const auto& j : clips[i].skeleton.joints) joints += j.end_site ? 0 : 1;
      print_text(stdout, fmt::format("wrote {}: {} frames, {:.2f} s, {} joints, {} channels\n", p.string(),
                                    clips[i].frame_count(), clips[i].frame_count() * clips[i].frame_time, joints,
                                    clips[i].skeleton.channel_count));
    }
  });
}

}  // namespace posemap::app
