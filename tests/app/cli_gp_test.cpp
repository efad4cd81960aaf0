// The GP commands through the built CLI: train, project, reconstruct.  Exit
// codes, messages, the files they write (and do not write on bad input).
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "base/atomic_file.h"
#include "model/pose_model.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "cli_runner.h"
#include "test_support.h"

namespace posemap {
namespace {

namespace fs = std::filesystem;

// shq, run, CliResult, mocap_dir, ... (cli_runner.h, test_support.h).
using namespace testing;

std::string walk() { return shq((testing::mocap_dir() / "cmu_mb" / "02_01.bvh").string()); }

class CliGp : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("posemap_cli_gp_{}", ::getpid());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  // A small model of the walk, trained once per test that needs it.
  std::string walk_model() {
    std::string model = path("walk.json");
    CliResult r = run(fmt::format("train {} --every 16 --iterations 40 -o {}", walk(), shq(model)));
    EXPECT_EQ(r.code, 0) << r.output;
    return model;
  }
  fs::path dir_;
};

TEST_F(CliGp, TrainWritesAModelAndAJsonSummary) {
  POSEMAP_REQUIRE_MOCAP();
  std::string model = path("m.json");
  CliResult r = run(fmt::format("train {} --every 16 --iterations 25 --json -o {}", walk(), shq(model)), false);
  ASSERT_EQ(r.code, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["iterations"], 25);
  EXPECT_GT(j["evaluations"].get<int>(), 25);
  for (const char* key : {"L_GP", "E", "seconds", "alpha", "beta", "gamma"}) {
    ASSERT_TRUE(j.contains(key)) << key;
    EXPECT_TRUE(std::isfinite(j[key].get<double>())) << key;
  }
  EXPECT_LT(j["objective"].get<double>(), j["initial_objective"].get<double>());
  model::PoseModel m = model::PoseModel::load(model);
  // The trajectory tears, counted on the model written.
  const model::TrajectoryTears tears = model::trajectory_tears(m);
  EXPECT_EQ(j["trajectory_tears"]["steps"], m.latent().rows() - 1);
  EXPECT_EQ(j["trajectory_tears"]["tears"], tears.tears);
  EXPECT_TRUE(m.has_motion());
  EXPECT_EQ(m.latent_dim(), 2);
  EXPECT_EQ(m.latent().rows(), j["rows"].get<int>());
  EXPECT_DOUBLE_EQ(m.gp().alpha(), j["alpha"].get<double>());
  // Options reach the model: latent dimension, plain mode, L-BFGS, a frame range.
  std::string model3 = path("m3.json");
  r = run(fmt::format("train {} --frames 02_01:20:200 --every 10 --latent-dim 3 --plain --optimizer lbfgs "
                      "--iterations 10 --json -o {}",
                      walk(), shq(model3)),
          false);
  ASSERT_EQ(r.code, 0) << r.output;
  j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["mode"], "plain");
  EXPECT_DOUBLE_EQ(j["objective"].get<double>(), j["E"].get<double>());
  model::PoseModel m3 = model::PoseModel::load(model3);
  EXPECT_EQ(m3.latent_dim(), 3);
  EXPECT_EQ(m3.latent().rows(), 18);
  EXPECT_EQ(m3.segments().at(0).source_first_frame, 21);  // after the T-pose frame
}

