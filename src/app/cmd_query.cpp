// posemap query MODEL --labels L1,L1,L1,L2,L2: the target-pose query of
// method.md §5 (labels in the order right leg, left leg, right arm, left arm, body).
#include <fmt/format.h>

#include <cstdio>
#include <memory>
#include <string>

#include "app/cli_options.h"
#include "app/commands.h"
#include "app/map_args.h"
#include "base/error.h"
#include "model/pose_model.h"
#include "maps/latent_picture.h"
#include "maps/parts.h"
#include "maps/pictures.h"
#include "maps/pose_maps.h"
#include "maps/query.h"
#include "maps/query_json.h"

namespace posemap::app {
namespace {

struct QueryArgs {
  std::string model;
  std::string labels;
  std::string threshold{maps::kDefaultThreshold};
  std::string mask;
  int candidates = 10;
  bool json = false;
  MapArgs map;
};

void run_query_command(const QueryArgs& a) {
  model::PoseModel model = model::PoseModel::load(a.model);
  model.require_motion("a target-pose query");
  maps::Query q;
  q.labels = maps::parse_labels(a.labels);
  q.levels = a.map.levels;
  q.threshold = maps::parse_threshold(a.threshold);
  const maps::PoseMaps m = maps::compute_maps(model, a.map.spec(model));
  const maps::BasePose& base = m.base;
  maps::QueryAnswer ans = maps::run_query(model, m, q);
  if (!a.mask.empty()) {
    std::vector<Eigen::Vector2d> xs;
    for (const auto& c : ans.candidates) xs.push_back(c.x);
    maps::render_mask(model, maps::latent_field_from(m.grid, m.height), ans.mask, xs, 480,
                      fmt::format("Query {} against {}", maps::format_labels(q.labels), base.description))
        .write_png(a.mask);
  }
  if (a.json) {
    nlohmann::json j = maps::query_answer_json(ans, m, a.candidates);
    if (!a.mask.empty()) j["mask_file"] = a.mask;
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::string out = fmt::format(
      "query {} (right leg, left leg, right arm, left arm, body), {} levels, base: {}, threshold: {}\n",
      maps::format_labels(q.labels), q.levels, base.description,
      std::isfinite(ans.threshold_height)
          ? fmt::format("h >= {:.5g}{}", ans.threshold_height,
                        q.threshold.kind == maps::Threshold::Kind::Percentile
                            ? fmt::format(" (p{} of the training points)", q.threshold.value)
                            : "")
          : std::string("none"));
  out += fmt::format("answer: {}\n", ans.message);
  if (!ans.empty()) {
    out += "rank        x1        x2          h  RL LL RA LA BD  cells\n";
    for (const auto& c : ans.candidates) {
      if (c.rank > a.candidates) break;
      out += fmt::format("{:>4} {:>9.4f} {:>9.4f} {:>10.5g}  L{} L{} L{} L{} L{} {:>6}\n", c.rank, c.x.x(), c.x.y(),
                         c.height, c.level[0], c.level[1], c.level[2], c.level[3], c.level[4], c.region_cells);
    }
    if (static_cast<int>(ans.candidates.size()) > a.candidates)
      out += fmt::format("... {} more region(s)\n", ans.candidates.size() - static_cast<size_t>(a.candidates));
  } else {
    for (const auto& d : ans.diagnosis)
      out += fmt::format("  {:<10} = {}: {} cells alone, {} pass every other constraint{}{}\n",
                         maps::part_title(d.part), maps::format_label(d.label), d.cells_alone, d.cells_without,
                         d.nearest_below ? fmt::format("; {} would answer", maps::format_label(*d.nearest_below)) : "",
                         d.nearest_above ? fmt::format("; {} would answer", maps::format_label(*d.nearest_above)) : "");
    if (ans.max_threshold) out += fmt::format("  the labels alone match cells up to h = {:.5g}\n", *ans.max_threshold);
    if (!ans.nearest.empty()) {
      out += fmt::format("nearest matches ({} level step(s) from the labels in all), {} region(s):\n",
                         ans.nearest_distance, ans.nearest.size());
      out += "rank        x1        x2          h  RL LL RA LA BD  cells\n";
      for (const auto& c : ans.nearest) {
        if (c.rank > a.candidates) break;
        out += fmt::format("{:>4} {:>9.4f} {:>9.4f} {:>10.5g}  L{} L{} L{} L{} L{} {:>6}\n", c.rank, c.x.x(), c.x.y(),
                           c.height, c.level[0], c.level[1], c.level[2], c.level[3], c.level[4], c.region_cells);
      }
    }
  }
  if (!ans.captured.empty()) {
    out += fmt::format("captured poses with these levels ({}), highest h first:\n", ans.captured.size());
    int n = 0;
    for (const auto& p : ans.captured) {
      if (++n > a.candidates) break;
      out += fmt::format("  frame:{}:{}  x = ({:.4f}, {:.4f})  h = {:.5g}\n", p.clip, p.index, p.x.x(), p.x.y(), p.height);
    }
  }
  if (!a.mask.empty()) out += fmt::format("wrote {}: the answer region\n", a.mask);
  print_text(stdout, out);
}

}  // namespace

void add_query_command(CLI::App& app) {
  auto args = std::make_shared<QueryArgs>();
  auto* cmd = app.add_subcommand("query", "Find target poses by label per body part and a height threshold");
  cmd->add_option("model", args->model, "Model file")->required();
  cmd->add_option("--labels", args->labels,
                  "Five labels: right leg, left leg, right arm, left arm, body (L0 any, L1 very different .. L5 very similar)")
      ->required();
  args->map.add_options(cmd, "", false);
  cmd->add_option("--threshold", args->threshold,
                  "Minimum height h(x): a number, pP for the P-th percentile of the training points' heights, or none")
      ->capture_default_str();
  cmd->add_option("--candidates", args->candidates, "How many candidates to list")->capture_default_str();
  cmd->add_option("--mask", args->mask, "Write the answer region as a PNG");
  add_json_flag(cmd, args->json, "the answer");
  cmd->callback([args] { run_query_command(*args); });
}

}  // namespace posemap::app
