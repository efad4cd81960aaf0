// Small trained models on real shared clips, shared by the maps and synth
// tests (trained once per test program).
#pragma once

#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "model/pose_model.h"
#include "gp/sgplvm.h"
#include "maps/pose_maps.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/encoding.h"
#include "motion/fk.h"
#include "test_support.h"

namespace posemap::testing {

inline model::PoseModel train_model(const std::vector<std::filesystem::path>& files, int every,
                                 motion::EncodingKind kind, int iterations = 150) {
  std::vector<motion::Clip> clips;
  for (const auto& f : files) clips.push_back(motion::read_bvh(f));
  motion::DatasetOptions dopt;
  dopt.every = every;
  motion::Dataset data = motion::build_dataset(clips, dopt);
  motion::Encoding enc = motion::Encoding::fit(kind, data);
  Eigen::MatrixXd Y = enc.encode(data);
  gp::SgplvmOptions so;
  so.warn = [](const std::string&) {};
  gp::Sgplvm g = gp::Sgplvm::initialise(Y, so);
  gp::TrainOptions to;
  to.optimizer_options.max_iterations = iterations;
  g.train(to);
  return model::PoseModel(data.skeleton, data.frame_time, data.segments, enc, std::move(g));
}

// CMU subject 131: start-walk-stop + start-hop-stop (3dsMax rig, mixed rotation orders), every 24th frame (~87 rows).
inline const model::PoseModel& cmu_model(motion::EncodingKind kind = motion::EncodingKind::Paper) {
  static std::map<motion::EncodingKind, std::unique_ptr<model::PoseModel>> cache;
  auto& slot = cache[kind];
  if (!slot)
    slot = std::make_unique<model::PoseModel>(train_model(
        {mocap_dir() / "cmu_max/131_01.bvh", mocap_dir() / "cmu_max/131_03.bvh"}, 24, kind));
  return *slot;
}

// World joint positions by the motion layer's FK (independent of the maps'
// fast FK), with the pelvis at the origin and its heading removed: the
// reference for checking d_j.
inline std::vector<Eigen::Vector3d> reference_positions(const motion::Skeleton& s, const double* row) {
  motion::WorldPose w;
  motion::forward_kinematics(s, row, w);
  int p = motion::pelvis_joint(s);
  Eigen::Quaterniond q(w.rotation[static_cast<size_t>(p)]);
  double theta = 2.0 * std::atan2(q.y(), q.w());
  Eigen::Matrix3d undo = Eigen::AngleAxisd(-theta, Eigen::Vector3d::UnitY()).toRotationMatrix();
  std::vector<Eigen::Vector3d> out;
  for (const auto& x : w.position) out.push_back(undo * (x - w.position[static_cast<size_t>(p)]));
  return out;
}

}  // namespace posemap::testing