TEST_F(CliGp, ProjectAndReconstruct) {
  POSEMAP_REQUIRE_MOCAP();
  std::string model = walk_model();
  // x*(y) alone (--no-joint-guard): the GP's own guard, in its scaled
  // features, is checked below; the joint guard trades a little of that
  // error for joint positions (tests/model/heldout_test.cpp).
  CliResult r = run(fmt::format("project {} {} --frames 0:33 --no-joint-guard --json", shq(model), walk()), false);
  ASSERT_EQ(r.code, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(r.output);
  ASSERT_EQ(j["frames"].size(), 33u);
  EXPECT_EQ(j["from_training"], 0);
  EXPECT_EQ(j["polished"], 0);
  for (const auto& f : j["frames"]) {
    ASSERT_EQ(f["latent"].size(), 2u);
    EXPECT_TRUE(std::isfinite(f["rms_error"].get<double>()));
  }
  // Frame 0 and 16 of the range are training rows: reconstructed closely.
  double train_err = j["frames"][16]["rms_error"].get<double>();
  EXPECT_LT(train_err, j["mean_rms_error"].get<double>() * 2.0);
  // The printed points are the points projected: f(x) at them reproduces the
  // printed errors (a row of the column-major X read as contiguous memory
  // printed the next frame's first coordinate as the second).
  {
    model::PoseModel m = model::PoseModel::load(model);
    Eigen::MatrixXd X(static_cast<Eigen::Index>(j["frames"].size()), 2);
    for (Eigen::Index i = 0; i < X.rows(); ++i)
      for (int c = 0; c < 2; ++c) X(i, c) = j["frames"][static_cast<size_t>(i)]["latent"][static_cast<size_t>(c)];
    Eigen::MatrixXd F;
    m.predict(X, &F, nullptr);
    motion::Clip clip = motion::read_bvh((testing::mocap_dir() / "cmu_mb" / "02_01.bvh").string());
    motion::DatasetOptions o;
    o.selections.push_back(motion::ClipSelection{0, 33});
    Eigen::MatrixXd Y = m.encoding().encode(motion::build_dataset({clip}, o));
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      double rms = std::sqrt((F.row(i) - Y.row(i)).squaredNorm() / static_cast<double>(Y.cols()));
      EXPECT_NEAR(rms, j["frames"][static_cast<size_t>(i)]["rms_error"].get<double>(), 1e-6) << "frame " << i;
    }
    // Frame 16 of the range is training row 1 (every 16 after the T-pose frame):
    // its projection reconstructs it, in the model's scaled features, at
    // least as well as that row's own latent point does (the inverse mapping
    // starts there and keeps the better answer).
    Eigen::MatrixXd F1;
    m.predict(m.latent().row(1), &F1, nullptr);
    const Eigen::RowVectorXd w = m.gp().scales().transpose();
    auto scaled_rms = [&](const Eigen::RowVectorXd& f) {
      return std::sqrt((f - Y.row(16)).cwiseProduct(w).squaredNorm() / static_cast<double>(Y.cols()));
    };
    EXPECT_LE(scaled_rms(F.row(16)), scaled_rms(F1.row(0)) * (1 + 1e-6) + 1e-12);
  }
  r = run(fmt::format("project {} {} --frames 0:5", shq(model), walk()), false);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("mean rms error"), std::string::npos);

  std::string pose = path("pose.bvh");
  r = run(fmt::format("reconstruct {} --at 0.2,-0.4 -o {}", shq(model), shq(pose)));
  ASSERT_EQ(r.code, 0) << r.output;
  motion::Clip clip = motion::read_bvh(pose);
  EXPECT_EQ(clip.frame_count(), 1);
  model::PoseModel m = model::PoseModel::load(model);
  EXPECT_EQ(clip.skeleton.channel_count, m.skeleton().channel_count);
  Eigen::MatrixXd x(1, 2);
  x << 0.2, -0.4;
  motion::FrameMatrix expect = m.pose_channels(x);
  EXPECT_LT((clip.frames - expect).cwiseAbs().maxCoeff(), 1e-5);
}

TEST_F(CliGp, MatrixModels) {
  std::string data = path("points.csv");
  std::string text = "# a helix\n";
  for (int i = 0; i < 30; ++i)
    text += fmt::format("{}, {}, {}\n", std::cos(0.3 * i), std::sin(0.3 * i), 0.1 * i);
  write_file_atomic(data, text);
  std::string model = path("points.json");
  CliResult r = run(fmt::format("train --matrix {} --iterations 30 --json -o {}", shq(data), shq(model)), false);
  ASSERT_EQ(r.code, 0) << r.output;
  model::PoseModel m = model::PoseModel::load(model);
  EXPECT_FALSE(m.has_motion());
  EXPECT_EQ(m.latent().rows(), 30);
  EXPECT_EQ(m.gp().features(), 3);
  // Commands that need a skeleton say so, and write nothing.
  std::string pose = path("p.bvh");
  r = run(fmt::format("reconstruct {} --at 0,0 -o {}", shq(model), shq(pose)));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("needs a motion model"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(pose));
  if (fs::is_directory(testing::mocap_dir())) {
    r = run(fmt::format("project {} {}", shq(model), walk()));
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.output.find("needs a motion model"), std::string::npos) << r.output;
  }
  // A ragged matrix names its line.
  write_file_atomic(data, "1 2 3\n4 5 6\n7 8\n");
  std::string bad = path("bad.json");
  r = run(fmt::format("train --matrix {} -o {}", shq(data), shq(bad)));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find(":3:"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(bad));
  write_file_atomic(data, "1 2 x\n");
  r = run(fmt::format("train --matrix {} -o {}", shq(data), shq(bad)));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("'x'"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(bad));
}

