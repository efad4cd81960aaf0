// Pose maps on a model trained on real clips: the darkest and brightest cells
// hold the poses farthest from and nearest to the base (checked with the
// motion layer's own FK), bands, base specs and their errors.
#include "maps/pose_maps.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "base/error.h"
#include "maps/latent_picture.h"
#include "maps/pictures.h"
#include "maps/maps_fixture.h"
#include "motion/fk.h"

namespace posemap::maps {
namespace {

using testing::reference_positions;

TEST(PoseMaps, DarkestAndBrightestCellsAreFarthestAndNearestByFk) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  Parts parts = assign_parts(model.skeleton());
  BasePose base = resolve_base_pose(model, "frame:131_01:3");
  GridPoseOptions go;
  go.grid = 24;
  // Eq. (10) over the whole grid (the paper-exact scale): the extremes of d are 0 and 255.
  PoseMaps m = compute_pose_maps(model, compute_grid_poses(model, go), parts, base, MapOptions{5, Normalization::Grid});
  ASSERT_EQ(m.grid.cells(), 24 * 24);
  motion::FrameMatrix rows = model.pose_channels(m.grid.points());
  auto ref_base = reference_positions(model.skeleton(), base.channels.data());
  for (int j = 0; j < kPartCount; ++j) {
    SCOPED_TRACE(part_key(j));
    std::vector<double> d(static_cast<size_t>(m.grid.cells()));
    for (int c = 0; c < m.grid.cells(); ++c) {
      auto pos = reference_positions(model.skeleton(), rows.row(c).data());
      double s = 0;
      for (int k : parts.joints[static_cast<size_t>(j)])
        s += (pos[static_cast<size_t>(k)] - ref_base[static_cast<size_t>(k)]).squaredNorm();
      d[static_cast<size_t>(c)] = s;
    }
    const auto& b = m.b[static_cast<size_t>(j)];
    auto dark = std::min_element(b.begin(), b.end()) - b.begin();
    auto bright = std::max_element(b.begin(), b.end()) - b.begin();
    double dmax = *std::max_element(d.begin(), d.end()), dmin = *std::min_element(d.begin(), d.end());
    EXPECT_GT(dmax, dmin);
    EXPECT_NEAR(d[static_cast<size_t>(dark)], dmax, 1e-6 * dmax);
    EXPECT_NEAR(d[static_cast<size_t>(bright)], dmin, 1e-6 * dmax + 1e-9);
    EXPECT_DOUBLE_EQ(b[static_cast<size_t>(dark)], 0.0);
    EXPECT_DOUBLE_EQ(b[static_cast<size_t>(bright)], 255.0);
    EXPECT_EQ(m.level[static_cast<size_t>(j)][static_cast<size_t>(dark)], 1);
    EXPECT_EQ(m.level[static_cast<size_t>(j)][static_cast<size_t>(bright)], 5);
    // Raw d agrees with the independent FK everywhere.
    for (int c = 0; c < m.grid.cells(); c += 7)
      EXPECT_NEAR(m.d[static_cast<size_t>(j)][static_cast<size_t>(c)], d[static_cast<size_t>(c)], 1e-6 * dmax);
  }
  // The base frame's own cell is among the brightest for the whole body.
  int cell = m.grid.nearest_cell(*base.latent);
  EXPECT_GE(m.level[kBody][static_cast<size_t>(cell)], 4);
}

TEST(PoseMaps, HeadingIsRemovedUnlessKept) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  Eigen::RowVectorXd row = resolve_base_pose(model, "frame:131_01:0").channels;
  // Turn the whole pose by 90° about the vertical axis and move it: the root
  // (Zrotation Yrotation Xrotation, positions first) gets Ry(90°)·R and Ry·p.
  const motion::Joint& root = model.skeleton().joints[0];
  ASSERT_EQ(root.channels.size(), 6u);
  ASSERT_EQ(root.channels[3], motion::Channel::Zrotation);
  ASSERT_EQ(root.channels[4], motion::Channel::Yrotation);
  Eigen::Matrix3d turn = Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  Eigen::Matrix3d R = motion::joint_rotation(root, row.data());
  Eigen::Vector3d e = (turn * R).eulerAngles(2, 1, 0) * 180.0 / std::numbers::pi;
  Eigen::Vector3d pos = turn * row.head<3>().transpose() + Eigen::Vector3d(100, 0, -50);
  Eigen::RowVectorXd turned = row;
  turned.head<3>() = pos.transpose();
  turned(3) = e(0);
  turned(4) = e(1);
  turned(5) = e(2);
  Eigen::MatrixX3d a = motion::normalized_positions(model.skeleton(), row.data(), false);
  Eigen::MatrixX3d b = motion::normalized_positions(model.skeleton(), turned.data(), false);
  Eigen::MatrixX3d c = motion::normalized_positions(model.skeleton(), turned.data(), true);
  EXPECT_NEAR(a.row(motion::pelvis_joint(model.skeleton())).norm(), 0.0, 1e-9);
  EXPECT_NEAR(c.row(motion::pelvis_joint(model.skeleton())).norm(), 0.0, 1e-9);
  double size = motion::skeleton_size(model.skeleton());
  EXPECT_LT((a - b).norm(), 1e-9 * size);  // heading removed: the same pose
  EXPECT_GT((a - c).norm(), 0.3 * size);   // kept: turned by 90°
}

