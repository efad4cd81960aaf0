// posemap demo [-o DIR]: for now, reads the built-in samples and prints a
// summary (a later step turns it into the whole pipeline).
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>

#include "app/commands.h"
#include "base/error.h"
#include "motion/samples.h"

namespace posemap::app {
namespace {

// The committed samples: the source tree's samples/ (a build from a clone),
// else samples/ next to the binary (an installed copy); empty if neither.
std::filesystem::path find_samples_dir() {
  std::vector<std::filesystem::path> places;
#ifdef POSEMAP_SOURCE_DIR
  places.emplace_back(std::filesystem::path(POSEMAP_SOURCE_DIR) / "samples");
#endif
  std::error_code ec;
  auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) places.push_back(exe.parent_path() / "samples");
  for (const auto& p : places)
    if (std::filesystem::is_regular_file(p / motion::sample_file_names().front())) return p;
  return {};
}

}  // namespace

void add_demo_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("demo", "Run on the built-in sample motions (for now: read them and print a summary)");
  auto out = std::make_shared<std::string>("demo-out");
  cmd->add_option("-o,--output", *out, "Output folder (not written yet)")->capture_default_str();
  cmd->callback([out] {
    std::filesystem::path dir = find_samples_dir();
    int generated = 0;
    auto clips = motion::load_samples(dir, &generated);
    if (generated == 0)
      std::printf("%s", fmt::format("samples: {}\n", dir.string()).c_str());
    else
      std::printf("%s", fmt::format("samples: {} of {} generated in memory (no samples/ folder found)\n", generated,
                                    clips.size())
                            .c_str());
    int frames = 0;
    double seconds = 0;
    for (const auto& c : clips) {
      double d = c.frame_count() * c.frame_time;
      frames += c.frame_count();
      seconds += d;
      std::printf("%s", fmt::format("  {:<14} {:4d} frames  {:5.2f} s  {:.4g} s/frame\n", c.name, c.frame_count(), d,
                                    c.frame_time)
                            .c_str());
    }
    const auto& sk = clips.front().skeleton;
    int joints = 0, ends = 0;
    for (const auto& j : sk.joints) (j.end_site ? ends : joints)++;
    std::printf("%s", fmt::format("{} clips, {} frames, {:.2f} s; {} joints (+{} End Sites), {} channels\n",
                                  clips.size(), frames, seconds, joints, ends, sk.channel_count)
                          .c_str());
  });
}

}  // namespace posemap::app
