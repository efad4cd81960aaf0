// A synthesised motion as JSON (the one schema of docs/api.md) and as a
// picture of its latent path.
#include "synth/synth.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "maps/latent_picture.h"
#include "maps/pictures.h"
#include "motion/metrics.h"

namespace posemap::synth {

nlohmann::json synth_to_json(const SynthResult& r, const SynthOptions& o) {
  nlohmann::json j;
  j["format"] = "posemap-synth";
  j["version"] = 1;
  j["frames"] = r.path.rows();
  j["joints"] = r.clip.skeleton.joints.size();
  j["key_frames"] = r.key_frames;
  j["frame_time"] = r.clip.frame_time;
  j["fps"] = 1.0 / r.clip.frame_time;
  j["seconds"] = static_cast<double>(r.path.rows() - 1) * r.clip.frame_time;
  nlohmann::json path = nlohmann::json::array();
  for (Eigen::Index i = 0; i < r.path.rows(); ++i) path.push_back({r.path(i, 0), r.path(i, 1)});
  j["path"] = path;
  j["height"] = std::vector<double>(r.height.data(), r.height.data() + r.height.size());
  const double cm = r.metrics ? r.metrics->figure.cm_per_unit : 1.0;
  nlohmann::json keys = nlohmann::json::array();
  for (size_t k = 0; k < r.keys.size(); ++k) {
    nlohmann::json key{{"spec", r.keys[k].spec.text},
                       {"x", {r.keys[k].x.x(), r.keys[k].x.y()}},
                       {"frame", r.key_frames[k]},
                       {"description", r.keys[k].description},
                       {"lock_change", k < r.key_change.size() ? r.key_change[k] : 0.0},
                       {"lock_change_cm", (k < r.key_change.size() ? r.key_change[k] : 0.0) * cm}};
    // A query key answered by its nearest match, or a pose no captured frame has.
    const bool nearest = r.keys[k].answer && r.keys[k].answer->empty();
    key["approximate"] = nearest || (k < r.key_approximate.size() && r.key_approximate[k]);
    key["nearest_match"] = nearest;
    if (k < r.key_reached.size()) key["reached"] = r.key_reached[k];
    if (k < r.key_error_cm.size()) key["error_cm"] = r.key_error_cm[k];
    keys.push_back(std::move(key));
  }
  j["keys"] = keys;
  j["source"] = source_name(r.source);
  if (r.source == Source::Captured) {
    nlohmann::json tr = nlohmann::json::array();
    for (const Transition& t : r.transitions)
      tr.push_back({{"frame", t.frame}, {"from", t.from}, {"to", t.to}, {"pose_cm", t.pose_cm}, {"blend_seconds", t.blend_seconds}});
    nlohmann::json spans = nlohmann::json::array();
    for (auto [a, b] : r.model_spans) spans.push_back({a, b});
    nlohmann::json captured = nlohmann::json::array();
    for (double v : r.segment_captured_seconds) captured.push_back(std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v));
    j["captured"] = {{"transitions", tr},
                     {"model_spans", spans},
                     {"blend_seconds", o.blend_seconds},
                     {"segment_seconds", r.segment_seconds},
                     {"segment_captured_seconds", captured}};
  }
  j["mean_height"] = r.mean_height;
  j["straight_mean_height"] = r.straight_mean_height;
  j["latent_length"] = r.latent_length;
  j["tempo"] = r.tempo;
  const bool data_tempo = uses_data_tempo(o);
  nlohmann::json timing = data_tempo ? nlohmann::json("data")
                          : !o.segment_seconds.empty() ? nlohmann::json("seconds")
                          : o.duration > 0 ? nlohmann::json("duration")
                                           : nlohmann::json("frames");
  j["options"] = {{"source", source_name(o.source)},
                  {"path", path_kind_name(o.path)},
                  {"frames_per_segment", data_tempo || !o.segment_seconds.empty() || o.duration > 0
                                             ? nlohmann::json(nullptr)
                                             : nlohmann::json(o.frames_per_segment)},
                  {"tempo", data_tempo ? "data" : "fixed"},
                  {"timing", timing},
                  {"smooth", o.smooth},
                  {"foot_lock", o.foot_lock},
                  {"exact_timing", o.exact_timing}};
  if (!o.segment_seconds.empty()) j["options"]["seconds"] = o.segment_seconds;
  if (o.duration > 0) j["options"]["duration"] = o.duration;
  j["clamped_values"] = r.clamped_values;
  j["retiming"] = {{"speed_limit", r.speed_limit},
                   {"speed_limit_cm", r.speed_limit * cm},
                   {"turn_limit_deg_per_s", r.turn_limit},
                   {"segment_need_seconds", r.segment_need_seconds},
                   {"segment_seconds", r.segment_seconds},
                   {"segment_asked_seconds", r.segment_asked_seconds},
                   {"slowed", r.slowed},
                   {"over_range", r.over_range}};
  j["foot_lock"] = {{"enabled", r.foot_lock},
                    {"locked_frames", r.lock.locked_frames},
                    {"unreachable", r.lock.unreachable},
                    {"root_lift_max", r.lock.root_lift_max},
                    {"root_lift_max_cm", r.lock.root_lift_max * cm},
                    {"root_anchor_shift", r.root_anchor_shift},
                    {"root_anchor_shift_cm", r.root_anchor_shift * cm}};
  if (!std::isnan(r.height_floor)) {
    nlohmann::json spans = nlohmann::json::array();
    for (auto [a, b] : r.below_floor) spans.push_back({a, b});
    j["confident"] = {{"floor", r.height_floor}, {"min_height", r.min_path_height}, {"below_floor", spans}};
  }
  if (!r.dynamics.empty()) {
    nlohmann::json segs = nlohmann::json::array();
    for (const DynamicsSegment& d : r.dynamics)
      segs.push_back({{"steps", d.steps}, {"energy", d.energy}, {"chord_energy", d.chord_energy}});
    j["dynamics"] = {{"segments", segs}};
  }
  if (r.metrics) {
    j["metrics"] = motion::metrics_to_json(*r.metrics);
    j["metrics"]["reference_clips"] = r.reference_clips;
  }
  return j;
}

