// The sparse model through the built CLI: `train DIR --model sparse` on the
// built-in samples in a folder tree (with an unreadable clip and, when the
// shared clips are present, one of another rig, both skipped and reported),
// then maps, query, synth, project and reconstruct on the sparse model; and
// the estimate printed before training.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "base/atomic_file.h"
#include "cli_runner.h"
#include "model/pose_model.h"
#include "test_support.h"

namespace posemap {
namespace {

namespace fs = std::filesystem;

// shq, run, CliResult, mocap_dir, ... (cli_runner.h, test_support.h).
using namespace testing;

TEST(CliSparse, TrainsAFolderAndEveryCommandUsesTheModel) {
  fs::path dir = fs::temp_directory_path() / fmt::format("posemap_cli_sparse_{}", ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir / "lib" / "more");
  CliResult r = run(fmt::format("samples -o {}", shq((dir / "lib").string())));
  ASSERT_EQ(r.code, 0) << r.output;
  // One clip one level down, a broken file and (if present) another rig.
  fs::rename(dir / "lib" / "climb_ladder.bvh", dir / "lib" / "more" / "climb_ladder.bvh");
  write_file_atomic(dir / "lib" / "more" / "broken.bvh", "HIERARCHY\nROOT Hips\n{\n");
  fs::path other = testing::mocap_dir() / "cmu_mb" / "02_01.bvh";
  bool have_other = fs::exists(other);
  if (have_other) fs::copy_file(other, dir / "lib" / "more" / "other_rig.bvh");

  std::string model = (dir / "sparse.json").string();
  r = run(fmt::format("train {} --model sparse --inducing 24 --iterations 30 -o {}", shq((dir / "lib").string()),
                      shq(model)));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("skipped " + (dir / "lib" / "more" / "broken.bvh").string() + ": unreadable"),
            std::string::npos)
      << r.output;
  if (have_other) {
    EXPECT_NE(r.output.find("other_rig.bvh: another rig"), std::string::npos) << r.output;
  }
  EXPECT_NE(r.output.find("training a sparse GP (M = 24)"), std::string::npos) << r.output;
  nlohmann::json j = nlohmann::json::parse(read_file(model));
  EXPECT_EQ(j["version"], 2);
  EXPECT_EQ(j["gp"]["kind"], "sparse");
  EXPECT_EQ(j["gp"]["inducing"].size(), 24u);
  EXPECT_EQ(j["segments"].size(), 3u);  // walk, jump_down, climb_ladder
  EXPECT_EQ(j["training"]["model"], "sparse");

  fs::path maps = dir / "maps";
  r = run(fmt::format("maps {} --base frame:walk:0 -o {} --grid 40 --size 200", shq(model), shq(maps.string())));
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(maps));
  r = run(fmt::format("query {} --labels L0,L0,L0,L0,L5 --base frame:walk:0 --grid 40 --json", shq(model)), false);
  EXPECT_EQ(r.code, 0) << r.output;
  r = run(fmt::format("synth {} --key frame:walk:0 --key frame:jump_down:10 -o {}", shq(model),
                      shq((dir / "synth.bvh").string())));
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "synth.bvh"));
  r = run(fmt::format("project {} {} --frames 0:5 --json", shq(model), shq((dir / "lib" / "walk.bvh").string())),
          false);
  EXPECT_EQ(r.code, 0) << r.output;
  r = run(fmt::format("reconstruct {} --at 0,0 -o {}", shq(model), shq((dir / "pose.bvh").string())));
  EXPECT_EQ(r.code, 0) << r.output;

  // The dense model on the same folder says what it is going to cost first.
  r = run(fmt::format("train {} --model dense --every 8 --iterations 2 -o {}", shq((dir / "lib").string()),
                      shq((dir / "dense.json").string())));
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("training a dense GP"), std::string::npos) << r.output;
  fs::remove_all(dir);
}

