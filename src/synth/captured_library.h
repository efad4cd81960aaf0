// The captured frames of a model as synthesis from captured frames plays
// them (method.md §6.8): the frames on the continuous encoding, on one floor,
// their poses, velocities and contacts, a latent index, and the graph of
// frames and jumps the routes run on.  Internal to src/synth.
#pragma once

#include <Eigen/Core>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <queue>
#include <string>
#include <vector>

#include "model/pose_model.h"
#include "motion/dataset.h"
#include "motion/encoding.h"
#include "motion/fk_runtime.h"
#include "motion/metrics.h"
#include "synth/path_tools.h"

namespace posemap::synth::detail {

// The prices of eq. (C1) and the blend of eq. (C2).
inline constexpr int kNeighbours = 12;       // jump candidates per frame
inline constexpr double kJumpPrice = 2.0;    // seconds' worth, per jump
inline constexpr double kPoseWeight = 8.0;   // per leg length of mean joint distance
inline constexpr double kVelocityWeight = 0.08;  // per leg length per second of mean joint velocity difference
inline constexpr double kContactWeight = 0.3;    // per leg whose contact differs
inline constexpr double kJumpPoseLimit = 0.6;   // leg lengths of mean joint distance: beyond, no jump
inline constexpr double kBlendSpeed = 0.5;       // leg lengths per second: a larger offset blends longer
inline constexpr double kTimeWeight = 0.1;       // per second played on the path
inline constexpr double kGuideWeight = 0.3;      // per second played one corridor width off the path
inline constexpr double kGuideCap = 4.0;         // corridor widths: farther costs no more
inline constexpr double kSkipWeight = 1.0;       // per second of a clip skipped by a jump forward in it
inline constexpr double kInf = std::numeric_limits<double>::infinity();

// Nearest training points in 2-D latent space: a uniform grid of cells.
class LatentIndex {
 public:
  explicit LatentIndex(const Eigen::MatrixXd& X) : X_(X) {
    const Eigen::Index n = X.rows();
    x0_ = X.col(0).minCoeff();
    y0_ = X.col(1).minCoeff();
    const double w = std::max(X.col(0).maxCoeff() - x0_, 1e-9), h = std::max(X.col(1).maxCoeff() - y0_, 1e-9);
    cell_ = std::max(std::sqrt(w * h * 2.0 / static_cast<double>(std::max<Eigen::Index>(n, 1))), 1e-9);
    nx_ = static_cast<int>(w / cell_) + 1;
    ny_ = static_cast<int>(h / cell_) + 1;
    start_.assign(static_cast<size_t>(nx_ * ny_ + 1), 0);
    std::vector<int> c(static_cast<size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) {
      c[static_cast<size_t>(i)] = cell_of(X.row(i).head<2>().transpose());
      ++start_[static_cast<size_t>(c[static_cast<size_t>(i)] + 1)];
    }
    for (size_t k = 1; k < start_.size(); ++k) start_[k] += start_[k - 1];
    items_.resize(static_cast<size_t>(n));
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (Eigen::Index i = 0; i < n; ++i) items_[static_cast<size_t>(fill[static_cast<size_t>(c[static_cast<size_t>(i)])]++)] = static_cast<int>(i);
  }

  // The k nearest rows to p that `ok` accepts, nearest first.
  std::vector<std::pair<double, int>> nearest(const Eigen::Vector2d& p, int k, const std::function<bool(int)>& ok) const {
    const int cx = std::clamp(static_cast<int>(std::floor((p.x() - x0_) / cell_)), 0, nx_ - 1);
    const int cy = std::clamp(static_cast<int>(std::floor((p.y() - y0_) / cell_)), 0, ny_ - 1);
    // Distance from p to its (clamped) cell: rings beyond R are at least R·cell − out away.
    const double ox = std::max({x0_ + cx * cell_ - p.x(), p.x() - (x0_ + (cx + 1) * cell_), 0.0});
    const double oy = std::max({y0_ + cy * cell_ - p.y(), p.y() - (y0_ + (cy + 1) * cell_), 0.0});
    const double out = std::hypot(ox, oy);
    std::priority_queue<std::pair<double, int>> best;  // largest on top
    const int rings = std::max(nx_, ny_);
    for (int R = 0; R <= rings; ++R) {
      for (int gy = cy - R; gy <= cy + R; ++gy) {
        if (gy < 0 || gy >= ny_) continue;
        for (int gx = cx - R; gx <= cx + R; ++gx) {
          if (gx < 0 || gx >= nx_) continue;
          if (std::max(std::abs(gx - cx), std::abs(gy - cy)) != R) continue;
          const int c = gy * nx_ + gx;
          for (int q = start_[static_cast<size_t>(c)]; q < start_[static_cast<size_t>(c + 1)]; ++q) {
            const int i = items_[static_cast<size_t>(q)];
            if (!ok(i)) continue;
            const double d = (X_.row(i).head<2>().transpose() - p).norm();
            if (static_cast<int>(best.size()) < k) best.push({d, i});
            else if (d < best.top().first) {
              best.pop();
              best.push({d, i});
            }
          }
        }
      }
      if (static_cast<int>(best.size()) == k && best.top().first <= R * cell_ - out) break;
    }
    std::vector<std::pair<double, int>> v;
    while (!best.empty()) {
      v.push_back(best.top());
      best.pop();
    }
    std::reverse(v.begin(), v.end());
    return v;
  }

