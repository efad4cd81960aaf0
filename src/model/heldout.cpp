#include "model/heldout.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "base/error.h"
#include "gp/gplvm_base.h"
#include "gp/sgplvm.h"
#include "model/pose_model.h"
#include "model/projection.h"
#include "motion/compared_joints.h"
#include "motion/dataset.h"
#include "motion/encoding.h"

namespace posemap::model {
namespace {

ErrorSummary summarise(std::vector<double> e) {
  ErrorSummary s;
  if (e.empty()) return s;
  double sum = 0;
  for (double v : e) sum += v;
  s.mean = sum / static_cast<double>(e.size());
  std::sort(e.begin(), e.end());
  s.p95 = e[static_cast<size_t>(std::floor(0.95 * static_cast<double>(e.size() - 1)))];
  return s;
}

}  // namespace

double shared_rig_cm_per_unit(const std::string& rig) {
  if (rig.starts_with("cmu_mb") || rig.starts_with("cmu_max")) return 5.6444;  // "inches/0.45" (mocap README)
  if (rig.starts_with("misc")) return 2.54;  // inches: a 38.7-unit leg
  return 1.0;                                 // cmu_daz and bandai: cm
}

HeldOutResult held_out_evaluation(const motion::Clip& clip, const HeldOutOptions& o) {
  if (!(o.train_fraction > 0 && o.train_fraction < 1)) fail("the training fraction must be between 0 and 1");
  motion::Dataset all = motion::build_dataset({clip});
  const int n = all.rows();
  const int cut = static_cast<int>(std::floor(o.train_fraction * n));
  if (cut < 3 || n - cut < 1) fail("{}: {} frames are too few for a held-out evaluation", clip.name, n);
  motion::DatasetOptions tr, te;
  tr.every = o.train_every > 0 ? o.train_every : o.every;
  te.every = o.every;
  tr.selections.push_back(motion::ClipSelection{0, cut});
  te.selections.push_back(motion::ClipSelection{cut, n});
  motion::Dataset train = motion::build_dataset({clip}, tr);
  motion::Dataset test = motion::build_dataset({clip}, te);

  gp::TrainOptions to;
  to.optimizer_options.max_iterations = o.iterations;
  to.back_constraints = o.back_constraints;
  gp::SgplvmOptions so;
  so.warn = [](const std::string&) {};
  const auto t0 = std::chrono::steady_clock::now();
  model::PoseModel model = model::train_pose_model(train, o.encoding, so, to, o.model).model;
  const double train_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto* base = dynamic_cast<const gp::GplvmBase*>(&model.gp());
  if (!base) fail("{}: the held-out evaluation needs a Scaled GPLVM", clip.name);
  const gp::GplvmBase& g = *base;
  const motion::Encoding& enc = model.encoding();
  const Eigen::MatrixXd Ytr = g.centred_data().rowwise() + g.mean().transpose();
  const Eigen::MatrixXd Yte = enc.encode(test);

  // The joints compared: below the motion root (as the continuous encoding
  // finds it, for either encoding), not End Sites.
  const int root = motion::Encoding::fit(motion::EncodingKind::Continuous, train).motion_root();
  motion::ComparedJoints joints(model.skeleton(), root);
  Eigen::MatrixX3d a, b;
  auto errors = [&](const Eigen::MatrixXd& estimate, const Eigen::MatrixXd& truth, std::vector<double>& out) {
    for (Eigen::Index r = 0; r < truth.rows(); ++r) {
      joints.positions(enc.decode_pose(estimate.row(r)).data(), a);
      joints.positions(enc.decode_pose(truth.row(r)).data(), b);
      for (Eigen::Index i = 0; i < a.rows(); ++i) out.push_back(o.cm_per_unit * (a.row(i) - b.row(i)).norm());
    }
  };

  HeldOutResult res;
  res.train_rows = train.rows();
  res.test_rows = test.rows();
  res.train_seconds = train_seconds;
  if (const auto* dense = dynamic_cast<const gp::Sgplvm*>(base)) res.noise_floor = gp::projection_noise_floor(*dense);

  // posemap: f(x*(y)).
  gp::ProjectOptions po = o.project;
  po.sequential = true;
  Eigen::MatrixXd X = project_poses(model, Yte, po, o.joint_guard).latent;
  Eigen::MatrixXd F;
  g.predict(X, &F, nullptr);
  std::vector<double> e;
  errors(F, Yte, e);
  res.posemap = summarise(std::move(e));

  // The nearest training frame, scaled by w.
  const Eigen::RowVectorXd w = g.scales().transpose();
  Eigen::MatrixXd nn(Yte.rows(), Yte.cols());
  for (Eigen::Index r = 0; r < Yte.rows(); ++r) {
    Eigen::Index best = 0;
    ((Ytr.rowwise() - Yte.row(r)).array().rowwise() * w.array()).matrix().rowwise().squaredNorm().minCoeff(&best);
    nn.row(r) = Ytr.row(best);
  }
  e.clear();
  errors(nn, Yte, e);
  res.nearest = summarise(std::move(e));

  // PCA to 2-D of the w-scaled training features.
  const Eigen::RowVectorXd mu = Ytr.colwise().mean();
  Eigen::MatrixXd Z = (Ytr.rowwise() - mu).array().rowwise() * w.array();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Z.transpose() * Z);
  const Eigen::Index D = Z.cols();
  Eigen::MatrixXd U = eig.eigenvectors().rightCols(std::min<Eigen::Index>(2, D));
  Eigen::MatrixXd Zt = (Yte.rowwise() - mu).array().rowwise() * w.array();
  Eigen::MatrixXd rec = (Zt * U) * U.transpose();
  Eigen::MatrixXd pca = (rec.array().rowwise() / w.array()).matrix().rowwise() + mu;
  e.clear();
  errors(pca, Yte, e);
  res.pca2 = summarise(std::move(e));

  // The training frames at their own points.
  Eigen::MatrixXd Ftr;
  g.predict(g.latent(), &Ftr, nullptr);
  e.clear();
  errors(Ftr, Ytr, e);
  res.fit = summarise(std::move(e));
  return res;
}

}  // namespace posemap::model
