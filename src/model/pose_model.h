// A trained pose model: everything needed to use an SGPLVM on motion without
// the training clips (skeleton, encoding state, latent points, segments, GP
// parameters and scales).  Built once by training, then immutable; the maps,
// synthesis and application layers use only this interface.  It is the
// model layer: above gp/ (any LatentGp) and motion/ (skeleton, encoding).
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include <memory>
#include <mutex>

#include "gp/latent_gp.h"
#include "gp/sgplvm.h"
#include "gp/train.h"
#include "gp/train_estimate.h"
#include "motion/dataset.h"
#include "motion/encoding.h"
#include "motion/fk_runtime.h"
#include "motion/skeleton.h"

namespace posemap::model {

using gp::LatentGp;
using gp::ModelChoice;
using gp::SgplvmOptions;
using gp::Sgplvm;
using gp::TrainOptions;
using gp::TrainReport;

class PoseModel {
 public:
  // The GP is held through LatentGp (dense or sparse), shared and immutable.
  PoseModel(motion::Skeleton skeleton, double frame_time, std::vector<motion::Segment> segments,
            motion::Encoding encoding, std::shared_ptr<const LatentGp> gp);
  PoseModel(motion::Skeleton skeleton, double frame_time, std::vector<motion::Segment> segments,
            motion::Encoding encoding, Sgplvm gp);
  // A model of a plain numeric matrix (`posemap train --matrix`): no skeleton
  // and no encoding; features are the matrix columns.  pose_channels() then
  // throws Error.
  static PoseModel matrix_model(std::vector<motion::Segment> segments, std::shared_ptr<const LatentGp> gp);
  static PoseModel matrix_model(std::vector<motion::Segment> segments, Sgplvm gp);
  bool has_motion() const { return has_motion_; }
  // Throws Error saying `what` needs a model trained on motion (BVH clips).
  void require_motion(const std::string& what) const;

  // Free-form facts about the training run (optimiser, objective, time),
  // stored in the file under "training".
  const nlohmann::json& training_info() const { return training_; }
  void set_training_info(nlohmann::json info) { training_ = std::move(info); }

  const motion::Skeleton& skeleton() const { return skeleton_; }
  double frame_time() const { return frame_time_; }
  const std::vector<motion::Segment>& segments() const { return segments_; }
  const motion::Encoding& encoding() const { return encoding_; }
  const LatentGp& gp() const { return *gp_; }
  std::shared_ptr<const LatentGp> gp_shared() const { return gp_; }
  const Eigen::MatrixXd& latent() const { return gp_->latent(); }  // N × q training points
  int latent_dim() const { return static_cast<int>(latent().cols()); }

  // f(x) in feature space (M × D, mean added back) and σ²(x) (M), eqs. (6)-(8).
  void predict(const Eigen::MatrixXd& X, Eigen::MatrixXd* features, Eigen::VectorXd* variance) const;
  // h(x) = −D/2 ln σ²(x) − ½‖x‖² (method.md §3), for each row of X.
  Eigen::VectorXd height(const Eigen::MatrixXd& X) const;
  // The pose at latent points as BVH channel rows (encoding.decode_pose of f(x)).
  motion::FrameMatrix pose_channels(const Eigen::MatrixXd& X) const;
  // The same for one latent point (X: 1 × q), with σ²(x) and h(x) from the
  // same prediction.
  motion::FrameMatrix pose_channels(const Eigen::MatrixXd& X, double* variance, double* height) const;
  // The inverse mapping of feature rows (method.md §3), one latent row each.
  Eigen::MatrixXd project(const Eigen::MatrixXd& features) const;

  // f(x_i) at every training point as channel rows, and their normalised
  // world joint positions (motion::CompiledSkeleton::normalized; N × 3J,
  // joint k's x, y, z in columns 3k..3k+2, column-major so that one part's
  // joints are read without the others'), heading removed or kept: the
  // captured poses that the maps' level scale, the automatic body parts and
  // the query's captured matches measure.  Computed on first use (the FK on
  // two threads) and kept, shared by copies: the model is immutable.  On a
  // 100,000-row model this is most of the first maps' time, and none of the
  // next ones'.  Single precision: a level scale and a range need far fewer
  // than its 7 digits (10⁻⁵ cm on a body), and the maps read every column of
  // 100,000 rows per call, at half the bytes.
  const motion::FrameMatrix& training_reconstruction() const;
  // The training rows as they were captured: the features the GP was fitted
  // to (N × D, mean added back), not f(x_i).  Synthesis from captured frames
  // (synth/captured.cpp) plays them.
  Eigen::MatrixXd training_features() const;
  const Eigen::MatrixXf& training_positions(bool keep_heading) const;
  // The box and reach of every joint over training_positions(false) (the
  // automatic parts' "never moves" test), kept likewise.
  const motion::PositionRanges& training_position_ranges() const;

  // One file: JSON, tagged "posemap-model", versioned, full precision.
  // Atomic.  A path ending in .npz is written binary (docs/model-format.md,
  // "Binary": a NumPy archive of the large arrays and the JSON document);
  // any other as JSON text.
  void save(const std::filesystem::path& path) const;
  // Either form, told by its first bytes; throws Error naming the file and field.
  static PoseModel load(const std::filesystem::path& path);
  static bool is_binary_path(const std::filesystem::path& path);
  // The same document as text (the studio's upload and download); `name`
  // is what error messages call it.
  std::string to_text() const;
  static PoseModel from_text(const std::string& text, const std::string& name);

 private:
  PoseModel(std::vector<motion::Segment> segments, std::shared_ptr<const LatentGp> gp);  // matrix model

  motion::Skeleton skeleton_;
  double frame_time_;
  std::vector<motion::Segment> segments_;
  motion::Encoding encoding_;
  std::shared_ptr<const LatentGp> gp_;
  bool has_motion_ = true;
  nlohmann::json training_;
  struct Reconstruction;  // the cache behind training_reconstruction/positions
  std::shared_ptr<Reconstruction> cache_;
};

// The training pipeline on a motion dataset, shared by `posemap train`, the
// demo and the studio: fit the encoding, encode, PCA start, optimise, and
// wrap the result with the skeleton and segments.  With 0 iterations the
// start is kept and the report holds its objective.
struct TrainedPoseModel {
  PoseModel model;
  TrainReport report;
};
TrainedPoseModel train_pose_model(const motion::Dataset& data, motion::EncodingKind encoding,
                                  const SgplvmOptions& model_options, const TrainOptions& train_options);
// The same with the GP chosen (dense, sparse, or by the number of rows).
TrainedPoseModel train_pose_model(const motion::Dataset& data, motion::EncodingKind encoding,
                                  const SgplvmOptions& model_options, const TrainOptions& train_options,
                                  const ModelChoice& choice);

// Tears in the clips' latent trajectories: steps between consecutive frames
// of one clip longer than 10 % of the latent box's diagonal (the plain GPLVM
// may put neighbouring poses far apart; back-constraints keep them close).
struct TrajectoryTears {
  int tears = 0;
  int steps = 0;  // consecutive-frame steps within clips
};
TrajectoryTears trajectory_tears(const PoseModel& model);

// The model file's format tag and the newest version this build reads.
inline constexpr const char* kModelFormat = "posemap-model";
// The JSON document's entry in a binary model.
inline constexpr const char* kBinaryDocument = "model.json";
// 1: the dense GP; 2: adds the sparse GP (gp.kind "sparse", gp.inducing);
// 3: adds the GPDM dynamics (gp.dynamics).
inline constexpr int kModelVersion = 3;

}  // namespace posemap::model
