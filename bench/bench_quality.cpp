// Motion quality of `posemap synth` on every rig of ../shared/mocap and on the
// built-in samples, against issue 24's targets (synth/quality.h).  For each
// rig: one model trained on the whole folder as `posemap train FOLDER` trains
// it (every default, full rate), then with each source (captured, model) and
// the CLI's synth defaults (spline path, the data's tempo, the clips' frame
// rate, foot lock, query keys on the default maps with the p1 threshold and
// their nearest match allowed):
//   a1  A → query L1,L1,L1,L2,L2 → B     A and B frames of two clips
//   a2  A → query L4,L2,L2,L5,L3 → B     (the paper's two queries)
//   b   A → B, two frames of one walk (run, sprint) clip a few seconds apart
// each measured against the captured training clips at the output frame time.
// Prints one markdown table per rig (docs/quality.md has them); not a timing
// benchmark.
//
//   bench_quality [--cache DIR] [--rig NAME] [--filmstrips DIR] [--filmstrip-match PATTERNS]
//                 [--out DIR] [--iterations N]
//     --cache DIR        trained models are kept there (RIG.model.json) and reused
//                        while the rig's files and the iterations are the same
//     --filmstrips DIR   a filmstrip PNG per run, RIG_CASE_SOURCE.png
//     --filmstrip-match  comma-separated glob patterns of those names (default *)
//     --out DIR          each motion as BVH
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <fnmatch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "base/error.h"
#include "maps/query.h"
#include "model/train_plan.h"
#include "motion/bvh.h"
#include "motion/samples.h"
#include "synth/quality.h"

namespace fs = std::filesystem;
using namespace posemap;

namespace {

struct RigCases {
  std::string name;
  std::string folder;        // under the mocap folder; empty: the built-in samples
  std::string a_from, a_to;  // CLIP:INDEX of two clips (misc has one clip: two frames of it)
  std::string walk_from, walk_to;
};

const std::vector<RigCases> kRigs = {
    {"samples", "", "walk:10", "climb_ladder:30", "walk:0", "walk:90"},
    {"cmu_mb", "cmu_mb", "02_01:60", "49_04:100", "12_01:40", "12_01:400"},
    {"cmu_max", "cmu_max", "131_01:600", "131_03:700", "131_01:420", "131_01:780"},
    // 02_03's first frame is a standing T-pose (not detected as one, so trained on): the run starts after it.
    {"cmu_daz", "cmu_daz", "02_03:40", "salsa_10:300", "02_03:10", "02_03:-1"},
    {"bandai", "bandai", "dataset-1_walk_normal_001:60", "dataset-1_kick_normal_001:100",
     "dataset-1_walk_normal_001:30", "dataset-1_walk_normal_001:120"},
    {"misc", "misc", "sprint:40", "sprint:300", "sprint:48", "sprint:120"},
};

struct Case {
  std::string name, what;
  std::vector<std::string> keys;
};

std::vector<Case> cases_of(const RigCases& r) {
  return {{"a1", "A → {L1,L1,L1,L2,L2} → B", {"frame:" + r.a_from, "query:L1,L1,L1,L2,L2", "frame:" + r.a_to}},
          {"a2", "A → {L4,L2,L2,L5,L3} → B", {"frame:" + r.a_from, "query:L4,L2,L2,L5,L3", "frame:" + r.a_to}},
          {"b", "A → B (one clip)", {"frame:" + r.walk_from, "frame:" + r.walk_to}}};
}

struct Args {
  std::string cache, only, filmstrips, out;
  std::vector<std::string> match{"*"};
  int iterations = 1000;
};

// What a cached model was trained from: each file's path, size and time.
nlohmann::json provenance(const std::vector<fs::path>& files, int iterations) {
  nlohmann::json f = nlohmann::json::array();
  for (const fs::path& p : files)
    f.push_back({p.string(), static_cast<long long>(fs::file_size(p)),
                 static_cast<long long>(fs::last_write_time(p).time_since_epoch().count())});
  // The training defaults are part of what a cached model stands for: a model
  // trained before back-constraints became the default is trained again.
  return {{"files", f}, {"iterations", iterations}, {"back_constraints", model::kDefaultBackConstraints}};
}

std::vector<fs::path> bvh_files(const fs::path& folder) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(folder))
    if (e.is_regular_file() && e.path().extension() == ".bvh") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

