#include "model/pose_model.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/npz.h"
#include "gp/train_estimate.h"
#include "base/json_fields.h"
#include "base/parallel.h"
#include "gp/gplvm_base.h"
#include "gp/train.h"
#include "model/projection.h"
#include "motion/fk_runtime.h"
#include "motion/skeleton_json.h"

namespace posemap::model {

using namespace gp;

namespace {

using nlohmann::json;
using namespace json_fields;


json segments_json(const std::vector<motion::Segment>& segments) {
  json a = json::array();
  for (const motion::Segment& s : segments)
    a.push_back({{"name", s.name},
                 {"first_row", s.first_row},
                 {"rows", s.rows},
                 {"source_first_frame", s.source_first_frame},
                 {"step", s.step}});
  return a;
}

std::vector<motion::Segment> segments_from_json(const json& j, int rows) {
  if (!j.is_array()) fail("field 'segments' must be an array");
  std::vector<motion::Segment> out;
  int next = 0;
  for (std::size_t i = 0; i < j.size(); ++i) {
    std::string where = fmt::format("segments[{}]", i);
    motion::Segment s;
    s.name = need_string(j[i], "name", where);
    // Checked as 64-bit numbers before they become ints (2^32 + 8 would wrap to 8).
    const auto in_int = [&](const char* key, long long lo) {
      const long long v = need_int(j[i], key, where);
      if (v < lo || v > std::numeric_limits<int>::max())
        fail("{}: field '{}' = {} is outside {}..{}", where, key, v, lo, std::numeric_limits<int>::max());
      return static_cast<int>(v);
    };
    s.first_row = in_int("first_row", 0);
    s.rows = in_int("rows", 1);
    s.source_first_frame = in_int("source_first_frame", 0);
    s.step = in_int("step", 1);
    if (s.first_row != next || s.rows < 1 || s.step < 1)
      fail("{}: rows {}+{} (step {}) do not follow the previous segment", where, s.first_row, s.rows, s.step);
    next += s.rows;
    out.push_back(std::move(s));
  }
  if (next != rows) fail("the segments cover {} rows but the model has {}", next, rows);
  return out;
}

}  // namespace

struct PoseModel::Reconstruction {
  std::once_flag channels_once, positions_once[2], ranges_once;
  motion::FrameMatrix channels;
  Eigen::MatrixXf positions[2];
  motion::PositionRanges ranges;
};

PoseModel::PoseModel(motion::Skeleton skeleton, double frame_time, std::vector<motion::Segment> segments,
                     motion::Encoding encoding, std::shared_ptr<const LatentGp> gp)
    : skeleton_(std::move(skeleton)),
      frame_time_(frame_time),
      segments_(std::move(segments)),
      encoding_(std::move(encoding)),
      gp_(std::move(gp)),
      cache_(std::make_shared<Reconstruction>()) {
  if (!gp_) fail("internal: a pose model without a GP");
  if (encoding_.feature_count() != gp_->features())
    fail("the encoding has {} features but the GP model {}", encoding_.feature_count(), gp_->features());
}

PoseModel::PoseModel(motion::Skeleton skeleton, double frame_time, std::vector<motion::Segment> segments,
                     motion::Encoding encoding, Sgplvm gp)
    : PoseModel(std::move(skeleton), frame_time, std::move(segments), std::move(encoding),
                std::make_shared<const Sgplvm>(std::move(gp))) {}

PoseModel PoseModel::matrix_model(std::vector<motion::Segment> segments, std::shared_ptr<const LatentGp> gp) {
  // Bypasses the motion checks: a default Encoding carries no state and is
  // never used (has_motion_ is false).
  if (!gp) fail("internal: a pose model without a GP");
  PoseModel m(std::move(segments), std::move(gp));
  return m;
}

PoseModel PoseModel::matrix_model(std::vector<motion::Segment> segments, Sgplvm gp) {
  return matrix_model(std::move(segments), std::make_shared<const Sgplvm>(std::move(gp)));
}

PoseModel::PoseModel(std::vector<motion::Segment> segments, std::shared_ptr<const LatentGp> gp)
    : frame_time_(1.0),
      segments_(std::move(segments)),
      gp_(std::move(gp)),
      has_motion_(false),
      cache_(std::make_shared<Reconstruction>()) {}

void PoseModel::require_motion(const std::string& what) const {
  if (!has_motion_)
    fail("{} needs a motion model (trained on BVH clips); this model was trained on a plain matrix", what);
}

void PoseModel::predict(const Eigen::MatrixXd& X, Eigen::MatrixXd* features, Eigen::VectorXd* variance) const {
  gp_->predict(X, features, variance);
}

Eigen::VectorXd PoseModel::height(const Eigen::MatrixXd& X) const { return gp_->height(X); }

motion::FrameMatrix PoseModel::pose_channels(const Eigen::MatrixXd& X, double* variance, double* height) const {
  require_motion("a pose");
  if (X.rows() != 1) fail("internal: pose_channels with variance takes one latent point (got {})", X.rows());
  Eigen::MatrixXd F;
  Eigen::VectorXd var;
  gp_->predict(X, &F, &var);
  // h(x) as LatentGp::height (method.md §3).
  if (variance) *variance = var(0);
  if (height)
    *height = -0.5 * static_cast<double>(gp_->modelled_features()) * std::log(var(0)) - 0.5 * X.row(0).squaredNorm();
  Eigen::RowVectorXd row = encoding_.decode_pose(F.row(0));
  if (row.size() != skeleton_.channel_count)
    fail("internal: decoded pose has {} channels, the skeleton {}", row.size(), skeleton_.channel_count);
  motion::FrameMatrix out(1, skeleton_.channel_count);
  out.row(0) = row;
  return out;
}

motion::FrameMatrix PoseModel::pose_channels(const Eigen::MatrixXd& X) const {
  require_motion("a pose");
  Eigen::MatrixXd F;
  gp_->predict(X, &F, nullptr);
  motion::FrameMatrix out(F.rows(), skeleton_.channel_count);
  for (Eigen::Index i = 0; i < F.rows(); ++i) {
    Eigen::RowVectorXd row = encoding_.decode_pose(F.row(i));
    if (row.size() != skeleton_.channel_count)
      fail("internal: decoded pose has {} channels, the skeleton {}", row.size(), skeleton_.channel_count);
    out.row(i) = row;
  }
  return out;
}

const motion::FrameMatrix& PoseModel::training_reconstruction() const {
  require_motion("the training reconstruction");
  std::call_once(cache_->channels_once, [&] { cache_->channels = pose_channels(latent()); });
  return cache_->channels;
}

Eigen::MatrixXd PoseModel::training_features() const {
  const auto* base = dynamic_cast<const gp::GplvmBase*>(gp_.get());
  if (!base) fail("internal: this model's GP keeps no training rows");
  return base->centred_data().rowwise() + base->mean().transpose();
}

const Eigen::MatrixXf& PoseModel::training_positions(bool keep_heading) const {
  const motion::FrameMatrix& rows = training_reconstruction();
  const int h = keep_heading ? 1 : 0;
  std::call_once(cache_->positions_once[h], [&] {
    const motion::CompiledSkeleton fk(skeleton_);
    const Eigen::Index n = rows.rows(), J = fk.joint_count();
    Eigen::MatrixXd out(n, 3 * J);
    // Two halves on two threads (each row on its own: the same values for
    // any split).
    parallel_for(2, n < 512 ? 1 : 2, [&](int half) {
      fk.normalized_rows(rows, half * n / 2, (half + 1) * n / 2, keep_heading, out);
    });
    cache_->positions[h] = out.cast<float>();
  });
  return cache_->positions[h];
}

const motion::PositionRanges& PoseModel::training_position_ranges() const {
  const Eigen::MatrixXf& positions = training_positions(false);
  std::call_once(cache_->ranges_once, [&] { cache_->ranges = motion::position_ranges(positions); });
  return cache_->ranges;
}

Eigen::MatrixXd PoseModel::project(const Eigen::MatrixXd& features) const {
  return project_poses(*this, features).latent;
}

std::string PoseModel::to_text() const {
  json j;
  j["format"] = kModelFormat;
  // Version 2 added the sparse GP ("gp.kind"), version 3 the GPDM dynamics
  // ("gp.dynamics"); a file is written with the oldest version that holds
  // it, so older posemaps keep reading what they can.
  j["version"] = gp_->dynamics() ? 3 : gp_->kind() == gp::ModelKind::Dense ? 1 : 2;
  j["segments"] = segments_json(segments_);
  if (has_motion_) {
    j["motion"] = {{"skeleton", motion::skeleton_to_json(skeleton_)},
                   {"frame_time", frame_time_},
                   {"encoding", encoding_.to_json()}};
  } else {
    j["motion"] = nullptr;
  }
  j["gp"] = gp_->to_json();
  if (!training_.is_null()) j["training"] = training_;
  // Compact: a model holds N × D numbers; the key order is alphabetical.
  return j.dump() + "\n";
}

bool PoseModel::is_binary_path(const std::filesystem::path& path) { return path.extension() == ".npz"; }

void PoseModel::save(const std::filesystem::path& path) const {
  if (!is_binary_path(path)) {
    write_file_atomic(path, to_text());
    return;
  }
  // Binary (docs/model-format.md, "Binary"): the same document, its large
  // matrices as arrays of the archive.
  npz::Writer arrays;
  std::string text;
  {
    npz::UseWriter use(arrays);
    text = to_text();
  }
  arrays.write(path, kBinaryDocument, text);
}

PoseModel PoseModel::load(const std::filesystem::path& path) {
  if (!is_stdout_path(path) && npz::Archive::looks_like_npz(path)) {
    const npz::Archive archive(path);
    npz::UseArchive use(archive);
    return from_text(archive.text(kBinaryDocument), path.string());
  }
  // The parsed document holds each number as a 16-byte value in a vector:
  // about as many bytes as the text, with the text itself beside it.  A file
  // that cannot be parsed in the memory left is refused before it is read.
  std::error_code ec;
  const double bytes = is_stdout_path(path) ? 0.0 : static_cast<double>(std::filesystem::file_size(path, ec));
  const double available = static_cast<double>(gp::available_memory_bytes());
  if (!ec && available > 0 && 2.5 * bytes > available)
    fail("{}: reading this {:.2f} GiB model file needs about {:.2f} GiB, more than the {:.2f} GiB this process has "
         "available (memory, its cgroup or ulimit -v); save the model binary (a .npz name), which loads in place",
         path.string(), bytes / 1073741824.0, 2.5 * bytes / 1073741824.0, available / 1073741824.0);
  return from_text(read_file(path), path.string());
}

PoseModel PoseModel::from_text(const std::string& text, const std::string& name) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    fail("{}: not a valid model file (truncated or corrupted JSON at byte {})", name, e.byte);
  } catch (const json::exception& e) {
    // A number beyond double range (1e999) is out_of_range, not parse_error.
    std::string what = e.what();
    if (auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    if (what.size() > 120) what = what.substr(0, 120) + "...";
    fail("{}: not a valid model file ({})", name, what);
  }
  if (!j.is_object() || !j.contains("format") || j["format"] != kModelFormat)
    fail("{}: not a posemap model file (no \"format\": \"{}\" tag)", name, kModelFormat);
  try {
    long long version = need_int(j, "version", "model");
    if (version > kModelVersion)
      fail("the file has format version {}, newer than this posemap reads ({}); update posemap", version,
           kModelVersion);
    if (version < 1) fail("field 'version' must be at least 1 (got {})", version);
    std::shared_ptr<const LatentGp> gp = gp_from_json(need(j, "gp", "model"));
    std::vector<motion::Segment> segments = segments_from_json(need(j, "segments", "model"), gp->rows());
    const json& motion_j = need(j, "motion", "model");
    PoseModel model = [&] {
      if (motion_j.is_null()) return PoseModel(std::move(segments), std::move(gp));
      motion::Skeleton skeleton = motion::skeleton_from_json(need(motion_j, "skeleton", "motion"));
      double frame_time = need_number(motion_j, "frame_time", "motion");
      if (!(frame_time > 0) || !std::isfinite(frame_time)) fail("motion: field 'frame_time' must be positive");
      motion::Encoding encoding = motion::Encoding::from_json(need(motion_j, "encoding", "motion"));
      return PoseModel(std::move(skeleton), frame_time, std::move(segments), std::move(encoding), std::move(gp));
    }();
    if (j.contains("training")) model.training_ = j["training"];
    return model;
  } catch (const Error& e) {
    fail("{}: {}", name, e.what());
  } catch (const json::exception& e) {
    fail("{}: malformed model file: {}", name, e.what());
  }
}

