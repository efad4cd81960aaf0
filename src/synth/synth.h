// Motion synthesis (method.md §6): key points in latent space, joined by a
// path, sampled into frames, decoded into a BVH clip on the training skeleton
// at the training frame time.
//
//   key specs   x:X,Y               a latent point
//               frame:CLIP:INDEX    a training frame (maps::training_row)
//               query:LABELS[@RANK] the RANK-th (1-based, default 1) candidate of a
//                                   target-pose query (maps/query.h) with the
//                                   context's base, levels and threshold
//               pose:FILE.bvh:FRAME a pose, placed by the inverse mapping
//   paths       linear     straight segments (the paper)
//               spline     a natural cubic spline through the keys (C²)
//               confident  per segment a shortest path on the grid whose step
//                          cost grows as h(x) falls (cells below the height
//                          floor all but barred), smoothed, then one natural
//                          cubic spline through it and the keys (C²); the
//                          floor is checked densely along the curve
//               dynamics   per segment the latent points that follow the mean
//                          prediction of the model's GPDM dynamics from one key
//                          and arrive at the next (synth/dynamics_path.h), one
//                          C² spline through them and the keys
//   timing      frames_per_segment N, seconds per segment, a total duration,
//               or tempo from data; at any output frame time.  Every timing
//               spreads its frames evenly in the retimed time (method.md
//               §6.4): each step of the path lasts the training clips' time
//               for that latent distance, longer where the decoded joints or
//               the root's turn would outrun the training clips; the data
//               tempo takes that time as it is; the others, where they are
//               faster than it, are slowed to it unless exact_timing is set,
//               and say how far over it they were (SynthResult::over_range)
//   feet        contacts of the training rows (motion/metrics.h) carried to
//               each frame by kernel weights over the nearest training points
//               (and any foot the metrics' rule finds low and slow); the
//               root's travel taken from the feet in contact, then feet locked
//               while in contact and clamped to the floor by two-bone leg IK
//               (motion/leg_ik.h)
//
// Before the foot lock the frame at each key is f(key) exactly; the lock
// moves a key's legs only where a foot is locked or below the floor
// (SynthResult::key_change says how far).  With the continuous encoding the
// root travels by integrated velocity (Encoding::decode from `start`).
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "base/image.h"
#include "model/pose_model.h"
#include "maps/pose_maps.h"
#include "maps/map_spec.h"
#include "maps/query.h"
#include "motion/encoding.h"
#include "motion/leg_ik.h"
#include "motion/metrics.h"
#include "motion/skeleton.h"

