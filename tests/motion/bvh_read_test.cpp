// The BVH reader on every shared clip (counts from the mocap README table) and
// on made-up malformed input, each of which must fail naming the line.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "base/error.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "test_support.h"

namespace posemap::motion {
namespace {

struct SharedFile {
  const char* path;
  int frames;
  double frame_time;
  int joints;
  int end_sites;
  int channels;
  PositionReading reading;
};

const SharedFile kShared[] = {
    {"cmu_mb/02_01.bvh", 344, 0.0083333, 31, 7, 96, PositionReading::Add},
    {"cmu_mb/12_01.bvh", 524, 0.0083333, 31, 7, 96, PositionReading::Add},
    {"cmu_mb/49_04.bvh", 252, 0.0083333, 31, 7, 96, PositionReading::Add},
    {"cmu_mb/01_14.bvh", 2339, 0.0083333, 31, 7, 96, PositionReading::Add},
    {"cmu_max/131_01.bvh", 994, 0.0083333, 31, 7, 96, PositionReading::Add},
    {"cmu_max/131_03.bvh", 1102, 0.0083333, 31, 7, 96, PositionReading::Add},
    {"cmu_daz/02_03.bvh", 174, 0.00833333, 43, 14, 132, PositionReading::Add},
    {"cmu_daz/salsa_10.bvh", 1198, 0.00833333, 43, 14, 132, PositionReading::Add},
    {"bandai/dataset-1_walk_normal_001.bvh", 195, 0.0333333, 22, 5, 132, PositionReading::Replace},
    {"bandai/dataset-1_walk_old_001.bvh", 285, 0.0333333, 22, 5, 132, PositionReading::Replace},
    {"bandai/dataset-1_run_normal_001.bvh", 24, 0.0333333, 22, 5, 132, PositionReading::Replace},
    {"bandai/dataset-1_dash_normal_001.bvh", 20, 0.0333333, 22, 5, 132, PositionReading::Replace},
    {"bandai/dataset-1_kick_normal_001.bvh", 358, 0.0333333, 22, 5, 132, PositionReading::Replace},
    {"bandai/dataset-1_punch_normal_001.bvh", 224, 0.0333333, 22, 5, 132, PositionReading::Replace},
    {"bandai/dataset-1_dance-short_normal_001.bvh", 1901, 0.0333333, 22, 5, 132, PositionReading::Replace},
    {"misc/sprint.bvh", 450, 0.04166667, 18, 5, 57, PositionReading::Add},
};

TEST(BvhRead, EverySharedFileHasTheReadmeCounts) {
  POSEMAP_REQUIRE_MOCAP();
  for (const SharedFile& f : kShared) {
    SCOPED_TRACE(f.path);
    BvhReport report;
    Clip clip = read_bvh(testing::mocap_dir() / f.path, {}, &report);
    int joints = 0, ends = 0;
    for (const Joint& j : clip.skeleton.joints) (j.end_site ? ends : joints)++;
    EXPECT_EQ(joints, f.joints);
    EXPECT_EQ(ends, f.end_sites);
    EXPECT_EQ(clip.skeleton.channel_count, f.channels);
    EXPECT_EQ(clip.frame_count(), f.frames);
    EXPECT_EQ(clip.frames.cols(), f.channels);
    EXPECT_DOUBLE_EQ(clip.frame_time, f.frame_time);
    EXPECT_EQ(clip.skeleton.position_reading, f.reading) << report.position_reading_reason;
    EXPECT_TRUE(report.position_reading_detected);
    EXPECT_FALSE(report.position_reading_reason.empty());
    // Parents come before children; End Sites are leaves named <parent>_end.
    for (size_t i = 0; i < clip.skeleton.joints.size(); ++i) {
      const Joint& j = clip.skeleton.joints[i];
      EXPECT_LT(j.parent, static_cast<int>(i));
      if (j.end_site) {
        ASSERT_GE(j.parent, 0);
        EXPECT_EQ(j.name, clip.skeleton.joints[static_cast<size_t>(j.parent)].name + "_end");
        EXPECT_TRUE(j.channels.empty());
      }
    }
    EXPECT_TRUE(clip.frames.allFinite());
  }
}

TEST(BvhRead, RigDetailsFromTheReadme) {
  POSEMAP_REQUIRE_MOCAP();
  const auto dir = testing::mocap_dir();
  // cmu_max: rotation order mixed within the file (18 ZYX, 12 ZXY + root).
  Clip max = read_bvh(dir / "cmu_max/131_01.bvh");
  int zyx = 0, zxy = 0;
  for (const Joint& j : max.skeleton.joints) {
    if (j.end_site) continue;
    std::vector<Channel> rot;
    for (Channel c : j.channels)
      if (is_rotation(c)) rot.push_back(c);
    if (rot == std::vector<Channel>{Channel::Zrotation, Channel::Yrotation, Channel::Xrotation}) ++zyx;
    if (rot == std::vector<Channel>{Channel::Zrotation, Channel::Xrotation, Channel::Yrotation}) ++zxy;
  }
  EXPECT_EQ(zyx, 19);  // 18 joints and the root
  EXPECT_EQ(zxy, 12);
  // cmu_mb: frame 0 is a reference T-pose; ten zero-length bones.
  BvhReport report;
  Clip mb = read_bvh(dir / "cmu_mb/02_01.bvh", {}, &report);
  EXPECT_TRUE(first_frame_is_tpose(mb));
  EXPECT_FALSE(report.warnings.empty());
  int zero_bones = 0;
  for (const Joint& j : mb.skeleton.joints)
    if (!j.end_site && j.parent >= 0 && j.offset.norm() == 0.0) ++zero_bones;
  EXPECT_EQ(zero_bones, 10);
  EXPECT_FALSE(first_frame_is_tpose(max));
  EXPECT_FALSE(first_frame_is_tpose(read_bvh(dir / "cmu_daz/02_03.bvh")));
  EXPECT_FALSE(first_frame_is_tpose(read_bvh(dir / "misc/sprint.bvh")));
  EXPECT_FALSE(first_frame_is_tpose(read_bvh(dir / "bandai/dataset-1_walk_normal_001.bvh")));
  // bandai, Replace reading: the hips are at about 90 cm, not twice that.
  Clip bandai = read_bvh(dir / "bandai/dataset-1_walk_normal_001.bvh");
  auto world = world_positions(bandai);
  int hips = bandai.skeleton.find("Hips");
  ASSERT_GE(hips, 0);
  EXPECT_GT(world[0][static_cast<size_t>(hips)].y(), 70.0);
  EXPECT_LT(world[0][static_cast<size_t>(hips)].y(), 110.0);
  // Forcing Add doubles the hip height.
  Clip added = read_bvh(dir / "bandai/dataset-1_walk_normal_001.bvh",
                        BvhReadOptions{PositionReading::Add}, &report);
  EXPECT_EQ(added.skeleton.position_reading, PositionReading::Add);
  EXPECT_FALSE(report.position_reading_detected);
  EXPECT_GT(world_positions(added)[0][static_cast<size_t>(hips)].y(), 150.0);
}

// A small valid file exercising the odd corners: names with ':' and spaces,
// a named End Site, position channels on a non-root joint, subsets of channels,
// tabs, CR line ends, "+", ".5" and scientific notation.
const char* kOdd =
    "HIERARCHY\r"
    "ROOT mixamorig:Hips\r"
    "{\r"
    "\tOFFSET 0 1.5 0\r"
    "\tCHANNELS 4 Yrotation Xposition Zposition Xrotation\r"
    "\tJOINT Left Up Leg {\r"
    "\t\tOFFSET\t.5 -1e0 +0\r"
    "\t\tCHANNELS 2 Yposition Zrotation\r"
    "\t\tEnd Site toe\r"
    "\t\t{\r"
    "\t\t\tOFFSET 0 -1 0\r"
    "\t\t}\r"
    "\t}\r"
    "\tJOINT Zero\r"
    "\t{\r"
    "\t\tOFFSET 0 0 0\r"
    "\t\tCHANNELS 0\r"
    "\t}\r"
    "}\r"
    "MOTION\r"
    "Frames:\t2\r"
    "Frame Time:\t.0083333\r"
    "10 1 2 -0.0 3e-1 4\r"
    "20\t1.5E+1 2 30 .25 -5e-400\r"
    "\r";

TEST(BvhRead, OddButValidFile) {
  Clip clip = parse_bvh(kOdd, "odd.bvh");
  ASSERT_EQ(clip.skeleton.joints.size(), 4u);
  EXPECT_EQ(clip.skeleton.joints[0].name, "mixamorig:Hips");
  EXPECT_EQ(clip.skeleton.joints[1].name, "Left Up Leg");
  EXPECT_EQ(clip.skeleton.joints[2].name, "Left Up Leg_end");
  EXPECT_TRUE(clip.skeleton.joints[2].end_site);
  EXPECT_EQ(clip.skeleton.joints[3].name, "Zero");
  EXPECT_EQ(clip.skeleton.joints[3].parent, 0);
  EXPECT_EQ(clip.skeleton.channel_count, 6);
  EXPECT_EQ(clip.skeleton.joints[1].first_channel, 4);
  EXPECT_EQ(clip.skeleton.joints[3].first_channel, 6);
  EXPECT_DOUBLE_EQ(clip.skeleton.joints[1].offset.x(), 0.5);
  EXPECT_DOUBLE_EQ(clip.frame_time, 0.0083333);
  ASSERT_EQ(clip.frame_count(), 2);
  EXPECT_DOUBLE_EQ(clip.frames(0, 4), 0.3);
  EXPECT_DOUBLE_EQ(clip.frames(1, 1), 15.0);
  EXPECT_DOUBLE_EQ(clip.frames(1, 4), 0.25);
  EXPECT_EQ(clip.name, "odd");
  // The same file with LF and with CRLF line ends reads identically.
  std::string lf = kOdd, crlf;
  for (char& c : lf)
    if (c == '\r') c = '\n';
  for (char c : lf) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  EXPECT_EQ(parse_bvh(lf, "lf.bvh").frames, clip.frames);
  EXPECT_EQ(parse_bvh(crlf, "crlf.bvh").frames, clip.frames);
}

TEST(BvhRead, DeepHierarchyIsAnErrorNotACrash) {
  std::string text = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n";
  const int depth = 200000;
  for (int i = 0; i < depth; ++i) text += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n";
  try {
    parse_bvh(text, "deep.bvh");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("deep.bvh:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("nested deeper"), std::string::npos) << e.what();
  }
}

TEST(BvhRead, ModeratelyDeepHierarchyReads) {
  std::string text = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n";
  const int depth = 500;
  for (int i = 0; i < depth; ++i) text += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n";
  for (int i = 0; i <= depth; ++i) text += "}\n";
  text += "MOTION\nFrames: 1\nFrame Time: 0.01\n5\n";
  Clip clip = parse_bvh(text, "chain.bvh");
  EXPECT_EQ(clip.skeleton.joints.size(), static_cast<size_t>(depth + 1));
  EXPECT_NEAR(world_positions(clip)[0].back().norm(), depth, 1e-6);
}

TEST(BvhRead, WideHierarchyReads) {
  // 20000 siblings: nothing in reading (detection, sizes) may be quadratic.
  std::string text = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n";
  const int width = 20000;
  for (int i = 0; i < width; ++i) text += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 1 0 0\n}\n";
  text += "}\nMOTION\nFrames: 1\nFrame Time: 0.01\n1 2 3\n";
  Clip clip = parse_bvh(text, "wide.bvh");
  EXPECT_EQ(clip.skeleton.joints.size(), static_cast<size_t>(width + 1));
  EXPECT_GE(skeleton_size(clip.skeleton), 1.0);
}

const char* kGood =
    "HIERARCHY\n"                                          // 1
    "ROOT Hips\n"                                          // 2
    "{\n"                                                  // 3
    "  OFFSET 0 0 0\n"                                     // 4
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"  // 5
    "  JOINT Spine\n"                                      // 6
    "  {\n"                                                // 7
    "    OFFSET 0 1 0\n"                                   // 8
    "    CHANNELS 3 Zrotation Yrotation Xrotation\n"       // 9
    "    End Site\n"                                       // 10
    "    {\n"                                              // 11
    "      OFFSET 0 1 0\n"                                 // 12
    "    }\n"                                              // 13
    "  }\n"                                                // 14
    "}\n"                                                  // 15
    "MOTION\n"                                             // 16
    "Frames: 2\n"                                          // 17
    "Frame Time: 0.01\n"                                   // 18
    "0 1 2 3 4 5 6 7 8\n"                                  // 19
    "1 1 2 3 4 5 6 7 8\n";                                 // 20

std::string replace_once(std::string s, const std::string& from, const std::string& to) {
  auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

struct Bad {
  const char* what;
  std::string text;
  const char* where;   // "bad.bvh:<line>"
  const char* phrase;  // part of the message
};

TEST(BvhRead, MalformedInputNamesTheLine) {
  ASSERT_NO_THROW(parse_bvh(kGood, "good.bvh"));
  const std::string g = kGood;
  const Bad cases[] = {
      {"frames too few declared", replace_once(g, "Frames: 2", "Frames: 1"), "bad.bvh:20:", "more motion lines"},
      {"frames too many declared", replace_once(g, "Frames: 2", "Frames: 3"), "bad.bvh:", "truncated"},
      {"short line", replace_once(g, "1 1 2 3 4 5 6 7 8", "1 1 2 3 4 5 6 7"), "bad.bvh:20:", "expected 9 values"},
      {"long line", replace_once(g, "0 1 2 3 4 5 6 7 8", "0 1 2 3 4 5 6 7 8 9"), "bad.bvh:19:", "found 10"},
      {"non-number", replace_once(g, "1 1 2 3 4", "1 1 x2 3 4"), "bad.bvh:20:", "expected a number, found 'x2'"},
      {"comma", replace_once(g, "1 1 2 3 4", "1 1,5 2 3 4"), "bad.bvh:20:", "found '1,5'"},
      {"nan", replace_once(g, "1 1 2 3 4", "1 nan 2 3 4"), "bad.bvh:20:", "not a finite number"},
      {"inf", replace_once(g, "0 1 2 3 4", "0 -inf 2 3 4"), "bad.bvh:19:", "not a finite number"},
      {"overflow", replace_once(g, "0 1 2 3 4", "0 1e999 2 3 4"), "bad.bvh:19:", "not a finite number"},
      {"nan offset", replace_once(g, "OFFSET 0 1 0\n    CH", "OFFSET 0 NaN 0\n    CH"), "bad.bvh:8:", "finite"},
      {"short offset", replace_once(g, "OFFSET 0 1 0\n    CH", "OFFSET 0 1\n    CH"), "bad.bvh:8:", "3 numbers"},
      {"extra brace", replace_once(g, "  }\n}\n", "  }\n}\n}\n"), "bad.bvh:16:", "unbalanced"},
      {"missing brace", replace_once(g, "  }\n}\n", "  }\n"), "bad.bvh:15:", "expected '}' closing Hips"},
      {"unknown channel", replace_once(g, "Zrotation Yrotation Xrotation\n    End", "Zrotation Wrotation Xrotation\n    End"),
       "bad.bvh:9:", "unknown channel 'Wrotation'"},
      {"channel count", replace_once(g, "CHANNELS 3", "CHANNELS 4"), "bad.bvh:9:", "declares 4 channels but lists 3"},
      {"duplicate channel", replace_once(g, "CHANNELS 3 Zrotation Yrotation", "CHANNELS 3 Zrotation Zrotation"),
       "bad.bvh:9:", "listed twice"},
      {"missing MOTION", g.substr(0, g.find("MOTION")), "bad.bvh:", "missing MOTION"},
      {"brace in name", replace_once(g, "JOINT Spine", "JOINT Spine{{"), "bad.bvh:6:", "contains a brace"},
      // Issue 25: names are UTF-8 text (the model file is JSON); Latin-1 and NUL are refused.
      {"latin-1 name", replace_once(g, "JOINT Spine", "JOINT Sp\xEEne"), "bad.bvh:6:",
       "joint name 'Sp\\xEEne' is not UTF-8 text (byte 0xEE at position 3)"},
      {"nul in name", replace_once(g, "JOINT Spine", std::string("JOINT Sp\0ine", 12)), "bad.bvh:6:",
       "joint name 'Sp\\x00ine' contains a NUL byte"},
      {"duplicate name", replace_once(g, "JOINT Spine", "JOINT Hips"), "bad.bvh:6:", "duplicate joint name 'Hips' (first defined at line 2)"},
      {"truncated hierarchy", g.substr(0, g.find("    End Site")), "bad.bvh:", "truncated"},
      {"truncated line", g.substr(0, g.size() - 4), "bad.bvh:20:", "expected 9 values"},
      {"truncated header", g.substr(0, g.find("Frame Time")), "bad.bvh:", "Frame Time"},
      {"absurd frames", replace_once(g, "Frames: 2", "Frames: 2000000000"), "bad.bvh:", "truncated"},
      {"huge frames", replace_once(g, "Frames: 2", "Frames: 99999999999999999999"), "bad.bvh:17:", "absurd"},
      {"negative frames", replace_once(g, "Frames: 2", "Frames: -2"), "bad.bvh:17:", "non-negative whole number"},
      {"bad frame time", replace_once(g, "Frame Time: 0.01", "Frame Time: fast"), "bad.bvh:18:", "Frame Time"},
      {"zero frame time", replace_once(g, "Frame Time: 0.01", "Frame Time: 0"), "bad.bvh:18:", "positive"},
      {"no hierarchy", replace_once(g, "HIERARCHY", "HIERARCHIES"), "bad.bvh:1:", "expected HIERARCHY"},
      {"empty", "", "bad.bvh:1:", "empty file"},
      {"unknown keyword", replace_once(g, "    End Site", "    Endsite"), "bad.bvh:10:", "found 'Endsite'"},
      {"no offset", replace_once(g, "      OFFSET 0 1 0\n", ""), "bad.bvh:12:", "has no OFFSET"},
      {"missing open brace", replace_once(g, "  JOINT Spine\n  {\n", "  JOINT Spine\n"), "bad.bvh:7:", "expected '{'"},
      {"channels on end site", replace_once(g, "      OFFSET 0 1 0\n", "      OFFSET 0 1 0\n CHANNELS 1 Xrotation\n"),
       "bad.bvh:13:", "End Site cannot have CHANNELS"},
  };
  for (const Bad& c : cases) {
    SCOPED_TRACE(c.what);
    try {
      parse_bvh(c.text, "bad.bvh");
      ADD_FAILURE() << "no error for: " << c.what;
    } catch (const Error& e) {
      std::string msg = e.what();
      EXPECT_EQ(msg.rfind(c.where, 0), 0u) << msg;
      EXPECT_NE(msg.find(c.phrase), std::string::npos) << msg;
    }
  }
}

TEST(BvhRead, AbsurdFrameCountDoesNotAllocate) {
  // A declared count that would need terabytes: the reader must read the one
  // line there is and report the mismatch (under ASan a huge reserve aborts).
  std::string text = std::string(kGood);
  text = replace_once(text, "Frames: 2", "Frames: 2147483647");
  try {
    parse_bvh(text, "absurd.bvh");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("file ends after 2 of the 2147483647 frames"), std::string::npos)
        << e.what();
  }
}

// Issue 25: a clip's name comes from its file name, and goes into the model
// file: a Latin-1 file name is escaped, a UTF-8 one kept.
TEST(BvhRead, ClipNamesFromFileNamesAreUtf8) {
  EXPECT_EQ(parse_bvh(kGood, "/data/caf\xE9.bvh").name, "caf\\xE9");
  EXPECT_EQ(parse_bvh(kGood, "/data/caf\xE9.bvh").source_path, "/data/caf\xE9.bvh");
  EXPECT_EQ(parse_bvh(kGood, "/data/caf\xC3\xA9.bvh").name, "caf\xC3\xA9");
  EXPECT_NO_THROW(parse_bvh(replace_once(kGood, "JOINT Spine", "JOINT \xC3\x89pine"), "utf8.bvh"));
}

TEST(BvhRead, ReadErrorsNameTheFile) {
  try {
    read_bvh("/nonexistent/dir/x.bvh");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/x.bvh"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace posemap::motion
