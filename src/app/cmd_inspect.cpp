// posemap inspect IN.bvh: what the reader made of a file.
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "app/cli_options.h"
#include "app/commands.h"
#include "base/error.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/fk.h"

namespace posemap::app {
namespace {

struct InspectArgs {
  std::string input;
  std::string position_channels;
  std::string skeleton;   // a reference BVH: say how the clip would be retargeted to it
  std::string joint_map;
};

std::string rotation_order(const motion::Joint& j) {
  std::string order;
  for (motion::Channel c : j.channels)
    if (motion::is_rotation(c)) order += static_cast<char>('X' + motion::channel_axis(c));
  return order;
}

void run_inspect(const InspectArgs& args) {
  motion::BvhReadOptions options;
  if (!args.position_channels.empty()) options.position_reading = motion::position_reading_from_name(args.position_channels);
  motion::BvhReport report;
  motion::Clip clip = motion::read_bvh(args.input, options, &report);
  const motion::Skeleton& sk = clip.skeleton;

  int joints = 0, ends = 0;
  for (const motion::Joint& j : sk.joints) (j.end_site ? ends : joints)++;
  std::string out;
  auto line = [&out](const std::string& s) {
    out += s;
    out += '\n';
  };
  line(fmt::format("file:        {}", args.input));
  line(fmt::format("frames:      {}", clip.frame_count()));
  line(fmt::format("frame time:  {} s ({:.4g} frames/s)", clip.frame_time, 1.0 / clip.frame_time));
  line(fmt::format("duration:    {:.4g} s", clip.frame_count() * clip.frame_time));
  line(fmt::format("skeleton:    {} joints, {} End Sites, {} channels per frame", joints, ends, sk.channel_count));
  line(fmt::format("position channels: {} ({}: {})", motion::position_reading_name(sk.position_reading),
                   report.position_reading_detected ? "detected" : "forced", report.position_reading_reason));

  // Rest pose (OFFSETs only) for the height; Y is up in every rig we know.
  motion::WorldPose rest;
  {
    motion::Skeleton r = sk;
    r.position_reading = motion::PositionReading::Add;
    std::vector<double> zeros(static_cast<size_t>(std::max(sk.channel_count, 1)), 0.0);
    motion::forward_kinematics(r, zeros.data(), rest);
  }
  auto y_extent = [](const std::vector<Eigen::Vector3d>& points) {
    double lo = 0, hi = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      lo = i ? std::min(lo, points[i].y()) : points[i].y();
      hi = i ? std::max(hi, points[i].y()) : points[i].y();
    }
    return hi - lo;
  };
  // Rigs whose bones point along local X (Bandai) lie flat at rest, so the
  // height that means something is the posed one: the median over frames.
  std::vector<double> extents;
  motion::WorldPose pose;
  for (int f = 0; f < clip.frame_count(); ++f) {
    motion::forward_kinematics(sk, clip.frames.row(f).data(), pose);
    extents.push_back(y_extent(pose.position));
  }
  std::string height = "no frames";
  if (!extents.empty()) {
    std::nth_element(extents.begin(), extents.begin() + static_cast<long>(extents.size() / 2), extents.end());
    height = fmt::format("{:.6g}", extents[extents.size() / 2]);
  }
  line(fmt::format("height:      {} (median over frames of the joints' extent along Y, file units); "
                   "rest pose {:.6g}; size {:.6g} (largest joint distance at rest)",
                   height, y_extent(rest.position), motion::skeleton_size(sk)));

  line("tree (bone length = distance to the parent in frame 0, or the OFFSET without frames):");
  std::vector<int> depth(sk.joints.size(), 0);
  std::vector<double> zeros(static_cast<size_t>(std::max(sk.channel_count, 1)), 0.0);
  const double* frame0 = clip.frame_count() > 0 ? clip.frames.row(0).data() : zeros.data();
  for (size_t i = 0; i < sk.joints.size(); ++i) {
    const motion::Joint& j = sk.joints[i];
    if (j.parent >= 0) depth[i] = depth[static_cast<size_t>(j.parent)] + 1;
    std::string text = std::string(2 + 2 * static_cast<size_t>(depth[i]), ' ') + j.name;
    if (j.end_site) {
      text += " (End Site)";
    } else {
      text += " [";
      for (size_t c = 0; c < j.channels.size(); ++c) {
        if (c) text += ' ';
        text += motion::channel_name(j.channels[c]);
      }
      text += ']';
      std::string order = rotation_order(j);
      if (!order.empty()) text += " order " + order;
    }
    if (j.parent >= 0) {
      double len = motion::local_translation(sk, static_cast<int>(i), frame0).norm();
      text += len == 0.0 ? " bone 0 (zero length)" : fmt::format(" bone {:.6g}", len);
    }
    line(text);
  }
  if (!args.skeleton.empty()) {
    // What train would do with this clip beside the reference (refused: the error).
    motion::DatasetOptions o;
    o.reference = motion::read_bvh(args.skeleton).skeleton;
    o.reference_name = args.skeleton;
    o.drop_tpose = false;
    if (!args.joint_map.empty()) o.joint_map = motion::load_joint_map(args.joint_map);
    motion::Dataset d = motion::build_dataset({clip}, o);
    line(d.notes.empty() ? fmt::format("retarget:    none needed (the skeleton of {})", args.skeleton)
                         : "retarget:    " + d.notes.front());
  }
  if (report.warnings.empty()) {
    line("warnings:    none");
  } else {
    line("warnings:");
    for (const std::string& w : report.warnings) line("  - " + w);
  }
  print_text(stdout, out);
}

}  // namespace

void add_inspect_command(CLI::App& app) {
  auto args = std::make_shared<InspectArgs>();
  auto* cmd = app.add_subcommand("inspect", "Show a BVH file's skeleton, channels, frames and warnings");
  cmd->add_option("input", args->input, "BVH file")->required();
  cmd->add_option("--position-channels", args->position_channels,
                  "Force how position channels combine with OFFSET: add (three.js) or replace (Blender); "
                  "default: detect")
      ->check(CLI::IsMember({"add", "replace"}));
  cmd->add_option("--skeleton", args->skeleton,
                  "A reference BVH: say how this clip would be retargeted to its skeleton (or why it cannot be)");
  cmd->add_option("--joint-map", args->joint_map, "JSON {\"clip joint name\": \"reference joint name\"} for --skeleton");
  cmd->callback([args] { run_inspect(*args); });
}

}  // namespace posemap::app
