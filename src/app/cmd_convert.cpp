// posemap convert IN.bvh -o OUT.bvh [--frames A:B] [--every K]: trim and subsample.
#include <fmt/format.h>

#include <charconv>
#include <cstdio>
#include <string>

#include "app/cli_options.h"
#include "app/commands.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "motion/bvh.h"
#include "motion/dataset.h"

namespace posemap::app {
namespace {

struct ConvertArgs {
  std::string input;
  std::string output;
  std::string frames;
  int every = 1;
};

void run_convert(const ConvertArgs& args) {
  motion::Clip clip = motion::read_bvh(args.input);
  if (args.every < 1) fail("--every {}: expected a whole number of at least 1", args.every);
  int first = 0, last = clip.frame_count();
  if (!args.frames.empty())
    std::tie(first, last) = motion::resolve_frame_range(motion::parse_frame_range(args.frames), clip.frame_count(),
                                                        "--frames " + args.frames);
  motion::Clip out = clip;
  int n = (last - first + args.every - 1) / args.every;
  out.frames.resize(n, clip.frames.cols());
  for (int i = 0; i < n; ++i) out.frames.row(i) = clip.frames.row(first + i * args.every);
  out.frame_time = clip.frame_time * args.every;
  motion::write_bvh(args.output, out);
  // With -o - the clip is on standard output; the summary goes to stderr.
  print_text(is_stdout_path(args.output) ? stderr : stdout, fmt::format("wrote {}: {} frames (from {} of {}: {}..{} every {}), frame time {:.10g} s\n",
                                args.output, n, args.input, clip.frame_count(), first, last - 1, args.every,
                                out.frame_time));
}

}  // namespace

void add_convert_command(CLI::App& app) {
  auto args = std::make_shared<ConvertArgs>();
  auto* cmd = app.add_subcommand("convert", "Trim and subsample a BVH clip (keeps names, offsets, channels, orders)");
  cmd->add_option("input", args->input, "BVH file to read")->required();
  cmd->add_option("-o,--output", args->output, "BVH file to write (- for standard output)")->required();
  cmd->add_option("--frames", args->frames, "Frame range A:B, 0-based, B excluded, negative from the end (e.g. 1: drops frame 0)");
  cmd->add_option("--every", args->every, "Keep every K-th frame (frame time is multiplied by K)");
  cmd->callback([args] { run_convert(*args); });
}

}  // namespace posemap::app
