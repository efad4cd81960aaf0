// posemap demo [-o DIR]: the whole pipeline on the built-in samples (the
// paper's walk, jump down and ladder climb): train, latent picture, the five
// pose maps and the overview for a base pose of the walk, the paper's two
// target-pose queries, a synthesised motion through both targets, a BVH and
// an HTML report.
#include <fmt/format.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <system_error>

#include "app/cli_options.h"
#include "app/commands.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "base/progress.h"
#include "model/pose_model.h"
#include "model/train_plan.h"
#include "gp/sgplvm.h"
#include "maps/filmstrip.h"
#include "maps/latent_picture.h"
#include "maps/map_spec.h"
#include "maps/parts.h"
#include "maps/pictures.h"
#include "maps/pose_maps.h"
#include "maps/query.h"
#include "maps/query_json.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/encoding.h"
#include "motion/metrics.h"
#include "motion/samples.h"
#include "synth/synth.h"

namespace posemap::app {
namespace {

namespace fs = std::filesystem;

// The committed samples: samples/ beside the program (the build copies them
// there) or ../share/posemap/samples (an installed copy); empty if neither.
fs::path find_samples_dir() {
  std::vector<fs::path> places;
  std::error_code ec;
  auto exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    places.push_back(exe.parent_path() / "samples");
    places.push_back(exe.parent_path().parent_path() / "share" / "posemap" / "samples");
  }
  for (const auto& p : places)
    if (fs::is_regular_file(p / motion::sample_file_names().front())) return p;
  return {};
}

struct DemoArgs {
  std::string output = "demo-out";
  int iterations = model::kDefaultIterations;
  std::string encoding = motion::encoding_name(model::kDefaultEncoding);
  std::string base = "frame:walk:0";
  int grid = 100;
  // An absolute height: the pP form (percentiles of the heights at the
  // training points) sits at the tip of the peaks of h, which grid cells
  // between the points do not reach.
  std::string threshold = "100";
  std::string normalize = "data";
  // Smooth trajectories (gp/back_constraint.h): the latent picture reads like
  // the paper's Fig. 1 and the query regions are wider.
  bool back_constraints = model::kDefaultBackConstraints;
  bool foot_lock = true;
  std::string source = synth::source_name(synth::kDefaultSource);
  bool quiet = false;
};

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string candidates_table(const std::vector<maps::Candidate>& list, size_t max_rows) {
  std::string t =
      "<table><tr><th>rank</th><th>x1</th><th>x2</th><th>h(x)</th><th>right leg</th><th>left leg</th>"
      "<th>right arm</th><th>left arm</th><th>body</th><th>cells</th></tr>\n";
  for (const auto& c : list) {
    if (static_cast<size_t>(c.rank) > max_rows) break;
    t += fmt::format("<tr><td>{}</td><td>{:.4f}</td><td>{:.4f}</td><td>{:.5g}</td>", c.rank, c.x.x(), c.x.y(), c.height);
    for (int j = 0; j < maps::kPartCount; ++j) t += fmt::format("<td>L{}</td>", c.level[static_cast<size_t>(j)]);
    t += fmt::format("<td>{}</td></tr>\n", c.region_cells);
  }
  return t + "</table>\n";
}

void say(const std::string& s) {
  print_text(stdout, s);
  std::fflush(stdout);
}

model::TrainedPoseModel train_demo_model(const DemoArgs& a, const fs::path& dir) {
  // 1. The samples and the model.
  fs::path samples = find_samples_dir();
  int generated = 0;
  std::vector<motion::Clip> clips = motion::load_samples(samples, &generated);
  say(generated == 0 ? fmt::format("samples: {} ({} clips)\n", samples.string(), clips.size())
                     : fmt::format("samples: {} of {} generated in memory (no samples/ folder found)\n", generated,
                                   clips.size()));
  motion::Dataset data = motion::build_dataset(clips, {});
  gp::TrainOptions to;
  to.optimizer_options.max_iterations = a.iterations;
  to.back_constraints = a.back_constraints;
  Progress progress("training", a.iterations, !a.quiet);
  to.optimizer_options.callback = [&](const gp::IterationInfo& info) {
    progress.update(info.iteration, fmt::format("objective {:.6g} |g| {:.3g}", info.objective, info.gradient_norm));
    return true;
  };
  model::TrainedPoseModel trained = model::train_pose_model(data, motion::parse_encoding_name(a.encoding), {}, to);
  progress.finish();
  model::PoseModel& model = trained.model;
  const gp::TrainReport& report = trained.report;
  model.set_training_info({{"optimizer", "scg"}, {"iterations", report.iterations}, {"objective", report.objective},
                           {"seconds", report.seconds}, {"source", "posemap demo"}});
  fs::path model_path = dir / "model.json";
  model.save(model_path);
  say(fmt::format("wrote {}: {} encoding, {} rows x {} features, {} SCG iterations in {:.1f} s\n", model_path.string(),
                  a.encoding, model.latent().rows(), model.gp().features(), report.iterations, report.seconds));
  return trained;
}

// The maps of the demo: the base pose, grid and scale asked for, B = 5, the
// model's automatic parts (computed once: several maps use them).
maps::MapSpec demo_spec(const DemoArgs& a, const model::PoseModel& model) {
  maps::MapSpec spec;
  spec.base = a.base;
  spec.grid = a.grid;
  spec.levels = 5;
  spec.normalization = maps::parse_normalization(a.normalize);
  spec.parts = maps::model_parts(model);  // once: both maps below use them
  return spec;
}

// The demo's steps after training, sharing the model, its maps and the
// results that the report shows.
struct Demo {
  const DemoArgs& a;
  fs::path dir;
  std::chrono::steady_clock::time_point t0;
  model::PoseModel model;
  gp::TrainReport report;
  maps::MapSpec spec;
  maps::GridPoses poses;
  maps::PoseMaps m;
  const maps::Parts& parts = m.parts;
  const maps::BasePose& base = m.base;
  maps::LatentField field;
  std::vector<std::string> map_files, pose_files;
  motion::Figure figure;
  double floor = 0;
  const std::array<std::string, 2> labels = {"L1,L1,L1,L2,L2", "L4,L2,L2,L5,L3"};
  std::string html_queries;
  std::vector<synth::ResolvedKey> keys;
  synth::SynthOptions o;
  synth::SynthResult r;

