// posemap fk IN.bvh -o OUT.json: world positions of every joint and End Site.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iterator>
#include <string>

#include "app/cli_options.h"
#include "app/commands.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "motion/bvh.h"
#include "motion/fk.h"

namespace posemap::app {
namespace {

struct FkArgs {
  std::string input;
  std::string output;
  std::string position_channels;
};

void run_fk(const FkArgs& args) {
  motion::BvhReadOptions options;
  if (!args.position_channels.empty()) options.position_reading = motion::position_reading_from_name(args.position_channels);
  motion::Clip clip = motion::read_bvh(args.input, options);
  const motion::Skeleton& sk = clip.skeleton;
  // Written by hand rather than through a json tree: a long clip has millions
  // of numbers.  Doubles as the shortest text that reads back exactly.
  std::string out = "{\"joints\": [";
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    if (j) out += ", ";
    out += nlohmann::json(sk.joints[j].name).dump();
  }
  out += "], \"frames\": [";
  motion::WorldPose pose;
  auto it = std::back_inserter(out);
  for (int f = 0; f < clip.frame_count(); ++f) {
    motion::forward_kinematics(sk, clip.frames.row(f).data(), pose);
    out += f ? ", [" : "[";
    for (size_t j = 0; j < pose.position.size(); ++j) {
      const Eigen::Vector3d& p = pose.position[j];
      fmt::format_to(it, "{}[{}, {}, {}]", j ? ", " : "", p.x(), p.y(), p.z());
    }
    out += ']';
  }
  out += "]}\n";
  write_file_atomic(args.output, out);
  print_text(is_stdout_path(args.output) ? stderr : stdout, fmt::format("wrote {}: {} joints and End Sites x {} frames (position channels: {})\n",
                                args.output, sk.joints.size(), clip.frame_count(),
                                motion::position_reading_name(sk.position_reading)));
}

}  // namespace

void add_fk_command(CLI::App& app) {
  auto args = std::make_shared<FkArgs>();
  auto* cmd = app.add_subcommand("fk", "Write world joint positions of every frame as JSON");
  cmd->add_option("input", args->input, "BVH file")->required();
  cmd->add_option("-o,--output", args->output, "JSON file to write (- for standard output): {\"joints\": [...], \"frames\": [[[x,y,z],...],...]}")
      ->required();
  cmd->add_option("--position-channels", args->position_channels,
                  "Force how position channels combine with OFFSET: add (three.js) or replace (Blender); "
                  "default: detect")
      ->check(CLI::IsMember({"add", "replace"}));
  cmd->callback([args] { run_fk(*args); });
}

}  // namespace posemap::app
