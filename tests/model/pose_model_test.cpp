#include "model/pose_model.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "base/atomic_file.h"
#include "base/error.h"
#include "gp/gp_test_data.h"
#include "model/projection.h"
#include "motion/bvh.h"
#include "motion/fk_runtime.h"
#include "test_support.h"

namespace posemap::model {

using namespace gp;
namespace {

namespace fs = std::filesystem;
using posemap::testing::mocap_dir;

void quiet(const std::string&) {}

fs::path temp_path(const std::string& name) {
  fs::path dir = fs::temp_directory_path() / "posemap_gp_tests";
  fs::create_directories(dir);
  return dir / name;
}

// A small motion model: 02_01 (walk), every 12th frame, paper encoding.
PoseModel walk_model(motion::EncodingKind kind, int iterations = 40) {
  motion::Clip clip = motion::read_bvh(mocap_dir() / "cmu_mb" / "02_01.bvh");
  motion::DatasetOptions options;
  options.every = 12;
  motion::Dataset data = motion::build_dataset({clip}, options);
  motion::Encoding enc = motion::Encoding::fit(kind, data);
  SgplvmOptions o;
  o.warn = quiet;
  Sgplvm gp = Sgplvm::initialise(enc.encode(data), o);
  TrainOptions t;
  t.optimizer_options.max_iterations = iterations;
  gp.train(t);
  return PoseModel(data.skeleton, data.frame_time, data.segments, enc, std::move(gp));
}

void expect_error_containing(const fs::path& path, const std::string& needle) {
  try {
    PoseModel::load(path);
    ADD_FAILURE() << "no error loading " << path;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
}

TEST(PoseModel, SaveLoadRoundTripIsExact) {
  POSEMAP_REQUIRE_MOCAP();
  for (auto kind : {motion::EncodingKind::Paper, motion::EncodingKind::Continuous}) {
    PoseModel m = walk_model(kind);
    fs::path path = temp_path("walk.json");
    m.save(path);
    PoseModel back = PoseModel::load(path);
    EXPECT_TRUE(back.has_motion());
    EXPECT_EQ(back.latent(), m.latent());
    EXPECT_EQ(back.gp().scales(), m.gp().scales());
    EXPECT_EQ(back.frame_time(), m.frame_time());
    ASSERT_EQ(back.segments().size(), m.segments().size());
    EXPECT_EQ(back.segments()[0].name, "02_01");
    EXPECT_EQ(back.skeleton().joints.size(), m.skeleton().joints.size());
    EXPECT_EQ(back.skeleton().channel_count, m.skeleton().channel_count);
    Eigen::MatrixXd at = m.latent().topRows(5);
    EXPECT_EQ(back.height(at), m.height(at));
    EXPECT_EQ(back.pose_channels(at), m.pose_channels(at));
    // Saving the loaded model gives the same file.
    fs::path again = temp_path("walk2.json");
    back.save(again);
    EXPECT_EQ(read_file(path), read_file(again));
  }
}

TEST(PoseModel, PosesAtTrainingPointsResembleTrainingFrames) {
  POSEMAP_REQUIRE_MOCAP();
  PoseModel m = walk_model(motion::EncodingKind::Paper, 150);
  motion::Clip clip = motion::read_bvh(mocap_dir() / "cmu_mb" / "02_01.bvh");
  motion::DatasetOptions options;
  options.every = 12;
  motion::Dataset data = motion::build_dataset({clip}, options);
  motion::FrameMatrix poses = m.pose_channels(m.latent());
  ASSERT_EQ(poses.rows(), data.rows());
  ASSERT_EQ(poses.cols(), data.frames.cols());
  // Mean absolute channel difference (degrees / file units) is small next to
  // the spread of the channels.
  double diff = (poses - data.frames).cwiseAbs().mean();
  double spread = (data.frames.rowwise() - data.frames.colwise().mean()).cwiseAbs().mean();
  EXPECT_LT(diff, 0.25 * spread);
  // The GP's inverse mapping of training features (no joint guard) lands
  // where the model scores them well.
  Eigen::MatrixXd Y = m.encoding().encode(data);
  Eigen::MatrixXd P = project_poses(m, Y.topRows(4), {}, false).latent;
  for (int i = 0; i < 4; ++i)
    EXPECT_GE(m.gp().projection_score(Y.row(i), P.row(i)), m.gp().projection_score(Y.row(i), m.latent().row(i)) - 1e-6);
  // With the joint guard (the default), the answer's pose is at least as
  // near the frame in joint positions as the pose at the frame's own point
  // (eqs. I4-I5; the CMU root is the pelvis, so every joint counts).
  Eigen::MatrixXd G = m.project(Y.topRows(4));
  const motion::Skeleton& s = m.skeleton();
  auto joint_error = [&](const Eigen::MatrixXd& x, int i) {
    motion::FrameMatrix ch = m.pose_channels(x);
    Eigen::MatrixX3d a = motion::normalized_positions(s, ch.row(0).data(), false);
    Eigen::RowVectorXd truth = data.frames.row(i);
    Eigen::MatrixX3d b = motion::normalized_positions(s, truth.data(), false);
    double e = 0;
    for (size_t j = 0; j < s.joints.size(); ++j)
      if (!s.joints[j].end_site) e += (a.row(static_cast<Eigen::Index>(j)) - b.row(static_cast<Eigen::Index>(j))).squaredNorm();
    return e;
  };
  for (int i = 0; i < 4; ++i)
    EXPECT_LE(joint_error(G.row(i), i), joint_error(m.latent().row(i), i) * (1 + 1e-9) + 1e-12) << "frame " << i;
}

TEST(PoseModel, BadFilesGiveClearErrors) {
  POSEMAP_REQUIRE_MOCAP();
  PoseModel m = walk_model(motion::EncodingKind::Paper, 5);
  fs::path good = temp_path("good.json");
  m.save(good);
  std::string text = read_file(good);

  fs::path truncated = temp_path("truncated.json");
  write_file_atomic(truncated, text.substr(0, text.size() / 2));
  expect_error_containing(truncated, "truncated or corrupted");

  fs::path foreign = temp_path("foreign.json");
  write_file_atomic(foreign, R"({"name": "something else", "values": [1, 2, 3]})");
  expect_error_containing(foreign, "not a posemap model file");

  nlohmann::json j = nlohmann::json::parse(text);
  j["version"] = kModelVersion + 1;
  fs::path newer = temp_path("newer.json");
  write_file_atomic(newer, j.dump());
  expect_error_containing(newer, "newer");

  j = nlohmann::json::parse(text);
  j["gp"]["log_alpha"] = "big";
  fs::path corrupted = temp_path("corrupted.json");
  write_file_atomic(corrupted, j.dump());
  expect_error_containing(corrupted, "log_alpha");

  j = nlohmann::json::parse(text);
  j["gp"]["latent"].erase(0);
  write_file_atomic(corrupted, j.dump());
  expect_error_containing(corrupted, "latent");

  j = nlohmann::json::parse(text);
  j["motion"]["skeleton"]["joints"][3]["parent"] = 99;
  write_file_atomic(corrupted, j.dump());
  expect_error_containing(corrupted, "parent");

  j = nlohmann::json::parse(text);
  j["segments"][0]["rows"] = 3;
  write_file_atomic(corrupted, j.dump());
  expect_error_containing(corrupted, "segments");

  expect_error_containing(temp_path("absent.json"), "absent.json");
}

TEST(PoseModel, MatrixModelHasNoMotion) {
  Eigen::MatrixXd Y = posemap::testing::synthetic_data(20, 4);
  SgplvmOptions o;
  o.warn = quiet;
  Sgplvm gp = Sgplvm::initialise(Y, o);
  motion::Segment s;
  s.name = "points";
  s.rows = 20;
  PoseModel m = PoseModel::matrix_model({s}, std::move(gp));
  EXPECT_FALSE(m.has_motion());
  fs::path path = temp_path("matrix.json");
  m.save(path);
  PoseModel back = PoseModel::load(path);
  EXPECT_FALSE(back.has_motion());
  EXPECT_EQ(back.latent(), m.latent());
  EXPECT_THROW(back.pose_channels(back.latent()), Error);
  Eigen::MatrixXd F;
  back.predict(back.latent().topRows(2), &F, nullptr);
  EXPECT_EQ(F.cols(), 4);
  EXPECT_EQ(back.project(Y.topRows(2)).rows(), 2);
}

}  // namespace
}  // namespace posemap::model

namespace posemap::model {
namespace {

// The one-point pose (the studio's hover route) equals pose_channels and
// height from their own predictions, between and at training points.
TEST(PoseModel, OnePointPoseCarriesItsVarianceAndHeight) {
  POSEMAP_REQUIRE_MOCAP();
  PoseModel m = walk_model(motion::EncodingKind::Continuous, 60);
  for (int i = 0; i + 1 < 6; ++i) {
    Eigen::MatrixXd X = 0.5 * (m.latent().row(i) + m.latent().row(i + 3));
    double variance = 0, height = 0;
    motion::FrameMatrix a = m.pose_channels(X, &variance, &height);
    EXPECT_TRUE(a.isApprox(m.pose_channels(X), 1e-12));
    Eigen::VectorXd var;
    m.predict(X, nullptr, &var);
    EXPECT_NEAR(variance, var(0), 1e-12 * var(0));
    EXPECT_NEAR(height, m.height(X)(0), 1e-9 * std::abs(m.height(X)(0)) + 1e-12);
  }
  EXPECT_THROW(m.pose_channels(m.latent().topRows(2), nullptr, nullptr), Error);
}

}  // namespace
}  // namespace posemap::model
