// posemap export IN.bvh -o OUT.glb: a clip as binary glTF 2.0 (gltf_export.h),
// for Blender, three.js or any viewer.
#include <fmt/format.h>

#include <memory>
#include <string>

#include "app/cli_options.h"
#include "app/commands.h"
#include "app/gltf_export.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "motion/bvh.h"

namespace posemap::app {

namespace {

struct ExportArgs {
  std::string input;
  std::string output;
};

void run_export(const ExportArgs& a) {
  if (!is_stdout_path(a.output) && !is_glb_path(a.output))
    fail("-o {}: export writes binary glTF; name the file .glb", a.output);
  check_output_path(a.output);
  const motion::Clip clip = motion::read_bvh(a.input);
  write_file_atomic(a.output, clip_to_glb(clip));
  print_text(is_stdout_path(a.output) ? stderr : stdout,
             fmt::format("wrote {}: {} joints (End Sites included), {} frames at {:.4g} s, as a skin with bone shapes "
                         "and one animation\n",
                         a.output, clip.skeleton.joints.size(), clip.frame_count(), clip.frame_time));
}

}  // namespace

void add_export_command(CLI::App& app) {
  auto args = std::make_shared<ExportArgs>();
  auto* cmd = app.add_subcommand(
      "export", "Write a BVH clip as binary glTF 2.0 (.glb): the skeleton as a skin, its animation, and bone shapes "
                "so it shows in any viewer (Blender, three.js); positions in the file's units");
  cmd->add_option("input", args->input, "BVH clip (posemap synth's output, or any)")->required();
  cmd->add_option("-o,--output", args->output, "glTF file to write (.glb; - for standard output)")->required();
  cmd->callback([args] { run_export(*args); });
}

}  // namespace posemap::app
