// Motion quality figures (issue 10): joint speed, root turn rate, foot
// contacts, foot slide while in contact, floor penetration, bone-length drift
// and jerk, for any clip, and the same figures of reference clips resampled to
// the clip's frame time.
//
// Everything is measured on world joint positions (fk.h).  What the figures
// need to know about a rig is found from its geometry, not its joint names:
//   root        the first joint whose channels move, then down while its one
//               child (End Sites aside) has moving position channels too
//   up axis     the axis of the largest mean extent of the body over the frames
//   legs        the two End Sites lowest on average; on the chain above each,
//               ankle, knee and hip are the joints where the two longest
//               consecutive bones (thigh + shin) meet
//   floor       per clip: each reference's lowest foot point; the clip's own,
//               but not below the lowest reference floor
//   cm          a figure 170 cm tall whose thigh + shin is 0.491 of its height
//               (Drillis & Contini's segment proportions): cm per file unit
//               = 83.5 / (thigh + shin)
//   contact     a foot's lowest point within 0.1 × leg length of the floor and
//               its slowest point moving under 2 leg lengths per second
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

#include "motion/skeleton.h"

namespace posemap::motion {

struct LegChain {
  int hip = -1, knee = -1, ankle = -1;
  std::vector<int> foot;  // the ankle and every joint below it (toes, End Sites)
};

struct Figure {
  int up_axis = 1;
  int root = 0;                 // the top-most joint whose channels move (Bandai: Hips)
  std::vector<LegChain> legs;   // 0 or 2
  double leg_length = 0.0;      // thigh + shin, file units (mean of the legs)
  double cm_per_unit = 1.0;     // see above; 1 when no legs were found
};

// The figure of a skeleton, from the frames of some clips on it (at least one).
// Throws Error when the clips are empty.
Figure analyse_figure(const std::vector<const Clip*>& clips);

// World joint positions and the root's world rotation per frame.
struct Track {
  double frame_time = 1.0 / 30.0;
  std::vector<std::vector<Eigen::Vector3d>> position;  // [frame][joint]
  std::vector<Eigen::Matrix3d> root_rotation;           // [frame], of Figure::root
  int frames() const { return static_cast<int>(position.size()); }
};
Track make_track(const Clip& clip, int root);
// The track at another frame time: positions linearly interpolated, the root
// rotation by slerp.
Track resample_track(const Track& track, double frame_time);

// The lowest foot point over the track (file units along the up axis).
double lowest_foot_point(const Track& track, const Figure& figure);

// contact[leg][frame] by the rule above.
std::vector<std::vector<bool>> detect_contacts(const Track& track, const Figure& figure, double floor);

struct MotionMetrics {
  int frames = 0;
  double frame_time = 0.0;
  double joint_speed_max = 0, joint_speed_p99 = 0;  // units/s
  double root_turn_max = 0;                         // degrees per frame
  double root_turn_rate_max = 0;                    // degrees per second
  std::vector<double> contact_fraction;             // per leg
  int contact_frames = 0;                           // frames with at least one foot down
  double slide_mean = 0, slide_p95 = 0;             // units/s, while in contact
  double penetration_max = 0;                       // units below the floor (≥ 0)
  double bone_drift_max = 0;                        // units, vs the rest lengths
  double jerk_mean = 0, jerk_p99 = 0;               // units/s³
};

struct MetricsOptions {
  std::optional<double> floor;  // one floor for the clip and every reference (default: per clip, above)
};

// Figures of each clip; with references their figures at the clip's frame
// time (pooled over the references).  The figure (legs, up axis) comes from
// the references when given, else from the clip.
struct MetricsReport {
  Figure figure;
  double floor = 0.0;                  // the clip's
  std::vector<double> reference_floors;  // one per reference
  MotionMetrics clip;
  std::optional<MotionMetrics> reference;
};
// Bone lengths per joint (distance to the parent; 0 for roots), medians over
// the tracks' frames: the rest lengths bone drift is measured against.
std::vector<double> bone_lengths(const std::vector<Track>& tracks, int joints, const Skeleton& skeleton);
// Several tracks at one frame time, pooled (percentiles over all samples).
MotionMetrics measure_tracks(const std::vector<Track>& tracks, const Skeleton& skeleton, const Figure& figure,
                             double floor, const std::vector<double>& rest_lengths);
// The same with a floor per track.
MotionMetrics measure_tracks(const std::vector<Track>& tracks, const Skeleton& skeleton, const Figure& figure,
                             const std::vector<double>& floors, const std::vector<double>& rest_lengths);
MetricsReport compare_motion(const Clip& clip, const std::vector<Clip>& references, const MetricsOptions& options = {});

// {"frames", "frame_time", "units": {"cm_per_unit", "assumption"}, "floor",
//  "reference_floors"?, "up_axis", "leg_length",
//  "figures": {NAME: {"value", "cm"?, "reference"?, "ratio"?}}, "reference_frames"?}
nlohmann::json metrics_to_json(const MetricsReport& report);
// A table for the terminal.
std::string metrics_table(const MetricsReport& report);

}  // namespace posemap::motion
