#include "motion/encoding.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <numbers>
#include <vector>

#include "base/error.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/fk.h"
#include "motion/fk_runtime.h"
#include "test_support.h"

namespace posemap::motion {
namespace {

std::vector<std::filesystem::path> shared_files() {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(testing::mocap_dir()))
    if (e.path().extension() == ".bvh") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

// Largest distance between the world joint positions of two frame matrices
// on one skeleton.
double max_position_error(const Skeleton& s, const FrameMatrix& a, const FrameMatrix& b) {
  Clip ca, cb;
  ca.skeleton = cb.skeleton = s;
  ca.frames = a;
  cb.frames = b;
  auto pa = world_positions(ca), pb = world_positions(cb);
  double worst = 0.0;
  for (size_t f = 0; f < pa.size(); ++f)
    for (size_t j = 0; j < pa[f].size(); ++j) worst = std::max(worst, (pa[f][j] - pb[f][j]).norm());
  return worst;
}

// Decodes each segment from its own root start and stacks the frames.
FrameMatrix decode_segments(const Encoding& enc, const Dataset& data, const Eigen::MatrixXd& y) {
  FrameMatrix out(data.rows(), data.skeleton.channel_count);
  for (size_t s = 0; s < data.segments.size(); ++s) {
    const Segment& seg = data.segments[s];
    out.middleRows(seg.first_row, seg.rows) =
        enc.decode(y.middleRows(seg.first_row, seg.rows), enc.root_start(data, static_cast<int>(s)));
  }
  return out;
}

// A one-joint-plus-end-site clip with the given channel layout.
Clip tiny_clip(const std::vector<Channel>& channels, const FrameMatrix& frames) {
  Clip c;
  c.name = "tiny";
  Joint root;
  root.name = "Hips";
  root.channels = channels;
  Joint end;
  end.name = "Hips_end";
  end.parent = 0;
  end.offset = Eigen::Vector3d(0, 10, 0);
  end.end_site = true;
  end.first_channel = static_cast<int>(channels.size());
  c.skeleton.joints = {root, end};
  c.skeleton.channel_count = static_cast<int>(channels.size());
  c.frames = frames;
  return c;
}

TEST(Encoding, DecodesEverySharedFileExactly) {
  POSEMAP_REQUIRE_MOCAP();
  auto files = shared_files();
  ASSERT_GE(files.size(), 16u);
  for (const auto& path : files) {
    Clip clip = read_bvh(path);
    // Long clips: every 4th frame keeps the test fast and still covers every
    // rig and most of each motion; the velocity form then spans 4 frames.
    DatasetOptions opt;
    opt.drop_tpose = false;
    opt.every = clip.frame_count() > 400 ? 4 : 1;
    Dataset data = build_dataset({clip}, opt);
    const double tol = 1e-6 * skeleton_size(data.skeleton);
    for (EncodingKind kind : {EncodingKind::Paper, EncodingKind::Continuous}) {
      Encoding enc = Encoding::fit(kind, data);
      Eigen::MatrixXd y = enc.encode(data);
      ASSERT_EQ(y.rows(), data.rows());
      ASSERT_EQ(y.cols(), enc.feature_count());
      ASSERT_TRUE(y.allFinite()) << path;
      FrameMatrix back = decode_segments(enc, data, y);
      double err = max_position_error(data.skeleton, data.frames, back);
      EXPECT_LE(err, tol) << path << " " << encoding_name(kind) << " error " << err;
      if (kind == EncodingKind::Continuous) {
        EXPECT_EQ(enc.up_axis(), 1) << path;  // Y is up on every shared rig
        EXPECT_GE(enc.motion_root(), 0) << path;
      }
    }
  }
}

TEST(Encoding, BandaiMovingRootIsHipsAndOffsetChannelsAreDropped) {
  POSEMAP_REQUIRE_MOCAP();
  // The run keeps its travel in joint_Root and its sway in Hips; the walk
  // moves Hips only.  Either way the body's frame is the Hips.
  Clip run = read_bvh(testing::mocap_dir() / "bandai/dataset-1_run_normal_001.bvh");
  Dataset run_data = build_dataset({run});
  Encoding run_enc = Encoding::fit(EncodingKind::Continuous, run_data);
  EXPECT_EQ(run_data.skeleton.joints[static_cast<size_t>(run_enc.motion_root())].name, "Hips");
  Clip clip = read_bvh(testing::mocap_dir() / "bandai/dataset-1_walk_normal_001.bvh");
  Dataset data = build_dataset({clip});
  Encoding paper = Encoding::fit(EncodingKind::Paper, data);
  Encoding cont = Encoding::fit(EncodingKind::Continuous, data);
  EXPECT_EQ(data.skeleton.joints[static_cast<size_t>(cont.motion_root())].name, "Hips");
  // 22 joints × 6 channels; all position channels but the Hips' repeat the
  // OFFSET and joint_Root is all zero, so at most 3 + 21×3 survive.
  EXPECT_LE(paper.feature_count(), 3 + 21 * 3);
  for (const auto& name : paper.feature_names()) {
    if (name.find("position") != std::string::npos) {
      EXPECT_EQ(name.rfind("Hips.", 0), 0u) << name;
    }
  }
}

TEST(Encoding, MultiSegmentDatasetDecodesPerSegment) {
  POSEMAP_REQUIRE_MOCAP();
  // Two clips of one subject (one skeleton), with mixed rotation orders.
  Clip a = read_bvh(testing::mocap_dir() / "cmu_max/131_01.bvh");
  Clip b = read_bvh(testing::mocap_dir() / "cmu_max/131_03.bvh");
  DatasetOptions opt;
  opt.every = 6;
  Dataset data = build_dataset({a, b}, opt);
  ASSERT_EQ(data.segments.size(), 2u);
  for (EncodingKind kind : {EncodingKind::Paper, EncodingKind::Continuous}) {
    Encoding enc = Encoding::fit(kind, data);
    Eigen::MatrixXd y = enc.encode(data);
    FrameMatrix back = decode_segments(enc, data, y);
    EXPECT_LE(max_position_error(data.skeleton, data.frames, back), 1e-6 * skeleton_size(data.skeleton));
  }
}

TEST(Encoding, ConstantChannelsAreDroppedAndRestored) {
  // Root: X moves, Y constant 5, Z constant 0; rotations: Z moves, X
  // constant 30 degrees, Y constant.
  FrameMatrix f(4, 6);
  f << 0, 5, 0, 10, 30, -7,  //
      1, 5, 0, 20, 30, -7,   //
      2, 5, 0, 30, 30, -7,   //
      3, 5, 0, 40, 30, -7;
  Clip clip = tiny_clip({Channel::Xposition, Channel::Yposition, Channel::Zposition, Channel::Zrotation,
                         Channel::Xrotation, Channel::Yrotation},
                        f);
  DatasetOptions opt;
  opt.drop_tpose = false;
  Dataset data = build_dataset({clip}, opt);
  Encoding enc = Encoding::fit(EncodingKind::Paper, data);
  ASSERT_EQ(enc.feature_count(), 2);
  EXPECT_EQ(enc.feature_names(), (std::vector<std::string>{"Hips.Xposition", "Hips.Zrotation"}));
  Eigen::MatrixXd y = enc.encode(data);
  EXPECT_NEAR(y(3, 1), 40.0 * std::numbers::pi / 180.0, 1e-12);
  FrameMatrix back = enc.decode(y);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 6; ++c) EXPECT_NEAR(back(r, c), f(r, c), 1e-9) << r << "," << c;
  Eigen::RowVectorXd pose = enc.decode_pose(y.row(2));
  for (int c = 0; c < 6; ++c) EXPECT_NEAR(pose[c], f(2, c), 1e-9);
}

TEST(Encoding, ChannelNearPlusMinus180DoesNotSplit) {
  // A yaw that hovers around ±180° (the file writes it wrapped to ±180) in
  // two clips: each encoded column must stay one tight cluster.
  auto make = [](double phase, const std::string& name) {
    FrameMatrix f(40, 6);
    for (int r = 0; r < 40; ++r) {
      double yaw = 180.0 + 8.0 * std::sin(0.3 * r + phase);
      if (yaw > 180.0) yaw -= 360.0;
      f.row(r) << 0.1 * r, 90.0, 0.0, yaw, 5.0 * std::cos(0.2 * r), 170.0 + 15.0 * std::sin(0.25 * r + phase);
      if (f(r, 5) > 180.0) f(r, 5) -= 360.0;
    }
    Clip c = tiny_clip({Channel::Xposition, Channel::Yposition, Channel::Zposition, Channel::Yrotation,
                        Channel::Xrotation, Channel::Zrotation},
                       f);
    c.name = name;
    return c;
  };
  DatasetOptions opt;
  opt.drop_tpose = false;
  Dataset data = build_dataset({make(0.0, "a"), make(2.0, "b")}, opt);
  Encoding enc = Encoding::fit(EncodingKind::Paper, data);
  Eigen::MatrixXd y = enc.encode(data);
  auto names = enc.feature_names();
  for (const char* ch : {"Hips.Yrotation", "Hips.Zrotation"}) {
    auto it = std::find(names.begin(), names.end(), ch);
    ASSERT_NE(it, names.end());
    auto col = y.col(it - names.begin());
    double range = col.maxCoeff() - col.minCoeff();
    EXPECT_LT(range, 35.0 * std::numbers::pi / 180.0) << ch << " splits: range " << range;
    EXPECT_NEAR(std::abs(col.mean()), std::numbers::pi, 0.3) << ch;
  }
  // The raw column does split (that is what the test is about).
  EXPECT_GT(data.frames.col(3).maxCoeff() - data.frames.col(3).minCoeff(), 300.0);
  FrameMatrix back = decode_segments(enc, data, y);
  EXPECT_LE(max_position_error(data.skeleton, data.frames, back), 1e-9);
}

// exp_rotation (its series below π, sincos beyond) against Eigen's
// AngleAxis, over angles from 0 through the switch at π to 3π, tiny ones
// included: the same rotation to a few units of the last place.
TEST(Encoding, ExpRotationIsTheAngleAxisRotation) {
  std::uint64_t state = 99;
  auto uniform = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * 0x1.0p-53;
  };
  double below = 0.0, above = 0.0;  // worst element error, θ ≤ π and θ > π
  for (int i = 0; i < 20000; ++i) {
    Eigen::Vector3d axis(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5);
    axis.normalize();
    double angle = i < 100 ? 1e-12 * i : i < 200 ? std::numbers::pi * (1.0 + 1e-9 * (i - 150)) : 3.0 * std::numbers::pi * uniform();
    const Eigen::Matrix3d want = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    const double e = (exp_rotation(angle * axis) - want).cwiseAbs().maxCoeff();
    (angle <= std::numbers::pi ? below : above) = std::max(angle <= std::numbers::pi ? below : above, e);
  }
  // sin and cos of θ/2 (the earlier code, and the branch beyond π) reach
  // 1.1·10⁻¹⁵ below π and 3.4·10⁻¹⁵ beyond it on these angles.
  EXPECT_LT(below, 1.5e-15);
  EXPECT_LT(above, 4e-15);
  EXPECT_EQ(exp_rotation(Eigen::Vector3d::Zero()), Eigen::Matrix3d::Identity());
}

