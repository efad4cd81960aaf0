// posemap parts MODEL|CLIP.bvh [--parts FILE.json] [--json]: the body-part
// assignment (method.md §4 step 5) of a model's or a clip's skeleton.
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "app/cli_options.h"
#include "app/commands.h"
#include "base/error.h"
#include "model/pose_model.h"
#include "maps/parts.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/encoding.h"

namespace posemap::app {
namespace {

struct PartsArgs {
  std::string input;
  std::string parts;
  bool json = false;
};

void run_parts(const PartsArgs& a) {
  std::filesystem::path in(a.input);
  std::string ext = in.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  motion::Skeleton skeleton;
  maps::Parts parts;
  if (ext == ".bvh") {
    // The clip's frames and its motion root (as the encoding finds it) are
    // the evidence for the excluded joints.
    motion::Clip clip = motion::read_bvh(in);
    skeleton = clip.skeleton;
    motion::DatasetOptions o;
    o.drop_tpose = false;
    motion::Dataset data = motion::build_dataset({clip}, o);
    motion::Encoding enc = motion::Encoding::fit(motion::EncodingKind::Continuous, data);
    maps::PartsEvidence ev{enc.motion_root(), &clip.frames};
    parts = a.parts.empty() ? maps::assign_parts(skeleton, ev) : maps::load_parts(skeleton, a.parts, ev);
  } else {
    model::PoseModel model = model::PoseModel::load(in);
    model.require_motion("a body-part assignment");
    skeleton = model.skeleton();
    parts = maps::model_parts(model, a.parts);
  }
  if (a.json) {
    std::printf("%s\n", maps::parts_to_json(parts, skeleton).dump(2).c_str());
    return;
  }
  std::string out = fmt::format("{}: {} joints ({} End Sites), parts from {}\n", a.input, skeleton.joints.size(),
                                std::count_if(skeleton.joints.begin(), skeleton.joints.end(),
                                              [](const motion::Joint& j) { return j.end_site; }),
                                parts.source);
  for (int p = 0; p < maps::kPartCount; ++p) {
    std::string names;
    int n = 0;
    for (int j : parts.joints[static_cast<size_t>(p)]) {
      if (skeleton.joints[static_cast<size_t>(j)].end_site) continue;
      names += (names.empty() ? "" : ", ") + skeleton.joints[static_cast<size_t>(j)].name;
      ++n;
    }
    out += fmt::format("  {:<10} {:>2} joints: {}\n", maps::part_title(p), n, names.empty() ? "(none)" : names);
  }
  std::string excluded;
  int n_excluded = 0;
  for (size_t k = 0; k < parts.excluded.size(); ++k) {
    const motion::Joint& joint = skeleton.joints[static_cast<size_t>(parts.excluded[k])];
    if (joint.end_site) continue;
    excluded += fmt::format("{}{} ({})", excluded.empty() ? "" : ", ", joint.name, parts.exclusion_reasons[k]);
    ++n_excluded;
  }
  out += fmt::format("  {:<10} {:>2} joints: {}\n", "Excluded", n_excluded, excluded.empty() ? "(none)" : excluded);
  for (const auto& w : parts.warnings) out += fmt::format("warning: {}\n", w);
  print_text(stdout, out);
}

}  // namespace

void add_parts_command(CLI::App& app) {
  auto args = std::make_shared<PartsArgs>();
  auto* cmd = app.add_subcommand("parts", "Print the body-part assignment (right leg, left leg, right arm, left arm, body)");
  cmd->add_option("input", args->input, "A model file or a BVH clip")->required();
  cmd->add_option("--parts", args->parts, "Override: JSON {\"right_leg\": [joint names], ..., \"excluded\": [joint names]}");
  cmd->add_flag("--json", args->json, "Print JSON (the format --parts reads)");
  cmd->callback([args] { run_parts(*args); });
}

}  // namespace posemap::app
