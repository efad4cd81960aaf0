// Issue 11's target on real clips: trained on the first 70% of a clip, the
// inverse mapping brings the last 30% back at least as well as the nearest
// training frame and better than PCA to 2-D, in the same features (mean and
// p95 of the per-joint world error).  bench/bench_heldout prints every rig.
#include "model/heldout.h"

#include <gtest/gtest.h>

#include "motion/bvh.h"
#include "test_support.h"

namespace posemap::model {
namespace {

void expect_target(const char* rel, motion::EncodingKind kind, int every = 1) {
  motion::Clip clip = motion::read_bvh(testing::mocap_dir() / rel);
  HeldOutOptions o;
  o.encoding = kind;
  o.every = every;
  o.cm_per_unit = shared_rig_cm_per_unit(rel);
  o.project.threads = 2;
  HeldOutResult r = held_out_evaluation(clip, o);
  SCOPED_TRACE(::testing::Message() << rel << " " << motion::encoding_name(kind) << ": posemap " << r.posemap.mean
                                    << " / " << r.posemap.p95 << ", nearest " << r.nearest.mean << " / "
                                    << r.nearest.p95 << ", PCA-2 " << r.pca2.mean << " / " << r.pca2.p95);
  EXPECT_GT(r.test_rows, 40);
  EXPECT_LE(r.posemap.mean, r.nearest.mean);
  EXPECT_LE(r.posemap.p95, r.nearest.p95);
  EXPECT_LT(r.posemap.mean, r.pca2.mean);
  EXPECT_LT(r.posemap.p95, r.pca2.p95);
}

TEST(HeldOut, BandaiWalkBeatsTheNearestFrameAndPca) {
  POSEMAP_REQUIRE_MOCAP();
  expect_target("bandai/dataset-1_walk_normal_001.bvh", motion::EncodingKind::Continuous);
}

TEST(HeldOut, SprintBeatsTheNearestFrameAndPca) {
  POSEMAP_REQUIRE_MOCAP();
  expect_target("misc/sprint.bvh", motion::EncodingKind::Continuous, 2);
}

// The rigs where x*(y) alone lost to the nearest frame (docs/inverse-mapping.md):
// the joint guard and polish (eqs. I4-I5) bring them under it.
TEST(HeldOut, DazRunBeatsTheNearestFrameAndPca) {
  POSEMAP_REQUIRE_MOCAP();
  expect_target("cmu_daz/02_03.bvh", motion::EncodingKind::Continuous);
}

TEST(HeldOut, CmuMaxHopWithThePaperEncodingBeatsTheNearestFrameAndPca) {
  POSEMAP_REQUIRE_MOCAP();
  expect_target("cmu_max/131_03.bvh", motion::EncodingKind::Paper, 4);
}

}  // namespace
}  // namespace posemap::model