TEST(Encoding, ExpRotationsAreExpRotationBitForBit) {
  std::uint64_t state = 7;
  auto uniform = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * 0x1.0p-53;
  };
  // Batches of every length around the block of 8, angles 0 to 3π (either
  // branch, and mixed within one block).
  for (int n = 0; n <= 19; ++n) {
    std::vector<double> v(static_cast<size_t>(3 * n));
    for (int i = 0; i < n; ++i) {
      Eigen::Vector3d axis(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5);
      const double angle = i == 0 ? 0.0 : 3.0 * std::numbers::pi * uniform();
      Eigen::Map<Eigen::Vector3d>(v.data() + 3 * i) = angle * axis.normalized();
    }
    std::vector<Eigen::Matrix3d> got(static_cast<size_t>(n), Eigen::Matrix3d::Constant(7.0));
    exp_rotations(v.data(), n, got.data());
    for (int i = 0; i < n; ++i) {
      const Eigen::Matrix3d want = exp_rotation(Eigen::Map<const Eigen::Vector3d>(v.data() + 3 * i));
      EXPECT_EQ(got[static_cast<size_t>(i)], want) << "n = " << n << ", vector " << i;
    }
  }
}

TEST(Encoding, ExpMapStaysContinuousThroughPi) {
  // A rotation about one axis sweeping through 180°: the exp map must not
  // jump from +π·n to −π·n.
  FrameMatrix f(30, 6);
  for (int r = 0; r < 30; ++r) {
    double a = 150.0 + 2.0 * r;  // 150 .. 208
    if (a > 180.0) a -= 360.0;
    f.row(r) << 0.5 * r, 90.0, 0.0, 0.0, 10.0, a;  // Z X Y order: yaw about Y
  }
  Clip clip = tiny_clip({Channel::Xposition, Channel::Yposition, Channel::Zposition, Channel::Zrotation,
                         Channel::Xrotation, Channel::Yrotation},
                        f);
  // A child joint with the same channels so a non-root exp map is tested too.
  Joint child = clip.skeleton.joints[0];
  child.name = "Chest";
  child.parent = 0;
  child.offset = Eigen::Vector3d(0, 5, 0);
  child.channels = {Channel::Zrotation, Channel::Xrotation, Channel::Yrotation};
  child.first_channel = 6;
  clip.skeleton.joints.insert(clip.skeleton.joints.begin() + 1, child);
  clip.skeleton.joints[2].parent = 1;
  clip.skeleton.joints[2].first_channel = 9;
  clip.skeleton.channel_count = 9;
  FrameMatrix g(30, 9);
  g.leftCols(6) = f;
  g.rightCols(3) = f.rightCols(3);
  clip.frames = g;
  DatasetOptions opt;
  opt.drop_tpose = false;
  Dataset data = build_dataset({clip}, opt);
  Encoding enc = Encoding::fit(EncodingKind::Continuous, data);
  Eigen::MatrixXd y = enc.encode(data);
  auto names = enc.feature_names();
  int rotation_columns = 0;
  for (size_t c = 0; c < names.size(); ++c) {
    if (names[c].find("exp_") == std::string::npos && names[c].find("tilt_") == std::string::npos) continue;
    ++rotation_columns;
    for (Eigen::Index r = 1; r < y.rows(); ++r)
      EXPECT_LT(std::abs(y(r, static_cast<Eigen::Index>(c)) - y(r - 1, static_cast<Eigen::Index>(c))), 0.1)
          << names[c] << " jumps at row " << r;
  }
  EXPECT_GE(rotation_columns, 3);
  FrameMatrix back = decode_segments(enc, data, y);
  EXPECT_LE(max_position_error(data.skeleton, data.frames, back), 1e-9);
}