 private:
  int cell_of(const Eigen::Vector2d& p) const {
    const int gx = std::clamp(static_cast<int>((p.x() - x0_) / cell_), 0, nx_ - 1);
    const int gy = std::clamp(static_cast<int>((p.y() - y0_) / cell_), 0, ny_ - 1);
    return gy * nx_ + gx;
  }
  const Eigen::MatrixXd& X_;
  double x0_ = 0, y0_ = 0, cell_ = 1;
  int nx_ = 1, ny_ = 1;
  std::vector<int> start_, items_;
};

// The captured frames of a model, as the synthesis plays them.
struct Library {
  const model::PoseModel& model;
  int n = 0;
  double dt = 0;                 // the rows' frame time
  std::vector<int> seg, seg_end;  // per row: its clip and the clip's last row
  motion::Dataset cap;           // the captured channel rows
  motion::Encoding enc;          // continuous, fitted on them
  Eigen::MatrixXd C;             // n × Dc features of enc
  std::vector<bool> velocity;    // per feature of enc: a root velocity (root.v*, root.yaw_rate)
  Eigen::MatrixXd P, V;          // n × 3J normalised joint positions and their velocities (per second)
  std::vector<std::vector<bool>> contact;  // [leg][row]
  motion::Figure figure;
  double leg = 1.0;
  std::vector<motion::Clip> clips;  // one per training clip
  std::unique_ptr<LatentIndex> index;
  motion::CompiledSkeleton fk;
  double floor = 0.0;  // the one floor every clip stands on after level_floors()
  Eigen::Index height_col = -1;  // root.height in C, if the rig has a moving root

  // Clips of a library can be captured over floors centimetres apart (CMU
  // 01_14's is 7 cm below 02_01's): a route from one to the other would step
  // down a ledge.  Each clip's root height is shifted so that its floor (the
  // 5th percentile of its frames' lowest foot point) is the clips' median
  // floor, and the clips are decoded again from the shifted features.
  void level_floors() {
    const std::vector<std::string> names = enc.feature_names();
    const auto it = std::find(names.begin(), names.end(), "root.height");
    if (it != names.end()) height_col = it - names.begin();
    if (figure.legs.empty()) return;
    std::vector<double> floors;
    for (const motion::Clip& c : clips) {
      motion::Track t = motion::make_track(c, figure.root);
      std::vector<double> low;
      for (const auto& p : t.position) low.push_back(motion::lowest_foot_point(p, figure));
      std::nth_element(low.begin(), low.begin() + static_cast<long>(low.size() / 20), low.end());
      floors.push_back(low[low.size() / 20]);
    }
    std::vector<double> sorted = floors;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
    floor = sorted[sorted.size() / 2];
    if (height_col < 0) return;  // no root height to shift: the clips keep their own floors
    const Eigen::Index h = height_col;
    for (size_t s = 0; s < clips.size(); ++s) {
      const motion::Segment& g = cap.segments[s];
      C.col(h).segment(g.first_row, g.rows).array() += floor - floors[s];
      clips[s].frames = enc.decode(C.middleRows(g.first_row, g.rows));
      cap.frames.middleRows(g.first_row, g.rows) = clips[s].frames;
    }
  }