TEST_F(CliGp, BadInputsGiveErrorsAndNoOutput) {
  POSEMAP_REQUIRE_MOCAP();
  std::string out = path("never.json");
  struct Case {
    std::string args, needle;
  };
  std::vector<Case> cases = {
      {fmt::format("train {} -o {}", shq(path("absent.bvh")), shq(out)), "absent.bvh"},
      {fmt::format("train {} --latent-dim 0 -o {}", walk(), shq(out)), "--latent-dim"},
      {fmt::format("train {} --optimizer newton -o {}", walk(), shq(out)), "newton"},
      {fmt::format("train {} --encoding polar -o {}", walk(), shq(out)), "polar"},
      {fmt::format("train {} --frames nowhere:0:10 -o {}", walk(), shq(out)), "nowhere"},
      {fmt::format("train {} --frames 02_01:10 -o {}", walk(), shq(out)), "CLIP:A:B"},
      {fmt::format("train {} --frames 02_01:100:5000 -o {}", walk(), shq(out)), "5000"},
      {fmt::format("train {} --matrix {} -o {}", walk(), walk(), shq(out)), "not both"},
      {fmt::format("train -o {}", shq(out)), "nothing to train"},
  };
  for (const Case& c : cases) {
    CliResult r = run(c.args);
    EXPECT_EQ(r.code, 1) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.needle), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_FALSE(fs::exists(out)) << c.args;
  }
  std::string model = walk_model();
  std::string pose = path("pose.bvh");
  CliResult r = run(fmt::format("reconstruct {} --at 1 -o {}", shq(model), shq(pose)));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("coordinates"), std::string::npos) << r.output;
  r = run(fmt::format("reconstruct {} --at 1,abc -o {}", shq(model), shq(pose)));
  EXPECT_EQ(r.code, 1);
  EXPECT_FALSE(fs::exists(pose));
  // A truncated model file.
  std::string text = read_file(model);
  std::string cut = path("cut.json");
  write_file_atomic(cut, text.substr(0, text.size() / 3));
  r = run(fmt::format("reconstruct {} --at 0,0 -o {}", shq(cut), shq(pose)));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("truncated or corrupted"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(pose));
  // A clip on another skeleton.
  r = run(fmt::format("project {} {}", shq(model),
                      shq((testing::mocap_dir() / "bandai" / "dataset-1_run_normal_001.bvh").string())));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("joint"), std::string::npos) << r.output;
}

// Issue 11's target: a walk, a jump and a climb of three CMU performers in
// one model, through maps, query and synth; a clip of a fourth projects.
TEST_F(CliGp, SeveralCmuPerformersTrainTogetherAndRunThroughEveryCommand) {
  POSEMAP_REQUIRE_MOCAP();
  const fs::path mb = testing::mocap_dir() / "cmu_mb";
  std::string model = path("three.json");
  CliResult r = run(fmt::format("train {} {} {} --frames 01_14:0:600 --every 12 --iterations 30 -o {}",
                                shq((mb / "02_01.bvh").string()), shq((mb / "49_04.bvh").string()),
                                shq((mb / "01_14.bvh").string()), shq(model)));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("note: clip 1 '49_04'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("note: clip 2 '01_14'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("retargeted to the skeleton of clip 0 '02_01'"), std::string::npos) << r.output;
  model::PoseModel m = model::PoseModel::load(model);
  ASSERT_EQ(m.segments().size(), 3u);
  EXPECT_EQ(m.training_info()["retargeted"].size(), 2u);
  r = run(fmt::format("maps {} --base frame:49_04:5 -o {} --grid 30 --size 120", shq(model), shq(path("maps"))));
  ASSERT_EQ(r.code, 0) << r.output;
  r = run(fmt::format("query {} --labels L1,L1,L1,L1,L1 --base frame:01_14:10 --grid 30 --json", shq(model)), false);
  ASSERT_EQ(r.code, 0) << r.output;
  r = run(fmt::format("synth {} --key frame:02_01:0 --key frame:49_04:10 --key frame:01_14:-1 -o {}", shq(model),
                      shq(path("three.bvh"))));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_GT(motion::read_bvh(path("three.bvh")).frame_count(), 3);
  // Subject 12's walk on subject 2's model: retargeted, then projected.
  r = run(fmt::format("project {} {} --frames 0:40 --json", shq(model), shq((mb / "12_01.bvh").string())));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("note: clip 0 '12_01'"), std::string::npos) << r.output;
  // Another topology is refused, naming the first difference.
  r = run(fmt::format("train {} {} --every 20 --iterations 2 -o {}", shq((mb / "02_01.bvh").string()),
                      shq((testing::mocap_dir() / "cmu_max" / "131_01.bvh").string()), shq(path("no.json"))));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("joint 'LeftShoulder' has channels"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("no.json")));
}

}  // namespace
}  // namespace posemap
