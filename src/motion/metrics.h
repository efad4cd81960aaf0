// Motion quality figures: joint speed, root turn rate, foot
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
//
// Motion quality figures (added to the above; cm by cm_per_unit, so on a rig
// without legs a "cm" is a file unit).  A step is a pair of consecutive
// frames f → f+1, dt the frame time; "horizontal" is the ground plane (the up
// axis dropped).  Percentiles are the existing ones: the value of rank
// floor(p · (n − 1)) among the n sorted samples (no interpolation), pooled
// over the references' samples.
//   fastest-joint speed   per step, max over every joint and End Site of
//               |p_j(f+1) − p_j(f)| / dt: one figure per step, not one per
//               joint and step; its p99 and max over the steps
//   pops        the steps whose fastest-joint speed exceeds the references'
//               99.9th percentile of it (pooled over the references; without
//               references the clip's own), taken by nearest rank, the
//               ⌈0.999 n⌉-th smallest, so at most 0.1 % of the steps it comes
//               from exceed it: count and share of the clip's steps, and the
//               references' own share against the same threshold
//   straight knees        share of frames in which either knee's angle,
//               between knee → hip and knee → ankle, is at least 178° (180° =
//               straight)
//   lowest point          of a foot at a frame: the LegChain::foot joint
//               lowest along the up axis there, and its height above the floor
//   slide, "height"       a foot is in contact at a frame when its lowest
//               point is less than 3 cm above the floor (or below it)
//   slide, "height+speed" the same and the lowest point's horizontal speed
//               under 50 cm/s, that speed by central difference of that joint
//               (|p_j(f+1) − p_j(f−1)| / 2dt, one-sided at the ends)
//               Under either rule, a step in which a foot is in contact at both
//               ends slides by the horizontal displacement, over the step, of
//               the joint lowest at its first frame, / dt: mean and p95 over
//               such steps of both feet (slide_mean / slide_p95 keep the rule
//               above).  A "height+speed" slide can exceed 50 cm/s: the speed
//               that admits a frame is a central difference, and the joint
//               lowest at f + 1 need not be the one lowest at f
//   levitation  the longest run of consecutive frames in which both feet's
//               lowest points are more than 5 cm above the floor, k frames
//               counting k · dt seconds; over references the longest of any
//               one reference (runs do not join across clips)
//   root travel the sum over steps of Figure::root's horizontal displacement
//               (file units, cm), and travel / duration, a clip's duration
//               being (frames − 1) · dt; over references, total travel over
//               total duration
//   key pose error        see key_pose_error below
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <limits>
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

// The lowest foot point over the track (file units along the up axis), and
// of one pose's world positions (+infinity without feet).
double lowest_foot_point(const Track& track, const Figure& figure);
inline double lowest_foot_point(const std::vector<Eigen::Vector3d>& position, const Figure& figure) {
  double lo = std::numeric_limits<double>::infinity();
  for (const auto& l : figure.legs)
    for (int j : l.foot) lo = std::min(lo, position[static_cast<size_t>(j)][figure.up_axis]);
  return lo;
}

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
  // The quality figures defined at the top (0 where there is nothing to
  // measure: no legs, no steps).
  double fastest_speed_p99 = 0, fastest_speed_max = 0;  // units/s, per step max over joints
  int steps = 0;                                        // frame steps (over the tracks)
  int pops = 0;                                         // steps over pop_threshold
  double pop_share = 0;                                 // pops / steps
  double pop_threshold = 0;                             // units/s; in a report the references'
  double straight_knee_share = 0;                       // of frames
  double slide_height_mean = 0, slide_height_p95 = 0;              // units/s, rule "height"
  double slide_height_speed_mean = 0, slide_height_speed_p95 = 0;  // units/s, rule "height+speed"
  double levitation_max = 0;                            // seconds
  double root_travel = 0;                               // units, horizontal path of Figure::root
  double root_travel_speed = 0;                         // units/s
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
// The clip's pops are counted against the references' pop threshold (their
// own 99.9th percentile when there are no references).
MetricsReport compare_motion(const Clip& clip, const std::vector<Clip>& references, const MetricsOptions& options = {});

// The fastest-joint speed of each step of a track (frames − 1 values).
std::vector<double> fastest_joint_speeds(const Track& track);
// The pop threshold of some fastest-joint speeds: their 99.9th percentile by
// nearest rank (above); 0 when empty.
double pop_threshold(const std::vector<double>& fastest_speeds);

// The heading of a root's world rotation R, in radians about the up axis:
// with the ground axes a = (up + 1) mod 3 and b = (up + 2) mod 3 (for Y up,
// a = Z and b = X), the direction atan2(v_b, v_a) of v = R e_a, the root's
// local a axis, projected on the ground plane.  Where that projection is
// shorter than 1e-6 (the axis points along up), R e_b's direction minus 90°.
// Rotating a pose by θ about the up axis adds θ to its heading.
double root_heading(const Eigen::Matrix3d& rotation, int up_axis);
// The largest distance (file units) between the joints of pose frame_a of a
// and pose frame_b of b, Figure::root and every joint below it (End Sites
// included), each pose with its root put at the origin and b turned about
// the up axis by heading(a) − heading(b) (root_heading of the root's world
// rotation), so travel and facing do not count.  Both clips on the same
// skeleton; throws Error otherwise or for a frame out of range.
double key_pose_error(const Clip& a, int frame_a, const Clip& b, int frame_b, const Figure& figure);

// {"frames", "frame_time", "units": {"cm_per_unit", "assumption"}, "floor",
//  "reference_floors"?, "up_axis", "leg_length",
//  "figures": {NAME: {"value", "cm"?, "reference"?, "reference_cm"?, "ratio"?}},
//  "reference_frames"?}; ratio is null where the reference is 0.  NAMEs
//  besides the older ones: fastest_speed_p99, fastest_speed_max, pop_share,
//  straight_knee_share, slide_height_mean, slide_height_p95,
//  slide_height_speed_mean, slide_height_speed_p95, levitation_max (s),
//  root_travel, root_travel_speed, and pops {"value" (count), "steps",
//  "threshold", "threshold_cm", "reference" (count), "reference_steps",
//  "ratio" (of the counts)}.
nlohmann::json metrics_to_json(const MetricsReport& report);
// A table for the terminal.
std::string metrics_table(const MetricsReport& report);

}  // namespace posemap::motion