  Demo(const DemoArgs& args, fs::path out, std::chrono::steady_clock::time_point start, model::TrainedPoseModel trained)
      : a(args),
        dir(std::move(out)),
        t0(start),
        model(std::move(trained.model)),
        report(trained.report),
        spec(demo_spec(args, model)),
        poses(maps::compute_grid_poses(model, spec.grid_options())),
        m(maps::compute_maps(model, poses, spec)) {}

  double elapsed() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); }

  void pose_strip(const motion::FrameMatrix& rows, std::vector<std::string> captions, const std::string& title,
                  const fs::path& file, int columns) const {
    maps::FilmstripOptions fo;
    fo.labels = std::move(captions);
    fo.title = title;
    fo.floor = floor;
    fo.columns = columns;
    fo.cell = 200;
    maps::render_poses(model.skeleton(), rows, parts, figure, fo).write_png(file);
  }

  // 2. The maps, the latent picture, pose pictures, the overview.
  void maps_and_pictures() {
    // 2. Maps for a base pose of the walk, the latent picture, the overview.
    field = maps::latent_field_from(m.grid, m.height);
    fs::path latent = dir / "latent.png";
    maps::render_latent_picture(model, field, {}).write_png(latent);
    say(fmt::format("wrote {}: the latent picture (h from {:.4g} to {:.4g})\n", latent.string(), field.min, field.max));
    for (int p = 0; p < maps::kPartCount; ++p) {
      fs::path f = dir / fmt::format("map_{}.png", maps::part_key(p));
      maps::render_pose_map(model, m, p, {}).write_png(f);
      map_files.push_back(f.filename().string());
      say(fmt::format("wrote {}: pose map of the {} against {}\n", f.string(), maps::part_title(p), base.description));
    }
    // Pose pictures (the paper's Fig. 3): per map, the base pose beside poses
    // from its darkest (L1) and brightest (L5) regions, each the most
    // confident cell of its band.
    std::vector<motion::Clip> recon = synth::training_reconstruction(model);
    std::vector<const motion::Clip*> recon_ptr;
    for (const auto& c : recon) recon_ptr.push_back(&c);
    figure = motion::analyse_figure(recon_ptr);
    floor = std::numeric_limits<double>::infinity();
    for (const auto& c : recon) floor = std::min(floor, motion::lowest_foot_point(motion::make_track(c, figure.root), figure));
    if (!std::isfinite(floor)) floor = 0;
    for (int p = 0; p < maps::kPartCount; ++p) {
      auto best_in = [&](int level) {
        int best = -1;
        for (int c = 0; c < m.grid.cells(); ++c)
          if (m.level[static_cast<size_t>(p)][static_cast<size_t>(c)] == level && (best < 0 || m.height(c) > m.height(best))) best = c;
        return best;
      };
      int dark = best_in(1), bright = best_in(spec.levels);
      motion::FrameMatrix poses(1, model.skeleton().channel_count);
      poses.row(0) = base.channels;
      std::vector<std::string> lab{"base pose"};
      for (auto [cell, name] : {std::pair{dark, "darkest (L1)"}, std::pair{bright, "brightest (L5)"}}) {
        if (cell < 0) continue;
        Eigen::MatrixXd x = m.grid.point(cell).transpose();
        poses.conservativeResize(poses.rows() + 1, Eigen::NoChange);
        poses.row(poses.rows() - 1) = model.pose_channels(x).row(0);
        lab.push_back(fmt::format("{} h={:.0f}", name, m.height(cell)));
      }
      fs::path f = dir / fmt::format("poses_{}.png", maps::part_key(p));
      pose_strip(poses, lab, std::string(maps::part_title(p)), f, 3);
      pose_files.push_back(f.filename().string());
    }
    say(fmt::format("wrote {}/poses_*.png: per map the base pose beside its darkest and brightest poses\n", dir.string()));
    fs::path overview = dir / "overview.png";
    maps::render_overview(model, m, field, {}).write_png(overview);
    say(fmt::format("wrote {}: the overview sheet\n", overview.string()));
    fs::path maps_json = dir / "maps.json";
    write_file_atomic(maps_json, maps::maps_to_json(m, model.skeleton()).dump() + "\n");
    say(fmt::format("wrote {}: raw d_j, b_j grids and the latent box\n", maps_json.string()));
  }

  // 3. The queries.
  void queries() {
    // 3. The paper's two queries (B = 5), with a height threshold so answers
    //    are poses near the data.
    std::array<maps::QueryAnswer, 2> answers;
    // The same queries with eq. (10) over every grid cell (method.md as
    // written), for comparison.
    std::optional<maps::PoseMaps> grid_maps;
    if (spec.normalization != maps::Normalization::Grid) {
      maps::MapSpec grid_spec = spec;
      grid_spec.normalization = maps::Normalization::Grid;
      grid_maps = maps::compute_maps(model, poses, grid_spec);
    }
    for (size_t k = 0; k < labels.size(); ++k) {
      maps::Query q;
      q.labels = maps::parse_labels(labels[k]);
      q.levels = 5;
      q.threshold = maps::parse_threshold(a.threshold);
      answers[k] = maps::run_query(model, m, q);
      const maps::QueryAnswer& ans = answers[k];
      std::string other;
      if (grid_maps) {
        maps::QueryAnswer g = maps::run_query(model, *grid_maps, q);
        other = g.empty() ? "; with eq. (10) over the whole grid it is empty" : fmt::format("; with eq. (10) over the whole grid: {} cells", g.cells);
      }
      fs::path mask = dir / fmt::format("query{}.png", k + 1);
      std::vector<Eigen::Vector2d> xs;
      for (const auto& c : ans.empty() ? ans.nearest : ans.candidates) xs.push_back(c.x);
      maps::render_mask(model, field, ans.empty() ? std::vector<std::uint8_t>(ans.mask.size(), 0) : ans.mask, xs, 480,
                        fmt::format("{{{}}}{}", labels[k], ans.empty() ? ": nearest match" : ""))
          .write_png(mask);
      fs::path qjson = dir / fmt::format("query{}.json", k + 1);
      write_file_atomic(qjson, maps::query_answer_json(ans, m).dump(2) + "\n");
      std::string line = ans.empty()
                             ? fmt::format("query {{{}}}: no exact answer ({}); nearest match {} level step(s) off at ({:.3f}, {:.3f})",
                                           labels[k], ans.message, ans.nearest_distance,
                                           ans.nearest.empty() ? 0.0 : ans.nearest[0].x.x(),
                                           ans.nearest.empty() ? 0.0 : ans.nearest[0].x.y())
                             : fmt::format("query {{{}}}: {} cells, {} candidates; best at ({:.3f}, {:.3f}), h = {:.4g}",
                                           labels[k], ans.cells, ans.candidates.size(), ans.candidates[0].x.x(),
                                           ans.candidates[0].x.y(), ans.candidates[0].height);
      line += other;
      say(line + "\n" + fmt::format("wrote {} and {}: the answer region and the answer as JSON\n", mask.string(), qjson.string()));
      html_queries += fmt::format("<h3>Query {{{}}}</h3>\n<p>{}{}</p>\n", labels[k],
                                  ans.empty() ? html_escape(ans.message) : fmt::format("{} cells answer it.", ans.cells),
                                  html_escape(other));
      html_queries += fmt::format("<p><img src=\"{}\" alt=\"answer region of query {}\">", mask.filename().string(), k + 1);
      {
        const auto& list = ans.empty() ? ans.nearest : ans.candidates;
        if (!list.empty()) {
          motion::FrameMatrix poses(2, model.skeleton().channel_count);
          poses.row(0) = base.channels;
          Eigen::MatrixXd x = list[0].x.transpose();
          poses.row(1) = model.pose_channels(x).row(0);
          fs::path f = dir / fmt::format("query{}_pose.png", k + 1);
          pose_strip(poses, {"base pose", ans.empty() ? "nearest match" : "answer (rank 1)"}, fmt::format("{{{}}}", labels[k]), f, 2);
          html_queries += fmt::format(" <img src=\"{}\" alt=\"answer pose of query {}\">", f.filename().string(), k + 1);
          say(fmt::format("wrote {}: the answer pose beside the base pose\n", f.string()));
        }
      }
      html_queries += "</p>\n";
      if (!ans.empty()) {
        html_queries += candidates_table(ans.candidates, 8);
      } else {
        html_queries += fmt::format("<p>Closest matches ({} level step(s) from the labels in all), used as the target:</p>\n",
                                    ans.nearest_distance);
        html_queries += candidates_table(ans.nearest, 5);
      }
    }
  }

  // 4. The synthesis.
  void synthesis() {
    // 4. Synthesis: walk's first frame -> both targets -> climb's last frame.
    std::vector<synth::KeySpec> specs = {synth::parse_key_spec("frame:walk:0"),
                                         synth::parse_key_spec("query:" + labels[0]),
                                         synth::parse_key_spec("query:" + labels[1]),
                                         synth::parse_key_spec("frame:climb_ladder:-1")};
    synth::QueryContext ctx;
    ctx.maps = spec;  // the maps above (the synthesis computes its own copy)
    ctx.threshold = maps::parse_threshold(a.threshold);
    ctx.nearest = true;
    keys = synth::resolve_keys(model, specs, ctx);
    o.path = synth::PathKind::Confident;
    o.tempo_data = true;
    o.grid = a.grid;
    o.foot_lock = a.foot_lock;
    o.source = synth::parse_source(a.source);
    o.frame_time = synth::source_frame_time(model);
    r = synth::synthesize(model, keys, o);
    r.clip.name = "demo_synth";
    // The paper's Fig. 5: the generated motion as a row of poses.
    fs::path strip = dir / "synth_poses.png";
    {
      const int n = r.clip.frame_count(), every = std::max(1, (n + 15) / 16);
      std::vector<int> picked;
      for (int f = 0; f < n; f += every) picked.push_back(f);
      if (picked.back() != n - 1) picked.push_back(n - 1);
      motion::FrameMatrix poses(static_cast<Eigen::Index>(picked.size()), r.clip.skeleton.channel_count);
      std::vector<std::string> lab;
      for (size_t i = 0; i < picked.size(); ++i) {
        poses.row(static_cast<Eigen::Index>(i)) = r.clip.frames.row(picked[i]);
        lab.push_back(fmt::format("{} ({:.2f} s)", picked[i], picked[i] * r.clip.frame_time));
      }
      pose_strip(poses, lab, "The synthesised motion", strip, 9);
      say(fmt::format("wrote {}: the synthesised motion as a filmstrip\n", strip.string()));
    }
    fs::path bvh = dir / "synth.bvh";
    motion::write_bvh(bvh, r.clip);
    say(fmt::format("wrote {}: {} frames ({:.2f} s at {:.4g} s/frame), captured frames along the confident path\n",
                    bvh.string(), r.clip.frame_count(), r.clip.frame_count() * r.clip.frame_time, r.clip.frame_time));
    fs::path sjson = dir / "synth.json";
    write_file_atomic(sjson, synth::synth_to_json(r, o).dump(2) + "\n");
    fs::path path_png = dir / "path.png";
    synth::render_path_picture(model, r).write_png(path_png);
    say(fmt::format("wrote {} and {}: the latent path with per-frame h(x); mean h {:.4g} vs {:.4g} on straight lines\n",
                    sjson.string(), path_png.string(), r.mean_height, r.straight_mean_height));
  }

  // 5. The report.
  void report_page() {
    // 5. The report.
    std::string keys_html = "<table><tr><th>key</th><th>frame</th><th>x1</th><th>x2</th><th>what</th></tr>\n";
    for (size_t k = 0; k < keys.size(); ++k)
      keys_html += fmt::format("<tr><td>{}</td><td>{}</td><td>{:.4f}</td><td>{:.4f}</td><td>{}</td></tr>\n", k + 1,
                               r.key_frames[k], keys[k].x.x(), keys[k].x.y(), html_escape(keys[k].description));
    keys_html += "</table>\n";
    std::string clip_list;
    for (const auto& s : model.segments()) clip_list += fmt::format("{}{} ({} frames)", clip_list.empty() ? "" : ", ", s.name, s.rows);
    std::string maps_html;
    for (size_t p = 0; p < map_files.size(); ++p)
      maps_html += fmt::format("<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>\n"
                               "<figure><img src=\"{}\" alt=\"poses of the {} map\"><figcaption>{}: the base pose, the most "
                               "confident pose of the darkest band and of the brightest band</figcaption></figure><br>\n",
                               map_files[p], maps::part_title(static_cast<int>(p)), maps::part_title(static_cast<int>(p)),
                               pose_files[p], maps::part_title(static_cast<int>(p)), maps::part_title(static_cast<int>(p)));
    std::string html = fmt::format(R"(<!doctype html>
  <html lang="en"><head><meta charset="utf-8"><title>posemap demo</title>
  <style>
  body {{ font-family: system-ui, sans-serif; max-width: 1320px; margin: 2em auto; padding: 0 1em; color: #222; line-height: 1.45; }}
  img {{ max-width: 100%; border: 1px solid #ddd; }}
  table {{ border-collapse: collapse; margin: .5em 0 1.5em; }} td, th {{ border: 1px solid #ccc; padding: 3px 8px; text-align: right; }}
  th {{ background: #f3f3f3; }} code, pre {{ background: #f5f5f5; padding: 2px 5px; }}
  figure {{ display: inline-block; margin: 0 1em 1em 0; }} figcaption {{ text-align: center; color: #555; }}
  </style></head><body>
  <h1>posemap demo</h1>
  <p>Trained a Scaled GPLVM ({} encoding, 2-D latent space, {} SCG iterations, {:.1f} s) on the built-in samples:
  {}. The whole demo took {:.1f} s.</p>
  <h2>Overview</h2>
  <p>The latent picture (top left: h(x), bright = confident, training points coloured by clip) and the five pose maps
  against <b>{}</b> (dark = different from the base pose, bright = similar; 5 levels L1..L5; root at the origin,
  heading removed). The red ring marks the base pose.</p>
  <p><img src="overview.png" alt="overview sheet"></p>
  <h2>Latent picture</h2><p><img src="latent.png" alt="latent picture"></p>
  <h2>Pose maps</h2>{}
  <h2>Target-pose queries</h2>
  <p>The paper's two queries with B = 5 and a height threshold h(x) &ge; {} (labels in the order right leg, left leg,
  right arm, left arm, body; L1 = very different .. L5 = very similar to the base pose). The levels are those of the
  maps above, normalised (eq. 10) over <b>{}</b>: with <code>data</code>, the min and max of d_j come from the
  reconstructed training poses, so "very different" means as different as the most different captured pose. Over the
  whole grid, as method.md writes eq. (10), the GP mean's overshoot beside extreme clusters (poses more extreme than
  any clip holds) sets the range instead. Raw answers: <code>query1.json</code>, <code>query2.json</code>.</p>
  {}
  <h2>Synthesised motion</h2>
  <p><a href="synth.bvh">synth.bvh</a>: {} frames at {:.4g} s per frame ({:.2f} s) on the training skeleton, from the
  walk's first frame through both query targets to the climb's last frame, made of the <b>captured frames</b> themselves
  (method.md §6.8): the clips play at their own timing while they keep near the path, which is the <b>confident</b> one
  (a shortest path on the grid whose cost grows as h(x) falls, smoothed), and jump where it leaves them, each jump
  blended. Mean h(x) along the frames played: <b>{:.4g}</b>. Latent path and per-frame h(x):
  <code>synth.json</code>; the jumps and how each key was met are in its <code>captured</code> and <code>keys</code>.</p>
  <p><img src="path.png" alt="latent path"></p>
  <p>The motion as stick figures (bones coloured by body part, dots = feet in contact{}):</p>
  <p><img src="synth_poses.png" alt="the synthesised motion as a filmstrip"></p>
  <p>Motion figures against the training clips at the same frame time
  (<code>posemap metrics</code>):</p>
  <pre>{}</pre>
  {}
  <h2>Open the studio</h2>
  <p>Explore the same samples interactively (click the latent space, pick base poses, run queries, play motions):</p>
  <pre>posemap serve --samples        # then open http://127.0.0.1:8080</pre>
  <p>The same steps by hand: <code>posemap train samples/*.bvh -o model.json --encoding {}</code>,
  <code>posemap maps model.json --base {} --normalize {} -o maps/</code>,
  <code>posemap query model.json --base {} --normalize {} --labels L1,L1,L1,L2,L2 --threshold {}</code>,
  <code>posemap synth model.json --key frame:walk:0 --key query:L1,L1,L1,L2,L2 --key query:L4,L2,L2,L5,L3
  --key frame:climb_ladder:-1 --base {} --normalize {} --threshold {} --nearest --path confident --tempo data -o synth.bvh</code>.</p>
  </body></html>
  )",
                                   a.encoding, report.iterations, report.seconds, html_escape(clip_list), elapsed(),
                                   html_escape(base.description), maps_html, html_escape(a.threshold),
                                   maps::normalization_name(spec.normalization), html_queries,
                                   r.clip.frame_count(), r.clip.frame_time, r.clip.frame_count() * r.clip.frame_time,
                                   r.mean_height,
                                   fmt::format("; {} jump(s) between captured frames, each blended", r.transitions.size()),
                                   r.metrics ? html_escape(motion::metrics_table(*r.metrics)) : std::string(), keys_html, a.encoding, a.base, a.normalize, a.base, a.normalize,
                                   a.threshold, a.base, a.normalize, a.threshold);
    fs::path report_path = dir / "report.html";
    write_file_atomic(report_path, html);
    say(fmt::format("wrote {}: the report (every picture, the query answers, the path)\n", report_path.string()));
    say(fmt::format("done in {:.1f} s. Open {} in a browser; for the interactive studio run: posemap serve --samples\n",
                    elapsed(), report_path.string()));
  }
};

void run_demo(const DemoArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  fs::path dir(a.output);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) fail("cannot create folder '{}': {}", dir.string(), ec.message());
  Demo demo(a, dir, t0, train_demo_model(a, dir));
  demo.maps_and_pictures();
  demo.queries();
  demo.synthesis();
  demo.report_page();
}

}  // namespace

void add_demo_command(CLI::App& app) {
  auto args = std::make_shared<DemoArgs>();
  auto* cmd = app.add_subcommand(
      "demo", "The whole pipeline on the built-in samples: train, latent picture, pose maps, queries, synthesis, report");
  cmd->add_option("-o,--output", args->output, "Output folder")->capture_default_str();
  cmd->add_option("--iterations", args->iterations, "SCG iterations")->capture_default_str();
  cmd->add_option("--encoding", args->encoding, "paper or continuous")->capture_default_str();
  cmd->add_option("--base", args->base, "Base pose of the maps and queries")->capture_default_str();
  cmd->add_option("--grid", args->grid, "Grid points per axis")->capture_default_str();
  cmd->add_option("--threshold", args->threshold, "Height threshold of the queries (number or pP)")->capture_default_str();
  cmd->add_option("--normalize", args->normalize,
                  "Eq. (10) min/max of the maps and queries: grid (method.md), confident or data (the training poses)")
      ->capture_default_str();
  cmd->add_flag("--back-constraints,!--no-back-constraints", args->back_constraints,
                "Train with back-constraints (the default; see posemap train --help)");
  cmd->add_flag("--foot-lock,!--no-foot-lock", args->foot_lock,
                "With --source model: lock feet in contact and keep them above the floor in the synthesised motion (the default)");
  cmd->add_option("--source", args->source,
                  "Where the synthesised motion's poses come from: captured (the training clips' own frames, jumps "
                  "blended) or model (the GP mean, the paper's method)")
      ->capture_default_str()
      ->check(CLI::IsMember({"captured", "model"}));
  cmd->add_flag("--quiet", args->quiet, "No progress line");
  cmd->callback([args] { run_demo(*args); });
}

}  // namespace posemap::app