// A matrix as text and as numpy.save's .npy (C order) trains the same
// binary model, projects its rows (project --matrix) and --resume from that
// .npz goes on training.
TEST(CliSparse, TrainsANpyMatrixToABinaryModelThatResumes) {
  fs::path dir = fs::temp_directory_path() / fmt::format("posemap_cli_npy_{}", ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  const int rows = 120, cols = 4;
  std::string text, data;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const double v = std::sin(0.1 * r * (c + 1)) + 0.25 * c;
      text += fmt::format("{} ", v);
      data.append(reinterpret_cast<const char*>(&v), 8);
    }
    text += "\n";
  }
  std::string dict = fmt::format("{{'descr': '<f8', 'fortran_order': False, 'shape': ({}, {}), }}", rows, cols);
  dict.append(63 - (10 + dict.size()) % 64, ' ');
  std::string npy = "\x93NUMPY\x01";
  npy += '\0';
  npy += static_cast<char>(dict.size() + 1);
  npy += '\0';
  write_file_atomic(dir / "m.npy", npy + dict + "\n" + data);
  write_file_atomic(dir / "m.txt", text);
  for (const char* in : {"m.npy", "m.txt"}) {
    CliResult r = run(fmt::format("train --matrix {} --model sparse --inducing 10 --iterations 5 -o {}.npz",
                                  shq((dir / in).string()), shq((dir / in).string())));
    ASSERT_EQ(r.code, 0) << r.output;
  }
  const std::string a = (dir / "m.npy.npz").string(), b = (dir / "m.txt.npz").string();
  const Eigen::MatrixXd X = model::PoseModel::load(b).latent();
  EXPECT_TRUE(model::PoseModel::load(a).latent() == X);
  // project --matrix maps its rows (text or .npy alike), the same on 1 and 2 threads.
  CliResult p1 = run(fmt::format("project {} --matrix {} --threads 1 --json", shq(a), shq((dir / "m.npy").string())), false);
  ASSERT_EQ(p1.code, 0) << p1.output;
  const nlohmann::json j1 = nlohmann::json::parse(p1.output);
  EXPECT_EQ(j1["frames"].size(), static_cast<std::size_t>(rows));
  EXPECT_EQ(j1["frames"][7]["frame"], 7);
  CliResult p2 = run(fmt::format("project {} --matrix {} --threads 2 --json", shq(a), shq((dir / "m.txt").string())), false);
  ASSERT_EQ(p2.code, 0) << p2.output;
  const nlohmann::json j2 = nlohmann::json::parse(p2.output);
  for (int i = 0; i < rows; ++i) EXPECT_EQ(j1["frames"][i]["latent"], j2["frames"][i]["latent"]) << "row " << i;
  CliResult pc = run(fmt::format("project {} {}", shq(a), shq((source_dir() / "samples" / "walk.bvh").string())));
  EXPECT_NE(pc.code, 0);
  EXPECT_NE(pc.output.find("needs a motion model"), std::string::npos) << pc.output;
  CliResult r = run(fmt::format("train --resume {0} -o {0} --iterations 3 --json", shq(a)), false);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(nlohmann::json::parse(r.output)["iterations"], 3);
  EXPECT_FALSE(model::PoseModel::load(a).latent() == X);  // trained on
  r = run(fmt::format("latent {} -o {}", shq(a), shq((dir / "latent.png").string())));
  EXPECT_EQ(r.code, 0) << r.output;
  // A text file named .npy is refused, naming it.
  write_file_atomic(dir / "fake.npy", text);
  r = run(fmt::format("train --matrix {} --model sparse -o {}", shq((dir / "fake.npy").string()),
                      shq((dir / "x.npz").string())));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("fake.npy: not a .npy file"), std::string::npos) << r.output;
  fs::remove_all(dir);
}

// A run estimated over --max-hours is refused before training, with the
// figure and what would fit (5e-6 h is 18 ms: a few times below this run's
// estimate of about 0.08 s, far above one iteration's).
TEST(CliSparse, ARunOverMaxHoursIsRefusedSayingWhatWouldFit) {
  fs::path dir = fs::temp_directory_path() / fmt::format("posemap_cli_hours_{}", ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string out = (dir / "m.npz").string();
  CliResult r = run(fmt::format("train {} --model sparse --inducing 20 --max-hours 5e-6 -o {}",
                                shq((source_dir() / "samples").string()), shq(out)));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("over --max-hours 5e-06"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("sparse GP (M = 20)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--iterations"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--max-hours 1 to accept it"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
  r = run(fmt::format("train {} --max-hours -2 -o {}", shq((source_dir() / "samples").string()), shq(out)));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("--max-hours -2"), std::string::npos) << r.output;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace posemap