TEST(Encoding, EulerRoundTripInEveryOrderIncludingGimbalLock) {
  std::vector<std::array<int, 3>> orders = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& axes : orders)
    for (double mid : {0.3, -1.2, std::numbers::pi / 2, -std::numbers::pi / 2, 2.5}) {
      Eigen::Vector3d e(0.7, mid, -2.1);
      Eigen::Matrix3d r = euler_to_matrix(axes, e);
      Eigen::Vector3d back = matrix_to_euler(r, axes, e);
      EXPECT_LT((euler_to_matrix(axes, back) - r).norm(), 1e-12);
      if (std::abs(std::abs(mid) - std::numbers::pi / 2) > 1e-3) {
        EXPECT_LT((back - e).norm(), 1e-9);
      }
    }
}

TEST(Encoding, JsonRoundTripIsBitExact) {
  POSEMAP_REQUIRE_MOCAP();
  for (const char* file : {"cmu_max/131_03.bvh", "bandai/dataset-1_dash_normal_001.bvh"}) {
    Clip clip = read_bvh(testing::mocap_dir() / file);
    DatasetOptions opt;
    opt.every = 5;
    Dataset data = build_dataset({clip}, opt);
    for (EncodingKind kind : {EncodingKind::Paper, EncodingKind::Continuous}) {
      Encoding enc = Encoding::fit(kind, data);
      std::string text = enc.to_json().dump();
      Encoding back = Encoding::from_json(nlohmann::json::parse(text));
      EXPECT_EQ(back.to_json().dump(), text);
      EXPECT_EQ(back.feature_names(), enc.feature_names());
      Eigen::MatrixXd y = enc.encode(data);
      Eigen::MatrixXd y2 = back.encode(data);
      EXPECT_TRUE((y.array() == y2.array()).all()) << file;
      FrameMatrix d1 = enc.decode(y, enc.root_start(data, 0));
      FrameMatrix d2 = back.decode(y, back.root_start(data, 0));
      EXPECT_TRUE((d1.array() == d2.array()).all()) << file;
    }
  }
}

