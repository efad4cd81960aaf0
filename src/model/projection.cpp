#include "model/projection.h"

#include <algorithm>
#include <atomic>
#include <thread>
#include <limits>
#include <numeric>
#include <optional>
#include <vector>

#include "base/parallel.h"
#include "motion/compared_joints.h"

namespace posemap::model {
namespace {

// The compared joints' positions of decoded poses (motion/compared_joints.h),
// flattened: one row of 3 × count values per pose.
class JointFeatures {
 public:
  explicit JointFeatures(const PoseModel& model) : model_(model), joints_(model.skeleton()) {}
  int width() const { return 3 * joints_.count(); }

  // One row of `out` per feature row.
  void positions(const Eigen::MatrixXd& features, Eigen::MatrixXd& out) {
    out.resize(features.rows(), width());
    for (Eigen::Index r = 0; r < features.rows(); ++r) {
      const Eigen::RowVectorXd ch = model_.encoding().decode_pose(features.row(r));
      joints_.positions(ch.data(), one_);
      for (Eigen::Index j = 0; j < one_.rows(); ++j) out.block<1, 3>(r, 3 * j) = one_.row(j);
    }
  }

 private:
  const PoseModel& model_;
  motion::ComparedJoints joints_;
  Eigen::MatrixX3d one_;
};

}  // namespace

PoseProjection project_poses(const PoseModel& model, const Eigen::MatrixXd& features,
                             const gp::ProjectOptions& options, bool joint_guard) {
  PoseProjection out;
  out.latent = gp::project_features(model.gp(), features, options);
  if (!joint_guard || !model.has_motion() || features.rows() == 0) return out;

  // Eq. (I4): x̂(y) = argmin over c ∈ {x*(y), x_n} of ‖P(y) − P(f(c))‖²,
  // P the joint positions above and n the training frame whose
  // reconstruction f(x_n) is nearest to y in P (the poses the model actually
  // returns at its points; a farther frame cannot win on this measure).
  JointFeatures joints(model);
  const Eigen::MatrixXd& Xtr = model.latent();
  // The training frames compared: all of a dense model's; of a sparse one,
  // those its start index keeps (gp/projection.h), each frame against the
  // kept rows near it in features only, so that the guard costs O(M·D +
  // 512·J) per frame, not O(N·J), and one FK of at most 128 M poses.
  const auto* sparse = dynamic_cast<const gp::SparseSgplvm*>(&model.gp());
  std::optional<gp::SparseStartIndex> index;
  std::vector<int> compared;
  if (sparse) {
    index = gp::SparseStartIndex::build(*sparse, options.threads > 0 ? options.threads : 2);
    compared = index->rows;
  } else {
    compared.resize(static_cast<std::size_t>(Xtr.rows()));
    std::iota(compared.begin(), compared.end(), 0);
  }
  Eigen::MatrixXd Xc(static_cast<Eigen::Index>(compared.size()), Xtr.cols());
  for (std::size_t k = 0; k < compared.size(); ++k) Xc.row(static_cast<Eigen::Index>(k)) = Xtr.row(compared[k]);
  Eigen::MatrixXd Ftr, Ptr, Py, Fx, Px;
  model.predict(Xc, &Ftr, nullptr);
  joints.positions(Ftr, Ptr);
  joints.positions(features, Py);
  model.predict(out.latent, &Fx, nullptr);
  joints.positions(Fx, Px);
  // The joint error of each row's answer so far (the polish starts from it).
  Eigen::VectorXd error(Py.rows());
  for (Eigen::Index r = 0; r < Py.rows(); ++r) {
    const double own = (Px.row(r) - Py.row(r)).squaredNorm();
    Eigen::Index best = 0;
    double nearest = std::numeric_limits<double>::infinity();
    if (index) {
      for (int k : index->near(features.row(r) - model.gp().mean().transpose(), 1)) {
        const double d = (Ptr.row(k) - Py.row(r)).squaredNorm();
        if (d < nearest) nearest = d, best = k;
      }
    } else {
      nearest = (Ptr.rowwise() - Py.row(r)).rowwise().squaredNorm().minCoeff(&best);
    }
    error(r) = std::min(own, nearest);
    if (nearest < own) {
      out.latent.row(r) = Xtr.row(compared[static_cast<std::size_t>(best)]);
      ++out.from_training;
    }
  }
  // Eq. (I5): a local polish of x̂ on the same joint error, by compass
  // search (the four axis moves, the step halved when none improves),
  // confined to a disc of radius 0.05 of the latent box around x̂: the
  // pose's own error is measured, not modelled, so it is only trusted
  // near where the GP put the pose.
  const double box = (Xtr.colwise().maxCoeff() - Xtr.colwise().minCoeff()).maxCoeff();
  const double radius = 0.05 * box;
  // Frames in blocks of 16 over the threads, each block with its own FK
  // buffers; each frame's polish is its own, so any thread count gives the
  // same points.
  const Eigen::Index R = Py.rows(), per = 16;
  std::atomic<int> polished{0};
  const int threads = options.threads > 0 ? options.threads
                                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  parallel_for(static_cast<int>((R + per - 1) / per), threads, [&](int b) {
    JointFeatures own(model);
    Eigen::MatrixXd one(1, model.latent_dim()), F1, P1;
    auto joint_error = [&](Eigen::Index r, const Eigen::RowVectorXd& x) {
      one.row(0) = x;
      model.predict(one, &F1, nullptr);
      own.positions(F1, P1);
      return (P1.row(0) - Py.row(r)).squaredNorm();
    };
    for (Eigen::Index r = b * per; r < std::min(R, (b + 1) * per); ++r) {
      const Eigen::RowVectorXd start = out.latent.row(r);
      Eigen::RowVectorXd x = start;
      double e = error(r), step = 0.02 * box;
      for (int it = 0; it < 40 && step > 1e-4 * box; ++it) {
        bool moved = false;
        for (Eigen::Index d = 0; d < 2 * x.size() && !moved; ++d) {
          Eigen::RowVectorXd c = x;
          c(d / 2) += d % 2 ? -step : step;
          if ((c - start).norm() > radius) continue;
          const double ec = joint_error(r, c);
          if (ec < e) {
            e = ec;
            x = c;
            moved = true;
          }
        }
        if (!moved) step *= 0.5;
      }
      if (x != start) ++polished;
      out.latent.row(r) = x;
    }
  });
  out.polished = polished.load();
  return out;
}

}  // namespace posemap::model
