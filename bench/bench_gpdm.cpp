// GPDM dynamics (issue 11, method.md §3.1 and §6.6) on the built-in samples
// and on a shared CMU walk: the clips' longest latent step (as a fraction of
// the latent box's diagonal) and the steps longer than a tenth of it,
// without and with each kind of dynamics; then a 2 s continuation from a
// walk frame: root travel per half second against the walk's pace, and the
// motion metrics against the training reconstruction.  A markdown table.
//
//   bench_gpdm                   samples (every 2nd frame) and cmu_mb/02_01 (every 4th), each
//                                without and with back-constraints
//   bench_gpdm --iterations N    SCG iterations (default 1000, as posemap train)
//   bench_gpdm --only samples    one data set (samples or 02_01)
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "base/error.h"
#include "maps/pose_maps.h"
#include "model/pose_model.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/metrics.h"
#include "motion/samples.h"
#include "synth/continuation.h"

namespace {

using namespace posemap;

std::filesystem::path mocap_dir() {
  if (const char* env = std::getenv("POSEMAP_MOCAP_DIR")) return env;
  return POSEMAP_BENCH_MOCAP_DIR;
}

void quiet(const std::string&) {}

struct Steps {
  double longest = 0;
  int over_tenth = 0, total = 0;
};

Steps latent_steps(const model::PoseModel& m) {
  const Eigen::MatrixXd& X = m.latent();
  const double diag = (X.colwise().maxCoeff() - X.colwise().minCoeff()).norm();
  Steps s;
  for (const auto& seg : m.segments())
    for (int i = seg.first_row; i + 1 < seg.first_row + seg.rows; ++i) {
      const double d = (X.row(i + 1) - X.row(i)).norm() / diag;
      s.longest = std::max(s.longest, d);
      s.over_tenth += d > 0.1;
      ++s.total;
    }
  return s;
}

std::vector<Eigen::Vector2d> ground(const motion::Clip& clip, const motion::Figure& f) {
  motion::Track t = motion::make_track(clip, f.root);
  std::vector<Eigen::Vector2d> out;
  for (const auto& fr : t.position) {
    Eigen::Vector3d p = fr[static_cast<size_t>(f.root)];
    Eigen::Vector2d g;
    for (int a = 0, k = 0; a < 3; ++a)
      if (a != f.up_axis) g(k++) = p(a);
    out.push_back(g);
  }
  return out;
}

void continuation_row(const model::PoseModel& m, const std::string& clip, int frame, const std::string& label) {
  synth::ResolvedKey key;
  key.spec = synth::parse_key_spec(fmt::format("frame:{}:{}", clip, frame));
  key.x = m.latent().row(maps::training_row(m, clip, frame)).transpose();
  synth::SynthResult r = synth::synthesize_continuation(m, key, 2.0);
  std::vector<motion::Clip> train = synth::training_reconstruction(m);
  const motion::Clip* walk = nullptr;
  for (const auto& c : train)
    if (c.name == clip) walk = &c;
  motion::Figure fig = motion::analyse_figure({walk});
  auto wt = ground(*walk, fig);
  const double pace = (wt.back() - wt.front()).norm() / ((walk->frame_count() - 1) * walk->frame_time);
  auto ct = ground(r.clip, fig);
  const int half = static_cast<int>(std::lround(0.5 / r.clip.frame_time));
  const Eigen::Vector2d dir = (ct[static_cast<size_t>(half)] - ct[0]).normalized();
  std::string along;
  for (size_t f = 0; f + static_cast<size_t>(half) < ct.size(); f += static_cast<size_t>(half))
    along += fmt::format("{}{:.2f}", along.empty() ? "" : " ", (ct[f + static_cast<size_t>(half)] - ct[f]).dot(dir) / 0.5 / pace);
  const auto& mc = r.metrics->clip;
  const auto& mr = *r.metrics->reference;
  const double cm = r.metrics->figure.cm_per_unit;
  std::printf("%s", fmt::format("| {} | {} | {:.2f} | {:.2f} | {:.2f} | {:.2f} cm/s ({:.2f} ref) | {:.2f} |\n", label, along,
                                mc.joint_speed_p99 / mr.joint_speed_p99, mc.joint_speed_max / mr.joint_speed_max,
                                mc.root_turn_rate_max / std::max(mr.root_turn_rate_max, 1e-9), mc.slide_p95 * cm,
                                mr.slide_p95 * cm, r.over_range)
                        .c_str());
}

}  // namespace

int main(int argc, char** argv) {
  int iterations = 1000;
  std::string only;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--iterations") && i + 1 < argc) iterations = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--only") && i + 1 < argc) only = argv[++i];
    else {
      std::fprintf(stderr, "usage: bench_gpdm [--iterations N] [--only samples|02_01]\n");
      return 2;
    }
  }
  struct Set {
    std::string name, walk;
    int walk_frame;
    std::vector<motion::Clip> clips;
    int every;
  };
  std::vector<Set> sets;
  if (only.empty() || only == "samples") sets.push_back({"samples", "walk", 10, motion::sample_clips(), 2});
  const auto cmu = mocap_dir() / "cmu_mb" / "02_01.bvh";
  if (only.empty() || only == "02_01") {
    if (std::filesystem::exists(cmu)) sets.push_back({"cmu_mb 02_01", "02_01", 20, {motion::read_bvh(cmu)}, 4});
    else std::printf("(%s absent: the CMU walk is left out)\n", cmu.string().c_str());
  }
  try {
    for (Set& s : sets) {
      motion::DatasetOptions d;
      d.every = s.every;
      motion::Dataset data = motion::build_dataset(s.clips, d);
      std::printf("%s", fmt::format("\n### {} ({} rows, every {}, {} SCG iterations)\n\n"
                                    "| dynamics | longest step / box diagonal | steps > 1/10 | L (objective) | seconds |\n"
                                    "|---|---|---|---|---|\n",
                                    s.name, data.rows(), s.every, iterations)
                            .c_str());
      std::vector<std::pair<std::string, model::PoseModel>> models;
      for (bool bc : {false, true})
      for (const char* spec : {"none", "1", "2", "1-balanced", "2-balanced"}) {
        const std::string label = bc ? fmt::format("{} + back-constraints", spec) : std::string(spec);
        gp::SgplvmOptions so;
        so.warn = quiet;
        so.dynamics = gp::parse_dynamics(spec);
        gp::TrainOptions to;
        to.optimizer_options.max_iterations = iterations;
        to.back_constraints = bc;
        auto t0 = std::chrono::steady_clock::now();
        model::TrainedPoseModel t = model::train_pose_model(data, motion::EncodingKind::Continuous, so, to);
        double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        Steps st = latent_steps(t.model);
        std::printf("%s", fmt::format("| {} | {:.3f} | {} of {} | {:.6g} | {:.1f} |\n", label, st.longest, st.over_tenth,
                                      st.total, t.report.objective, secs)
                              .c_str());
        models.emplace_back(label, std::move(t.model));
      }
      std::printf("%s", fmt::format("\n2 s continuation from {} frame {}: root travel along its first half second's "
                                    "direction per half second / the walk's pace; metrics / the training reconstruction's\n\n"
                                    "| dynamics | travel per 0.5 s / pace | speed p99 | speed max | turn max | foot slide p95 | "
                                    "over_range |\n|---|---|---|---|---|---|---|\n",
                                    s.walk, s.walk_frame)
                            .c_str());
      for (const auto& [spec, m] : models)
        if (m.gp().dynamics()) continuation_row(m, s.walk, s.walk_frame, spec);
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_gpdm: %s\n", e.what());
    return 1;
  }
  return 0;
}