synth::TrainedRig load_or_train(const RigCases& r, const fs::path& mocap, const Args& a) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<fs::path> files = r.folder.empty() ? std::vector<fs::path>{} : bvh_files(mocap / r.folder);
  const nlohmann::json prov = provenance(files, a.iterations);
  const fs::path cached = a.cache.empty() ? fs::path() : fs::path(a.cache) / (r.name + ".model.json");
  if (!cached.empty() && fs::exists(cached)) {
    model::PoseModel m = model::PoseModel::load(cached);
    if (m.training_info().contains("bench_quality") && m.training_info()["bench_quality"] == prov) {
      std::fprintf(stderr, "%s: the cached model %s\n", r.name.c_str(), cached.string().c_str());
      return synth::rig_from_model({r.name, files, {}, 1}, std::move(m));
    }
  }
  std::vector<std::string> skipped;
  std::vector<motion::Clip> clips =
      r.folder.empty() ? motion::sample_clips() : synth::read_clip_folder(mocap / r.folder, &skipped);
  for (const auto& s : skipped) std::fprintf(stderr, "%s: skipped %s\n", r.name.c_str(), s.c_str());
  model::PoseModel m = synth::train_like_cli(clips, a.iterations);
  nlohmann::json info = m.training_info();
  info["bench_quality"] = prov;
  m.set_training_info(info);
  if (!cached.empty()) {
    fs::create_directories(a.cache);
    m.save(cached);
  }
  std::fprintf(stderr, "%s: trained in %.1f s\n", r.name.c_str(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return synth::rig_from_model({r.name, files, {}, 1}, std::move(m));
}

// The options `posemap synth MODEL --key ... --source S` takes by default.
synth::SynthOptions cli_options(const model::PoseModel& m, synth::Source source) {
  synth::SynthOptions o;
  o.source = source;
  o.path = synth::PathKind::Spline;
  o.tempo_data = true;
  o.frame_time = synth::source_frame_time(m);
  o.grid = maps::kDefaultGrid;
  return o;
}

synth::QueryContext cli_context(const model::PoseModel& m) {
  synth::QueryContext ctx;
  ctx.maps.parts = maps::model_parts(m);
  ctx.threshold = maps::parse_threshold(maps::kDefaultThreshold);
  ctx.nearest = true;
  return ctx;
}

std::string f2(double v) { return std::isnan(v) ? "-" : fmt::format("{:.2f}", v); }
double ratio(double a, double b) { return b > 0 ? a / b : std::nan(""); }

std::string row(const Case& c, const synth::QualityRun& run, const std::string& source) {
  const auto& m = run.metrics.clip;
  const auto& r = *run.metrics.reference;
  const double cm = run.metrics.figure.cm_per_unit;
  const bool captured = run.result.source == synth::Source::Captured;
  std::vector<std::string> miss = synth::missed_targets(run);
  std::string verdict = miss.empty() ? "met" : "";
  for (size_t i = 0; i < miss.size(); ++i) verdict += (i ? "; " : "") + miss[i];
  std::string spans;
  if (captured && run.label != "capture") {
    int gp_frames = 0;
    for (auto [a, b] : run.result.model_spans) gp_frames += b - a + 1;
    spans = fmt::format("{} / {} ({} fr)", run.result.transitions.size(), run.result.model_spans.size(), gp_frames);
  } else {
    spans = "-";
  }
  return fmt::format(
      "| {} | {} | {} | {:.2f} | {} | {} | {:.2f} | {:.1f} ({:.1f}) | {:.2f} ({:.2f}) | {} | {} | {:.1f} | {} | {} | "
      "{} | {} "
      "| {} |",
      c.name, source, m.frames, (m.frames - 1) * m.frame_time, f2(ratio(m.fastest_speed_p99, r.fastest_speed_p99)),
      f2(ratio(m.fastest_speed_max, r.fastest_speed_max)), 100 * m.pop_share, 100 * m.straight_knee_share,
      100 * r.straight_knee_share, m.levitation_max, r.levitation_max,
      f2(ratio(m.slide_height_mean, r.slide_height_mean)),
      f2(ratio(m.slide_height_speed_mean, r.slide_height_speed_mean)), m.penetration_max * cm,
      run.frame_key_cm < 0 ? "-" : fmt::format("{:.2f}", run.frame_key_cm),
      run.query_keys ? fmt::format("{}/{}", run.query_keys - run.query_nearest, run.query_keys) : "-",
      f2(run.travel_ratio) + " / " + f2(run.time_ratio), spans, verdict);
}

// The captured run's own report (SynthResult::metrics) is against the clips
// the captured source plays; the bench's references are built the same way,
// so the two must agree.
void check_same_references(const synth::QualityRun& run, const std::string& where) {
  if (!run.result.metrics) return;
  const auto& a = *run.result.metrics->reference;
  const auto& b = *run.metrics.reference;
  const bool same = std::abs(a.fastest_speed_p99 - b.fastest_speed_p99) <= 1e-9 * std::abs(b.fastest_speed_p99) &&
                    std::abs(a.levitation_max - b.levitation_max) < 1e-9 &&
                    std::abs(a.slide_height_mean - b.slide_height_mean) <= 1e-9 * std::abs(b.slide_height_mean) &&
                    std::abs(run.result.metrics->floor - run.metrics.floor) < 1e-9;
  if (!same)
    std::printf("\n(warning: %s: synth's own metrics used other references than the bench's)\n", where.c_str());
}

bool wanted(const std::vector<std::string>& patterns, const std::string& name) {
  for (const auto& p : patterns)
    if (fnmatch(p.c_str(), name.c_str(), 0) == 0) return true;
  return false;
}

void header(const synth::TrainedRig& rig) {
  const auto& m = rig.model;
  const auto& info = m.training_info();
  std::string clips;
  int frames = 0;
  for (const auto& s : m.segments()) {
    clips += (clips.empty() ? "" : ", ") + s.name;
    frames += s.rows;
  }
  std::printf("\n### %s\n\n%zu clips (%s), %d frames at %.0f fps; %s GP, %s, %d iterations\n\n", rig.spec.name.c_str(),
              m.segments().size(), clips.c_str(), frames, 1.0 / m.frame_time(), gp::model_kind_name(m.gp().kind()),
              info.value("optimizer", std::string("?")).c_str(), info.value("iterations", 0));
  std::fputs(
      "| case | source | frames | s | fastest p99 × | fastest max × | pops % | straight knees % (captures) | "
      "both feet up s (captures' longest) | slide × (height) | slide × (height+speed) | below floor cm | "
      "frame keys cm | query at levels | travel × / time × | jumps / GP spans | targets missed |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
      stdout);
}

int run_rig(const RigCases& r, const fs::path& mocap, const Args& a, std::vector<std::string>& summary) {
  const synth::TrainedRig rig = load_or_train(r, mocap, a);
  const synth::QueryContext ctx = cli_context(rig.model);
  header(rig);
  std::vector<std::string> notes;
  int missed = 0;
  for (const Case& c : cases_of(r)) {
    if (c.keys.size() == 2) {
      // The baseline: the captured frames between the two keys, played as they are.
      const synth::QualityRun capture = synth::captured_between(rig, c.keys[0], c.keys[1]);
      std::printf("%s\n", row(c, capture, "*the capture itself*").c_str());
      std::string all;
      for (const auto& m : synth::missed_targets(capture)) all += (all.empty() ? "" : "; ") + m;
      if (!all.empty())
        summary.push_back(fmt::format("{} {} (the capture itself, for comparison): {}", r.name, c.name, all));
    }
    for (synth::Source source : {synth::Source::Captured, synth::Source::Model}) {
      const std::string name = fmt::format("{}_{}_{}", r.name, c.name, synth::source_name(source));
      synth::QualityRun run;
      try {
        run = synth::evaluate(rig, c.keys, cli_options(rig.model, source), ctx);
      } catch (const Error& e) {
        std::printf("| %s | %s | error: %s |\n", c.name.c_str(), synth::source_name(source).c_str(), e.what());
        summary.push_back(fmt::format("{} {} {}: error: {}", r.name, c.name, synth::source_name(source), e.what()));
        ++missed;
        continue;
      }
      std::printf("%s\n", row(c, run, synth::source_name(source)).c_str());
      std::fflush(stdout);
      if (source == synth::Source::Captured) check_same_references(run, name);
      const auto miss = synth::missed_targets(run);
      if (!miss.empty()) {
        ++missed;
        std::string all;
        for (const auto& m : miss) all += (all.empty() ? "" : "; ") + m;
        summary.push_back(fmt::format("{} {} {}: {}", r.name, c.name, synth::source_name(source), all));
      }
      if (source == synth::Source::Model && !std::isnan(run.travel_ratio))
        notes.push_back(fmt::format("{} model: travel {:.0f} cm in {:.2f} s; captured {:.0f} cm in {:.2f} s", c.name,
                                    run.metrics.clip.root_travel * run.metrics.figure.cm_per_unit,
                                    (run.metrics.clip.frames - 1) * run.metrics.clip.frame_time, run.captured_travel_cm,
                                    run.captured_seconds));
      if (source == synth::Source::Captured && !run.metrics.figure.legs.empty()) {
        const auto sb = synth::slide_breakdown(run, cli_options(rig.model, source).blend_seconds);
        const double cm = run.metrics.figure.cm_per_unit;
        const auto& floors = run.metrics.reference_floors;
        std::vector<double> sorted = floors;
        std::sort(sorted.begin(), sorted.end());
        notes.push_back(fmt::format(
            "{} captured: height-rule slide {} steps within 0.25 s after a jump (mean {:.0f} cm/s), {} in GP poses "
            "({:.0f}), "
            "{} elsewhere ({:.0f}); the captures' mean {:.0f} cm/s. Floor {:+.1f} cm from the captures' median floor "
            "(theirs {:+.1f} to {:+.1f})",
            c.name, sb.after_jump, sb.after_jump_cm_s, sb.in_gp, sb.in_gp_cm_s, sb.elsewhere, sb.elsewhere_cm_s,
            run.metrics.reference->slide_height_mean * cm, (run.metrics.floor - sorted[sorted.size() / 2]) * cm,
            (sorted.front() - sorted[sorted.size() / 2]) * cm, (sorted.back() - sorted[sorted.size() / 2]) * cm));
      }
      if (source == synth::Source::Model && run.frame_key_gp_cm >= 0)
        notes.push_back(
            fmt::format("{} model: at the frame keys f(x) is up to {:.1f} cm from the captured frame; the foot "
                        "lock moved a key by up to {:.1f} cm",
                        c.name, run.frame_key_gp_cm, run.key_lock_cm));
      if (!a.filmstrips.empty() && wanted(a.match, name)) {
        fs::create_directories(a.filmstrips);
        std::string keys;
        for (std::string k : c.keys) {
          k = k.substr(k.find(':') + 1);
          if (k.starts_with("dataset-1_")) k = k.substr(10);  // Bandai's long names
          keys += (keys.empty() ? "" : " > ") + k;
        }
        const std::string title = fmt::format("{} {} {}: {}", r.name, c.name, synth::source_name(source), keys);
        synth::run_filmstrip(rig, run, title).write_png(fs::path(a.filmstrips) / (name + ".png"));
      }
      if (!a.out.empty()) {
        fs::create_directories(a.out);
        run.result.clip.name = name;
        motion::write_bvh(fs::path(a.out) / (name + ".bvh"), run.result.clip);
      }
    }
  }
  std::printf("\n");
  for (const Case& c : cases_of(r))
    std::printf("- %s: %s: %s\n", c.name.c_str(), c.what.c_str(), fmt::format("{}", fmt::join(c.keys, " → ")).c_str());
  for (const auto& n : notes) std::printf("- %s\n", n.c_str());
  return missed;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (!std::strcmp(argv[i], "--cache"))
      a.cache = next();
    else if (!std::strcmp(argv[i], "--rig"))
      a.only = next();
    else if (!std::strcmp(argv[i], "--filmstrips"))
      a.filmstrips = next();
    else if (!std::strcmp(argv[i], "--filmstrip-match"))
      a.match = split(next());
    else if (!std::strcmp(argv[i], "--out"))
      a.out = next();
    else if (!std::strcmp(argv[i], "--iterations"))
      a.iterations = std::atoi(next().c_str());
    else {
      std::fprintf(stderr,
                   "usage: bench_quality [--cache DIR] [--rig NAME] [--filmstrips DIR] [--filmstrip-match PATTERNS] "
                   "[--out DIR] [--iterations N]\n");
      return 2;
    }
  }
  const fs::path mocap =
      std::getenv("POSEMAP_MOCAP_DIR") ? fs::path(std::getenv("POSEMAP_MOCAP_DIR")) : fs::path(POSEMAP_BENCH_MOCAP_DIR);
  if (!fs::is_directory(mocap)) std::printf("(%s is absent: the samples only)\n", mocap.string().c_str());
  const auto t0 = std::chrono::steady_clock::now();
  int missed = 0, runs = 0;
  std::vector<std::string> summary;
  for (const RigCases& r : kRigs) {
    if (!a.only.empty() && r.name != a.only) continue;
    if (!r.folder.empty() && !fs::is_directory(mocap / r.folder)) continue;
    try {
      missed += run_rig(r, mocap, a, summary);
      runs += 6;
    } catch (const Error& e) {
      std::printf("\n%s: error: %s\n", r.name.c_str(), e.what());
      ++missed;
    }
  }
  std::printf("\n### Targets missed\n\n");
  for (const auto& s : summary) std::printf("- %s\n", s.c_str());
  std::printf("\n%d of %d run(s) missed a target (%.0f s)\n", missed, runs,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}