namespace posemap::synth {

struct KeySpec {
  enum class Kind { Latent, Frame, Query, Pose } kind = Kind::Latent;
  std::string text;               // as given
  Eigen::Vector2d x{0, 0};        // Latent
  std::string clip;               // Frame
  int index = 0;                  // Frame: training frame of the clip; Pose: BVH frame
  maps::Labels labels{};          // Query
  int rank = 1;                   // Query
  std::string file;               // Pose
};
// Throws Error naming the spec and the accepted forms.
KeySpec parse_key_spec(std::string_view text);

// What query keys are answered against (the same options as `posemap query`).
struct QueryContext {
  maps::MapSpec maps;          // the maps the queries run on (maps/map_spec.h)
  maps::Threshold threshold;   // default none
  // An empty answer: use its nearest match (QueryAnswer::nearest) instead of
  // failing.  The key's description says so.
  bool nearest = false;
};

struct ResolvedKey {
  KeySpec spec;
  Eigen::Vector2d x{0, 0};
  std::string description;          // "walk frame 0", "query L1,... candidate 1 (h = ...)"
  std::optional<maps::QueryAnswer> answer;  // for query keys
};

// Resolves every key (maps for query keys are computed once per context).
// Throws Error for an empty query answer (with its diagnosis message) or a
// rank beyond the candidates.
std::vector<ResolvedKey> resolve_keys(const model::PoseModel& model, const std::vector<KeySpec>& keys,
                                      const QueryContext& context = {});

// Throws Error naming the first frame and channel of `clip` that is NaN or
// infinite: no such motion is returned (synthesize and the continuation
// check their output), so none reaches a BVH.
void check_frames_finite(const motion::Clip& clip);

// Throws Error unless the point is finite and at most one box width beyond
// the training points' latent box: far keys decode to extrapolated poses no
// clip holds (a key at 1e6 to the mean pose with h = −∞).  `what` names the
// key in the message.  check_latent_keys does it for every x: key.
void check_key_near_box(const maps::LatentBox& box, const Eigen::Vector2d& x, std::string_view what);
void check_latent_keys(const model::PoseModel& model, const std::vector<KeySpec>& keys);

// Where the output's poses come from (method.md §6.8):
//   Captured  the training clips' own frames, played along the latent path at
//             their captured timing with their own root motion, jumps between
//             clips hidden by inertialization (synth/captured.cpp); GP poses
//             only where no captured frame is near the path or a key asks
//             for a pose no frame has
//   Model     the GP mean f(x) along the path (the paper's method)
enum class Source { Captured, Model };
Source parse_source(std::string_view text);  // "captured" | "model"; throws Error
std::string source_name(Source source);

enum class PathKind { Linear, Spline, Confident, Dynamics };
// "linear" | "spline" | "confident" | "dynamics"; throws Error
PathKind parse_path_kind(std::string_view text);
std::string path_kind_name(PathKind kind);

// The defaults of synthesis, defined once: SynthOptions' members below,
// `posemap synth`'s options, POST /api/synth, the studio page (which reads
// GET /api/defaults), the demo and the Python module all take these
// (docs/architecture.md, "Defaults").
inline constexpr Source kDefaultSource = Source::Captured;
inline constexpr PathKind kDefaultPath = PathKind::Spline;  // C² through the keys: no corner at a key
inline constexpr double kDefaultBlendSeconds = 0.25;
inline constexpr int kDefaultFramesPerSegment = 30;          // used when the tempo is fixed
inline constexpr bool kDefaultTempoData = true;              // the training clips' own pace
inline constexpr double kDefaultContinueSeconds = 2.0;       // a continuation from one key

struct SynthOptions {
  Source source = kDefaultSource;
  // Captured source: how long a jump between captured frames is blended
  // (the inertialization's offset decays to zero over this time).
  double blend_seconds = kDefaultBlendSeconds;
  PathKind path = kDefaultPath;
  // The timing: segment_seconds, else duration, else frames_per_segment
  // (> 0: frames from one key to the next, not counting the start); none of
  // them given, or tempo_data set, is the training clips' own pace
  // (method.md §6.6, kDefaultTempoData): see uses_data_tempo().
  int frames_per_segment = 0;
  bool tempo_data = false;
  std::vector<double> segment_seconds;  // one value for every segment, or one per segment (overrides frames)
  double duration = 0.0;        // > 0: total seconds, split by latent length (overrides frames)
  double frame_time = 0.0;      // output frame time; 0: the model's (its training rows')
  bool smooth = false;          // linear: a C² spline through the keys (as PathKind::Spline); confident: smoother
  int grid = 100;               // grid of the confident path
  double confidence = 4.0;      // weight of the height term in the confident path's cost
  // Confident path: the height floor; NaN: the lower of the 10th percentile
  // of h at the training points and the lowest key's h, minus 5% of the
  // training points' h range.
  double min_height = std::numeric_limits<double>::quiet_NaN();
  bool foot_lock = true;        // lock feet in contact and clamp them to the floor
  // A fixed timing (frames, seconds or duration) that is faster than the
  // training clips' range on a segment is slowed to that segment's need
  // (SynthResult::slowed says where), unless this is set.
  bool exact_timing = false;
  motion::RootStart start;      // continuous encoding: where the root starts
};

// True when `o` plays at the training clips' pace: tempo_data, or no fixed
// timing given (the default).
bool uses_data_tempo(const SynthOptions& o);

// A dynamics path's segment: its steps (training row times before the
// retiming) and E of (M12) on it and on the chord with as many steps.
struct DynamicsSegment {
  int steps = 0;
  double energy = 0.0;
  double chord_energy = 0.0;
};

// Captured source: a jump from one captured frame to another (or into and
// out of a span of GP poses), at an output frame.
struct Transition {
  int frame = 0;              // output frame where the new source starts
  std::string from;           // "CLIP:INDEX" or "model"
  std::string to;
  double pose_cm = 0.0;       // mean joint distance of the two poses (pelvis at the origin, heading removed)
  double blend_seconds = 0.0; // the offset's decay (shorter before a key)
};

struct SynthResult {
  Source source = Source::Captured;
  std::vector<Transition> transitions;       // captured source
  std::vector<std::pair<int, int>> model_spans;  // captured source: output frames [a, b] of GP poses (no captured frame near)
  // Per key: how it was reached ("captured frame", "captured frame with the
  // asked levels", "nearest captured frame with the model's pose blended in
  // and out", "the model's pose"), its pose error in cm against the key's own
  // pose (motion::key_pose_error), and whether it is approximate (a query's
  // nearest match, or not reached at the asked pose).
  std::vector<std::string> key_reached;
  std::vector<double> key_error_cm;
  std::vector<bool> key_approximate;
  // Per segment: the captured time between the two keys' frames when both
  // are frames of one clip in order (else NaN), and the output's.
  std::vector<double> segment_captured_seconds;
  Eigen::MatrixXd path;          // frames × 2 latent points, one per output frame
  Eigen::VectorXd height;        // h(x) per frame
  std::vector<int> key_frames;   // frame index of each key
  motion::Clip clip;             // on the model's skeleton, model.frame_time()
  double mean_height = 0.0;      // mean h along the path (per frame)
  double straight_mean_height = 0.0;  // mean h along the straight segments, same keys, same sampling
  double latent_length = 0.0;    // total length of the path in latent units
  double tempo = 0.0;            // latent units per frame used (mean), for reporting
  std::vector<ResolvedKey> keys;
  // Confident path: the floor, the lowest h along the curve (checked at 16
  // points per frame), and the frame spans where h is below the floor.
  double height_floor = std::numeric_limits<double>::quiet_NaN();
  double min_path_height = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::pair<double, double>> below_floor;
  // Dynamics path: per segment.
  std::vector<DynamicsSegment> dynamics;
  // Feature values of f(x) outside the training rows' range (widened by 10%)
  // and clamped to it: the GP mean's overshoot between training points.
  long clamped_values = 0;
  // Retiming (method.md §6.4): the limits each step was held to, and per
  // segment the seconds they need against the seconds it was given.
  // over_range > 1: the timing asked for is that many times faster than the
  // training clips' range (the largest over the segments).
  double speed_limit = 0.0;                 // units/s (the training reconstruction's joint speed p99)
  double turn_limit = 0.0;                  // degrees/s
  std::vector<double> segment_need_seconds;
  std::vector<double> segment_seconds;       // as given (after any slowing)
  std::vector<double> segment_asked_seconds;  // as the timing asked
  std::vector<bool> slowed;                   // per segment: slowed to its need
  double over_range = 0.0;                    // of the timing asked
  // Foot lock (when on and the rig has legs).
  bool foot_lock = false;
  motion::FootLockReport lock;
  double root_anchor_shift = 0.0;        // largest root shift by anchoring it to the feet in contact (units)
  std::vector<double> key_change;        // per key: largest joint displacement by the lock (units)
  std::vector<bool> key_locked;          // per key: a foot was locked or clamped there
  // The output against the training clips it passes through as captured
  // (captured_clips; clips_along in synth/references.h) at the output frame
  // time (motion/metrics.h); empty for models without motion.
  std::optional<motion::MetricsReport> metrics;
  std::vector<std::string> reference_clips;  // the clips metrics compares with
};

// Throws Error for fewer than two keys, bad options, or q ≠ 2 with a
// confident path.
SynthResult synthesize(const model::PoseModel& model, const std::vector<ResolvedKey>& keys,
                       const SynthOptions& options = {});

// {"format": "posemap-synth", "version": 1, "frames", "frame_time", "path": [[x, y]...],
//  "height": [...], "keys": [{"spec", "x", "frame", "description", "lock_change", "lock_change_cm"}...],
//  "mean_height", "straight_mean_height", "latent_length", "tempo", "options": {...},
//  "retiming": {"speed_limit", "speed_limit_cm", "turn_limit_deg_per_s", "segment_need_seconds",
//  "segment_seconds", "segment_asked_seconds", "slowed", "over_range"}, "foot_lock": {...}, "confident": {"floor", "min_height",
//  "below_floor"}, "dynamics": {"segments": [{"steps", "energy", "chord_energy"}...]}, "metrics": {...}}.
nlohmann::json synth_to_json(const SynthResult& result, const SynthOptions& options);

// The latent picture with the path drawn over it (white-edged line, keys
// numbered), and the straight segments dashed for comparison when the path is
// not linear.
Image render_path_picture(const model::PoseModel& model, const SynthResult& result, int size = 560,
                          const std::string& title = {});

// The typical latent speed (units per frame) of the training clips near x:
// steps between successive training points of one clip, weighted by a
// Gaussian around x whose width is the kernel length scale γ^(−1/2) (falls
// back to the median step of all clips far from the data).
double latent_speed_near(const model::PoseModel& model, const Eigen::Vector2d& x);

// The model's reconstruction f(x_i) of its training rows, one clip per
// segment at the model's frame time: the reference the synthesised motion is
// measured against, and where foot contacts are detected.
std::vector<motion::Clip> training_reconstruction(const model::PoseModel& model);

// The training rows as captured (the features the GP was fitted to, not
// f(x_i)), one clip per segment at the model's frame time: what the motion
// metrics compare a synthesised motion with.
std::vector<motion::Clip> captured_clips(const model::PoseModel& model);

// The frame time of the clips the model was trained on (the rows' frame time
// over the subsampling step).
double source_frame_time(const model::PoseModel& model);

}  // namespace posemap::synth