TEST(Encoding, JsonErrorsNameTheField) {
  FrameMatrix f(3, 3);
  f << 0, 0, 0, 1, 2, 3, 2, 4, 1;
  Clip clip = tiny_clip({Channel::Zrotation, Channel::Xrotation, Channel::Yrotation}, f);
  DatasetOptions opt;
  opt.drop_tpose = false;
  Encoding enc = Encoding::fit(EncodingKind::Paper, build_dataset({clip}, opt));
  auto expect_error = [&](nlohmann::json j, const std::string& needle) {
    try {
      Encoding::from_json(j);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  nlohmann::json j = enc.to_json();
  auto k = j;
  k.erase("constant");
  expect_error(k, "'constant'");
  k = j;
  k["kind"] = "fancy";
  expect_error(k, "'kind'");
  k = j;
  k["skeleton"]["joints"][0]["channels"][1] = "Wrotation";
  expect_error(k, "skeleton.joints[0].channels[1]");
  k = j;
  k["kept"] = {0, 99};
  expect_error(k, "kept[1]");
  k = j;
  k["frame_time"] = "fast";
  expect_error(k, "'frame_time'");
}

TEST(Encoding, DecodePoseOfContinuousPutsRootAtOrigin) {
  POSEMAP_REQUIRE_MOCAP();
  Clip clip = read_bvh(testing::mocap_dir() / "cmu_mb/02_01.bvh");
  DatasetOptions opt;
  opt.every = 8;
  Dataset data = build_dataset({clip}, opt);
  Encoding enc = Encoding::fit(EncodingKind::Continuous, data);
  Eigen::MatrixXd y = enc.encode(data);
  Eigen::RowVectorXd pose = enc.decode_pose(y.row(10));
  WorldPose wp, orig;
  forward_kinematics(data.skeleton, pose.data(), wp);
  forward_kinematics(data.skeleton, data.frames.row(10).data(), orig);
  int root = enc.motion_root();
  EXPECT_NEAR(wp.position[static_cast<size_t>(root)].x(), 0.0, 1e-9);
  EXPECT_NEAR(wp.position[static_cast<size_t>(root)].z(), 0.0, 1e-9);
  EXPECT_NEAR(wp.position[static_cast<size_t>(root)].y(), orig.position[static_cast<size_t>(root)].y(), 1e-9);
  // Same body shape: distances from the root to every joint are unchanged.
  for (size_t j = 0; j < wp.position.size(); ++j)
    EXPECT_NEAR((wp.position[j] - wp.position[0]).norm(), (orig.position[j] - orig.position[0]).norm(), 1e-6);
}

// decode_pose_local is decode_pose without the Euler angles: FK of its local
// transforms gives FK of decode_pose's channels, on every shared file, in
// both encodings, for training rows and for rows off the data (features
// moved by a deterministic amount, as the maps' grid cells are).
TEST(Encoding, DecodePoseLocalIsDecodePoseThroughFk) {
  POSEMAP_REQUIRE_MOCAP();
  for (const auto& path : shared_files()) {
    Clip clip = read_bvh(path);
    DatasetOptions opt;
    opt.every = clip.frame_count() > 400 ? 8 : 2;
    Dataset data = build_dataset({clip}, opt);
    const CompiledSkeleton fk(data.skeleton);
    const double tol = 1e-9 * skeleton_size(data.skeleton);
    for (EncodingKind kind : {EncodingKind::Paper, EncodingKind::Continuous}) {
      Encoding enc = Encoding::fit(kind, data);
      const Eigen::MatrixXd y = enc.encode(data);
      std::vector<Eigen::Vector3d> pa, pb;
      std::vector<Eigen::Matrix3d> ra, rb;
      LocalPose local;
      double worst = 0.0;
      for (Eigen::Index r = 0; r < y.rows(); r += 5) {
        for (double shift : {0.0, 0.3}) {
          Eigen::RowVectorXd row = y.row(r);
          for (Eigen::Index k = 0; k < row.size(); ++k) row(k) += shift * std::sin(0.7 * static_cast<double>(k + r));
          const Eigen::RowVectorXd channels = enc.decode_pose(row);
          fk.world(channels.data(), pa, ra);
          enc.decode_pose_local(row, fk, local);
          fk.world(local, pb, rb);
          for (size_t j = 0; j < pa.size(); ++j) worst = std::max(worst, (pa[j] - pb[j]).norm());
        }
      }
      EXPECT_LE(worst, tol) << path << " " << encoding_name(kind);
    }
  }
}

}  // namespace
}  // namespace posemap::motion