TEST(PoseMaps, LevelsAndBands) {
  EXPECT_EQ(level_of(0.0, 5), 1);
  EXPECT_EQ(level_of(51.19, 5), 1);
  EXPECT_EQ(level_of(51.2, 5), 2);
  EXPECT_EQ(level_of(204.8, 5), 5);
  EXPECT_EQ(level_of(255.0, 5), 5);
  EXPECT_EQ(level_of(255.0, 1), 1);
  EXPECT_EQ(level_of(127.9, 2), 1);
  EXPECT_EQ(level_of(128.0, 2), 2);
}

TEST(PoseMaps, BaseSpecsAndTheirErrors) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  EXPECT_EQ(resolve_base_pose(model, "frame:131_03:-1").training_row, model.latent().rows() - 1);
  EXPECT_EQ(resolve_base_pose(model, "frame:1:0").training_row, model.segments()[1].first_row);
  EXPECT_EQ(resolve_base_pose(model, "rest").channels.size(), model.skeleton().channel_count);
  EXPECT_EQ(resolve_base_pose(model, "mean").channels.size(), model.skeleton().channel_count);
  // A pose from a file, placed by the inverse mapping near its training point.
  const motion::Segment& walk = model.segments()[0];
  int frame = walk.source_first_frame + 5 * walk.step;
  BasePose p = resolve_base_pose(model, "pose:" + (testing::mocap_dir() / "cmu_max/131_01.bvh").string() + ":" +
                                            std::to_string(frame));
  ASSERT_TRUE(p.latent.has_value());
  Eigen::Vector2d x5 = model.latent().row(walk.first_row + 5).head<2>().transpose();
  double spread = (model.latent().colwise().maxCoeff() - model.latent().colwise().minCoeff()).norm();
  EXPECT_LT((*p.latent - x5).norm(), 0.1 * spread);
  auto message = [&](const std::string& spec) {
    try {
      resolve_base_pose(model, spec);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("frame:nosuch:0").find("no clip 'nosuch'"), std::string::npos);
  EXPECT_NE(message("frame:131_01:999").find("out of range"), std::string::npos);
  EXPECT_NE(message("frame:131_01:x").find("not an integer"), std::string::npos);
  EXPECT_NE(message("middle").find("expected frame:CLIP:INDEX"), std::string::npos);
  EXPECT_NE(message("pose:/nonexistent.bvh:0").find("nonexistent.bvh"), std::string::npos);
  EXPECT_NE(message("pose:" + (testing::mocap_dir() / "bandai/dataset-1_run_normal_001.bvh").string() + ":0")
                .find("joints"),
            std::string::npos);
}

TEST(PoseMaps, PicturesAndJson) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  GridPoseOptions go;
  go.grid = 30;
  PoseMaps m = compute_pose_maps(model, assign_parts(model.skeleton()), resolve_base_pose(model, "mean"), 5, go);
  LatentField f = latent_field_from(m.grid, m.height);
  EXPECT_LT(f.min, f.max);
  Image latent = render_latent_picture(model, f, {});
  Image map = render_pose_map(model, m, kLeftArm, {});
  Image sheet = render_overview(model, m, f, {});
  EXPECT_GT(sheet.width(), 3 * 300);
  EXPECT_GT(latent.width(), 640);
  EXPECT_GT(map.width(), 400);
  // The overview's legend (clips, base pose, levels) wraps onto more lines
  // on a narrow sheet instead of running off its right edge: nothing is
  // drawn in the right margin below the panels, at any panel size.
  // Its clips renamed as a library's long file stems.
  nlohmann::json doc = nlohmann::json::parse(model.to_text());
  for (auto& seg : doc["segments"]) seg["name"] = "dataset-1_" + seg["name"].get<std::string>() + "_normal_001";
  const model::PoseModel library = model::PoseModel::from_text(doc.dump(), "renamed");
  for (int panel : {96, 360}) {
    SCOPED_TRACE(panel);
    OverviewOptions o;
    o.panel = panel;
    Image s = render_overview(library, m, f, o);
    const Rgb paper = s.get(s.width() - 1, s.height() - 1);
    const int legend_top = s.height() - 3 * (Image::text_height(panel >= 300 ? 2 : 1) + 10);
    int ink = 0;
    for (int y = legend_top; y < s.height(); ++y)
      for (int x = s.width() - 20; x < s.width(); ++x) ink += !(s.get(x, y) == paper);
    EXPECT_EQ(ink, 0);
  }
  nlohmann::json j = maps_to_json(m, model.skeleton());
  EXPECT_EQ(j["grid"], 30);
  EXPECT_EQ(j["maps"]["left_arm"]["b"].size(), 900u);
  EXPECT_EQ(j["height"].size(), 900u);
}

}  // namespace
}  // namespace posemap::maps