TrainedPoseModel train_pose_model(const motion::Dataset& data, motion::EncodingKind encoding,
                                  const SgplvmOptions& model_options, const TrainOptions& train_options) {
  return train_pose_model(data, encoding, model_options, train_options, ModelChoice{ModelKind::Dense});
}

TrainedPoseModel train_pose_model(const motion::Dataset& data, motion::EncodingKind encoding,
                                  const SgplvmOptions& model_options, const TrainOptions& train_options,
                                  const ModelChoice& choice) {
  motion::Encoding enc = motion::Encoding::fit(encoding, data);
  // GPDM dynamics run along each clip (the segments), never across two.
  SgplvmOptions options = model_options;
  options.dynamics.clip_rows.clear();
  for (const motion::Segment& s : data.segments) options.dynamics.clip_rows.push_back(s.rows);
  TrainedGp t = train_latent_gp(enc.encode(data), options, train_options, choice);
  return {PoseModel(data.skeleton, data.frame_time, data.segments, std::move(enc), std::move(t.gp)), t.report};
}

TrajectoryTears trajectory_tears(const PoseModel& model) {
  const Eigen::MatrixXd& X = model.latent();
  TrajectoryTears t;
  if (X.rows() < 2) return t;
  const double diag = (X.colwise().maxCoeff() - X.colwise().minCoeff()).norm();
  for (const auto& s : model.segments())
    for (int i = s.first_row; i + 1 < s.first_row + s.rows; ++i) {
      ++t.steps;
      if ((X.row(i + 1) - X.row(i)).norm() > 0.1 * diag) ++t.tears;
    }
  return t;
}

}  // namespace posemap::model
