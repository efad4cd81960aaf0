// The training clips' feet as the synthesis uses them (synth.cpp): their
// contacts carried to latent points, the floor, and the retiming limits.
// Internal to src/synth.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "model/pose_model.h"
#include "motion/metrics.h"
#include "synth/synth.h"

namespace posemap::synth::detail {

// The 99th percentile of the per-step fastest-joint speed over `clips`
// (units/s; infinity where they have no step or it is 0).
inline double fastest_joint_p99(const std::vector<motion::Clip>& clips, int root) {
  std::vector<double> fastest;
  for (const motion::Clip& c : clips) {
    const std::vector<double> f = motion::fastest_joint_speeds(motion::make_track(c, root));
    fastest.insert(fastest.end(), f.begin(), f.end());
  }
  if (fastest.empty()) return std::numeric_limits<double>::infinity();
  const auto k = static_cast<long>(0.99 * static_cast<double>(fastest.size() - 1));
  std::nth_element(fastest.begin(), fastest.begin() + k, fastest.end());
  return fastest[static_cast<size_t>(k)] > 0 ? fastest[static_cast<size_t>(k)] : std::numeric_limits<double>::infinity();
}

// Foot contacts of the training rows, carried to latent points by kernel
// weights (eq. (3) without α): p_l(x) = Σ w_i c_il / Σ w_i.
struct TrainingFeet {
  motion::Figure figure;
  double floor = 0.0;
  std::vector<Eigen::VectorXd> contact;  // per leg, per training row: 0 or 1
  std::vector<motion::Clip> clips;
  std::vector<motion::Clip> captured;  // captured_clips(model): the references
  // The retiming limits (method.md §6.4): the reconstruction's joint speed
  // p95 (units/s) and 0.9 × its largest root turn rate (degrees/s).
  double speed_limit = std::numeric_limits<double>::infinity();
  double turn_limit = std::numeric_limits<double>::infinity();

  // Contacts along latent points whose decoded poses are `pre`: a leg is in
  // contact where the kernel-weighted contact of the training rows exceeds
  // 1/2 and its foot is within 0.15 leg lengths of the floor.
  // With `detected`, a foot the metrics' own rule finds in contact on `pre`
  // (low and slow, motion/metrics.h) counts too, so no foot slides where the
  // figures look for contact.
  std::vector<std::vector<bool>> contacts_at(const model::PoseModel& model, const std::vector<Eigen::Vector2d>& points,
                                             const motion::Track& pre, bool detected = false) const {
    std::vector<std::vector<bool>> seen;
    if (detected) seen = motion::detect_contacts(pre, figure, floor);
    const Eigen::MatrixXd& X = model.latent();
    const double g = model.gp().gamma();
    std::vector<std::vector<bool>> c(figure.legs.size(), std::vector<bool>(points.size(), false));
    for (size_t f = 0; f < points.size(); ++f) {
      Eigen::VectorXd w = ((X.rowwise() - points[f].transpose()).rowwise().squaredNorm() * (-0.5 * g)).array().exp();
      double sw = w.sum();
      if (!(sw > 1e-12)) continue;
      for (size_t l = 0; l < c.size(); ++l) {
        double p = w.dot(contact[l]) / sw;
        double low = std::numeric_limits<double>::infinity();
        for (int j : figure.legs[l].foot) low = std::min(low, pre.position[f][static_cast<size_t>(j)][figure.up_axis]);
        c[l][f] = (p > 0.5 || (detected && seen[l][f])) && low - floor < 0.15 * figure.leg_length;
      }
    }
    return c;
  }

  explicit TrainingFeet(const model::PoseModel& model)
      : clips(training_reconstruction(model)), captured(captured_clips(model)) {
    std::vector<const motion::Clip*> ptr;
    for (const auto& c : clips) ptr.push_back(&c);
    figure = motion::analyse_figure(ptr);
    std::vector<motion::Track> tracks;
    // The floor: the 2nd percentile of the frames' lowest foot points, not
    // the lowest: where the GP fits its rows loosely the reconstruction's
    // feet dip below the captured floor now and then.
    std::vector<double> lows;
    for (const auto& c : clips) {
      tracks.push_back(motion::make_track(c, figure.root));
      for (const auto& p : tracks.back().position) {
        const double lo = motion::lowest_foot_point(p, figure);
        if (std::isfinite(lo)) lows.push_back(lo);
      }
    }
    floor = 0.0;
    if (!lows.empty()) {
      auto k = static_cast<size_t>(0.02 * static_cast<double>(lows.size() - 1));
      std::nth_element(lows.begin(), lows.begin() + static_cast<long>(k), lows.end());
      floor = lows[k];
    }
    contact.assign(figure.legs.size(), Eigen::VectorXd::Zero(model.latent().rows()));
    for (size_t s = 0; s < clips.size(); ++s) {
      auto c = motion::detect_contacts(tracks[s], figure, floor);
      for (size_t l = 0; l < c.size(); ++l)
        for (size_t f = 0; f < c[l].size(); ++f)
          contact[l](model.segments()[s].first_row + static_cast<int>(f)) = c[l][f] ? 1.0 : 0.0;
    }
    std::vector<motion::Track> moving;
    for (const auto& t : tracks)
      if (t.frames() > 1) moving.push_back(t);
    if (!moving.empty()) {
      const motion::Skeleton& sk = model.skeleton();
      motion::MotionMetrics m = motion::measure_tracks(
          moving, sk, figure, floor, motion::bone_lengths(moving, static_cast<int>(sk.joints.size()), sk));
      // p95 rather than p99: where the GP fits its rows loosely (repeated
      // poses at different heights, as in the ladder sample) the
      // reconstruction's fastest frames are faster than the capture.
      std::vector<double> v;
      for (const auto& t : moving)
        for (int f = 0; f + 1 < t.frames(); ++f)
          for (size_t j = 0; j < t.position[static_cast<size_t>(f)].size(); ++j)
            v.push_back((t.position[static_cast<size_t>(f + 1)][j] - t.position[static_cast<size_t>(f)][j]).norm() / t.frame_time);
      std::nth_element(v.begin(), v.begin() + static_cast<long>(0.95 * static_cast<double>(v.size() - 1)), v.end());
      double p95 = v[static_cast<size_t>(0.95 * static_cast<double>(v.size() - 1))];
      if (p95 > 0) speed_limit = p95;
      // Timing from the captures, not the reconstruction: the
      // retiming holds each step's fastest joint, so its limit is the p99 of
      // the captured frames' fastest joint per step, where that is lower.
      speed_limit = std::min(speed_limit, fastest_joint_p99(captured, figure.root));
      if (m.root_turn_rate_max > 0) turn_limit = 0.9 * m.root_turn_rate_max;
    }
  }
};

}  // namespace posemap::synth::detail