Image render_path_picture(const model::PoseModel& model, const SynthResult& r, int size, const std::string& title) {
  maps::LatentField field = maps::compute_latent_field(model, 100, 0.0);
  // Widen the box so a path leaving the training box stays visible.
  maps::LatentBox box = field.grid.box;
  for (Eigen::Index i = 0; i < r.path.rows(); ++i) {
    box.x0 = std::min(box.x0, r.path(i, 0));
    box.x1 = std::max(box.x1, r.path(i, 0));
    box.y0 = std::min(box.y0, r.path(i, 1));
    box.y1 = std::max(box.y1, r.path(i, 1));
  }
  if (box.x0 != field.grid.box.x0 || box.x1 != field.grid.box.x1 || box.y0 != field.grid.box.y0 ||
      box.y1 != field.grid.box.y1) {
    maps::Grid g{box, 100};
    field = maps::latent_field_from(g, model.height(g.points()));
  }
  maps::LatentPictureOptions o;
  o.size = size;
  o.title = title.empty() ? fmt::format("Synthesised path: {} frames, mean h {:.4g} (straight {:.4g})",
                                        r.path.rows(), r.mean_height, r.straight_mean_height)
                          : title;
  Image img = maps::render_latent_picture(model, field, o);
  const int scale = size >= 480 ? 2 : 1;
  const int th = Image::text_height(scale);
  maps::PlotFrame f{field.grid.box, 16 + Image::text_width("-0.00", scale) + 10, 20 + 2 * th, size, size};
  // Straight segments, dashed, for comparison.
  for (size_t k = 0; k + 1 < r.keys.size(); ++k) {
    Eigen::Vector2d a = r.keys[k].x, b = r.keys[k + 1].x;
    for (int d = 0; d < 40; d += 2) {
      Eigen::MatrixXd seg(2, 2);
      seg.row(0) = (a + (b - a) * (d / 40.0)).transpose();
      seg.row(1) = (a + (b - a) * ((d + 1) / 40.0)).transpose();
      f.draw_path(img, seg, Rgb{90, 90, 90}, 1.2);
    }
  }
  f.draw_path(img, r.path, Rgb{215, 48, 39}, 2.5);
  for (size_t k = 0; k < r.keys.size(); ++k) {
    f.draw_marker(img, r.keys[k].x, Rgb{215, 48, 39}, 7);
    Eigen::Vector2d p = f.to_pixel(r.keys[k].x);
    std::string label = std::to_string(k + 1);
    img.fill_rect(static_cast<int>(p.x()) + 9, static_cast<int>(p.y()) - th - 5,
                  static_cast<int>(p.x()) + 13 + Image::text_width(label, scale), static_cast<int>(p.y()) - 1,
                  Rgb{255, 255, 255});
    img.text(static_cast<int>(p.x()) + 11, static_cast<int>(p.y()) - th - 3, label, Rgb{34, 34, 34}, scale);
  }
  return img;
}

}  // namespace posemap::synth
