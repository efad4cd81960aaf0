// Motion quality of synthesised clips on every rig of ../shared/mocap and on
// the built-in samples (issue 10): for each rig, a continuous-encoding model
// of a few hundred frames, motions through 3-4 keys (frame and query keys)
// with every path (linear, spline, confident) and timing (data tempo, 1.5 s
// per segment slowed to the training clips' range where faster, and the same
// kept exact), each measured against the training clips at the output frame
// time (motion/metrics.h).  Prints one markdown table; not a timing benchmark.
//
//   bench_quality [--iterations N] [--rig NAME] [--out DIR] [--no-foot-lock]
//     --out DIR: also writes each motion (BVH) there
#include <fmt/format.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "base/error.h"
#include "motion/bvh.h"
#include "synth/quality.h"

namespace fs = std::filesystem;
using namespace posemap;

namespace {

struct Case {
  synth::RigSpec rig;
  std::vector<std::string> keys;
};

std::vector<Case> cases(const fs::path& m) {
  using Sel = std::optional<motion::ClipSelection>;
  std::vector<Case> c;
  c.push_back({{"samples", {}, {}, 1},
               {"frame:walk:0", "frame:jump_down:40", "query:L3,L3,L0,L0,L0", "frame:climb_ladder:-1"}});
  if (!fs::is_directory(m)) return c;
  // CMU subjects differ in bone lengths, so one subject per model.
  c.push_back({{"cmu_mb walk", {m / "cmu_mb/02_01.bvh"}, {}, 2},
               {"frame:02_01:0", "frame:02_01:60", "query:L3,L3,L0,L0,L0", "frame:02_01:-1"}});
  c.push_back({{"cmu_mb climb", {m / "cmu_mb/01_14.bvh"}, {Sel{motion::ClipSelection{0, 1600}}}, 5},
               {"frame:01_14:0", "frame:01_14:100", "query:L3,L3,L0,L0,L0", "frame:01_14:-1"}});
  c.push_back({{"cmu_max", {m / "cmu_max/131_01.bvh", m / "cmu_max/131_03.bvh"}, {}, 8},
               {"frame:131_01:10", "frame:131_03:60", "query:L3,L3,L0,L0,L0", "frame:131_01:-10"}});
  c.push_back({{"cmu_daz", {m / "cmu_daz/02_03.bvh", m / "cmu_daz/salsa_10.bvh"}, {Sel{}, Sel{motion::ClipSelection{0, 800}}}, 4},
               {"frame:02_03:0", "frame:salsa_10:100", "query:L3,L3,L0,L0,L0", "frame:02_03:-1"}});
  c.push_back({{"bandai",
                {m / "bandai/dataset-1_walk_normal_001.bvh", m / "bandai/dataset-1_kick_normal_001.bvh"},
                {},
                2},
               {"frame:dataset-1_walk_normal_001:0", "frame:dataset-1_kick_normal_001:80", "query:L3,L3,L0,L0,L0",
                "frame:dataset-1_walk_normal_001:-1"}});
  c.push_back({{"misc", {m / "misc/sprint.bvh"}, {}, 2}, {"frame:sprint:0", "frame:sprint:100", "query:L3,L3,L0,L0,L0", "frame:sprint:-1"}});
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  int iterations = 200;
  std::string only, out;
  bool foot_lock = true;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--iterations") && i + 1 < argc) iterations = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--rig") && i + 1 < argc) only = argv[++i];
    else if (!std::strcmp(argv[i], "--out") && i + 1 < argc) out = argv[++i];
    else if (!std::strcmp(argv[i], "--no-foot-lock")) foot_lock = false;
    else {
      std::fprintf(stderr, "usage: bench_quality [--iterations N] [--rig NAME] [--out DIR] [--no-foot-lock]\n");
      return 2;
    }
  }
  fs::path mocap = std::getenv("POSEMAP_MOCAP_DIR") ? fs::path(std::getenv("POSEMAP_MOCAP_DIR")) : fs::path(POSEMAP_BENCH_MOCAP_DIR);
  if (!fs::is_directory(mocap)) std::printf("(%s is absent: the samples only)\n", mocap.string().c_str());
  if (!out.empty()) fs::create_directories(out);
  std::printf("| rig | rows | path / timing | frames | fps | speed p99 cm/s (train) | speed max (train) | turn/frame max ° (train) | slide mean cm/s (train) | below floor cm | key error cm | lock at keys cm | over range | targets |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  int missed = 0;
  for (const Case& c : cases(mocap)) {
    if (!only.empty() && c.rig.name != only) continue;
    try {
      synth::TrainedRig rig = synth::train_rig(c.rig, iterations);
      synth::QueryContext ctx;
      ctx.nearest = true;
      for (synth::PathKind path : {synth::PathKind::Linear, synth::PathKind::Spline, synth::PathKind::Confident})
        for (int timing = 0; timing < 3; ++timing) {
          synth::SynthOptions o;
          o.path = path;
          o.foot_lock = foot_lock;
          o.frame_time = synth::source_frame_time(rig.model);
          if (timing == 0) o.tempo_data = true;
          else o.segment_seconds = {1.5};
          o.exact_timing = timing == 2;
          synth::QualityRun run = synth::evaluate(rig, c.keys, o, ctx);
          const auto& m = run.metrics.clip;
          const auto& r = *run.metrics.reference;
          const double cm = run.metrics.figure.cm_per_unit;
          auto miss = synth::missed_targets(run);
          missed += miss.empty() ? 0 : 1;
          std::string verdict = miss.empty() ? "met" : "missed: ";
          for (size_t i = 0; i < miss.size(); ++i) verdict += (i ? "; " : "") + miss[i];
          std::printf("| %s | %d | %s | %d | %.0f | %.0f (%.0f) | %.0f (%.0f) | %.2f (%.2f) | %.1f (%.1f) | %.2f | %.3f | %.2f | %.2f | %s |\n",
                      c.rig.name.c_str(), static_cast<int>(rig.model.latent().rows()), run.label.c_str(), m.frames,
                      1.0 / m.frame_time, m.joint_speed_p99 * cm, r.joint_speed_p99 * cm, m.joint_speed_max * cm,
                      r.joint_speed_max * cm, m.root_turn_max, r.root_turn_max, m.slide_mean * cm, r.slide_mean * cm,
                      m.penetration_max * cm, run.key_error_cm, run.key_lock_cm, run.result.over_range, verdict.c_str());
          std::fflush(stdout);
          if (!out.empty()) {
            std::string name = fmt::format("{}_{}_{}.bvh", c.rig.name, path_kind_name(path),
                                           timing == 0 ? "data" : timing == 1 ? "seconds" : "seconds_exact");
            run.result.clip.name = name;
            motion::write_bvh(fs::path(out) / name, run.result.clip);
          }
        }
    } catch (const Error& e) {
      std::printf("| %s | | error: %s |\n", c.rig.name.c_str(), e.what());
      ++missed;
    }
  }
  std::printf("\n%d run(s) missed a target\n", missed);
  return 0;
}