  explicit Library(const model::PoseModel& m) : model(m), fk(m.skeleton()) {
    const Eigen::MatrixXd F = model.training_features();
    n = static_cast<int>(F.rows());
    dt = model.frame_time();
    cap.skeleton = model.skeleton();
    cap.frame_time = dt;
    cap.segments = model.segments();
    cap.frames.resize(n, model.skeleton().channel_count);
    seg.assign(static_cast<size_t>(n), 0);
    seg_end.assign(static_cast<size_t>(n), 0);
    for (size_t s = 0; s < cap.segments.size(); ++s) {
      const motion::Segment& g = cap.segments[s];
      cap.frames.middleRows(g.first_row, g.rows) = model.encoding().decode(F.middleRows(g.first_row, g.rows));
      for (int i = g.first_row; i < g.first_row + g.rows; ++i) {
        seg[static_cast<size_t>(i)] = static_cast<int>(s);
        seg_end[static_cast<size_t>(i)] = g.first_row + g.rows - 1;
      }
      motion::Clip c;
      c.name = g.name;
      c.skeleton = cap.skeleton;
      c.frame_time = dt;
      c.frames = cap.frames.middleRows(g.first_row, g.rows);
      clips.push_back(std::move(c));
    }
    enc = motion::Encoding::fit(motion::EncodingKind::Continuous, cap);
    C = enc.encode(cap);
    for (const std::string& name : enc.feature_names())
      velocity.push_back(name.starts_with("root.v") || name == "root.yaw_rate");
    const int J = fk.joint_count();
    P.resize(n, 3 * J);
    fk.normalized_rows(cap.frames, 0, n, false, P);
    V = Eigen::MatrixXd::Zero(n, 3 * J);
    for (int i = 0; i < n; ++i) {
      const int first = cap.segments[static_cast<size_t>(seg[static_cast<size_t>(i)])].first_row;
      if (has_next(i)) V.row(i) = (P.row(i + 1) - P.row(i)) / dt;
      else if (i > first) V.row(i) = (P.row(i) - P.row(i - 1)) / dt;
    }
    std::vector<const motion::Clip*> ptr;
    for (const auto& c : clips) ptr.push_back(&c);
    figure = motion::analyse_figure(ptr);
    leg = figure.leg_length > 0 ? figure.leg_length : 1.0;
    level_floors();
    contact.assign(figure.legs.size(), std::vector<bool>(static_cast<size_t>(n), false));
    for (size_t s = 0; s < clips.size(); ++s) {
      motion::Track t = motion::make_track(clips[s], figure.root);
      auto c = motion::detect_contacts(t, figure, floor);
      for (size_t l = 0; l < c.size(); ++l)
        for (size_t f = 0; f < c[l].size(); ++f) contact[l][static_cast<size_t>(cap.segments[s].first_row) + f] = c[l][f];
    }
    index = std::make_unique<LatentIndex>(model.latent());
  }

  Eigen::Vector2d x(int row) const { return model.latent().row(row).head<2>().transpose(); }
  bool has_next(int row) const { return row < seg_end[static_cast<size_t>(row)]; }
  std::string name(int row) const {
    const motion::Segment& g = cap.segments[static_cast<size_t>(seg[static_cast<size_t>(row)])];
    return fmt::format("{}:{}", g.name, row - g.first_row);
  }
  // Mean joint distance of two rows' poses (pelvis at the origin, heading removed), file units.
  // The root's height over the floor counts too (every joint moves with it):
  // a frame standing on a ledge is far from one on the floor.
  double pose_distance(int a, int b) const {
    double s = 0;
    const Eigen::Index J = P.cols() / 3;
    for (Eigen::Index k = 0; k < J; ++k) s += (P.block(a, 3 * k, 1, 3) - P.block(b, 3 * k, 1, 3)).norm();
    return s / static_cast<double>(J) + (height_col >= 0 ? std::abs(C(a, height_col) - C(b, height_col)) : 0.0);
  }
  double velocity_distance(int a, int b) const {
    double s = 0;
    const Eigen::Index J = V.cols() / 3;
    for (Eigen::Index k = 0; k < J; ++k) s += (V.block(a, 3 * k, 1, 3) - V.block(b, 3 * k, 1, 3)).norm();
    return s / static_cast<double>(J);
  }
  // The price of showing b where a was due (eq. (C1)), or +inf where the poses are too far apart.
  double mismatch(int a, int b) const {
    const double pd = pose_distance(a, b) / leg;
    if (pd > kJumpPoseLimit) return kInf;
    double m = kPoseWeight * pd + kVelocityWeight * velocity_distance(a, b) / leg;
    for (const auto& c : contact) m += c[static_cast<size_t>(a)] != c[static_cast<size_t>(b)] ? kContactWeight : 0.0;
    return m;
  }
  // Features of channel rows on enc (one clip; velocities from their differences).
  Eigen::MatrixXd features_of(const motion::FrameMatrix& frames) const {
    motion::Dataset d;
    d.skeleton = cap.skeleton;
    d.frame_time = dt;
    d.frames = frames;
    d.segments = {motion::Segment{"gp", 0, static_cast<int>(frames.rows()), 0, 1}};
    return enc.encode(d);
  }
};
// Jump candidates of every row: after row u, show j instead of u's next frame.
struct Jump {
  int to = 0;
  double price = 0;
};


// Per row u: the jumps after it (show `to` instead of u's next frame).
std::vector<std::vector<Jump>> jump_lists(const Library& lib);

// Distance of every training point to a polyline (resampled to 128 pieces).
std::vector<double> guide_distance(const Library& lib, const Polyline& guide);

// The cheapest route from row a to row b (rows, a first) over clip edges
// costing node_cost of the row entered and jumps costing their price too (dearer
// within `lead` rows before b); empty when b cannot be reached.  `reached`:
// every row's cost from a.
std::vector<int> route(const Library& lib, const std::vector<std::vector<Jump>>& jumps, const std::vector<double>& node_cost,
                       int a, int b, int lead, std::vector<double>* reached = nullptr);

// The rows from which b can be reached.
std::vector<bool> reaching(const Library& lib, const std::vector<std::vector<Jump>>& jumps, int b);

}  // namespace posemap::synth::detail
