// Issue 25, the CLI's part: maps never replaces its own input (item 6), a
// failed maps leaves no folders it made, refused combinations say what to do
// instead, the parser refuses nan and absurd thread counts, and user text in
// messages cannot act on the terminal (items 12, 14).
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "base/atomic_file.h"
#include "cli_runner.h"
#include "test_support.h"

namespace posemap {
namespace {

namespace fs = std::filesystem;
using namespace testing;

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

class CliHardening : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / fmt::format("posemap_cli_hardening_{}", ::getpid());
    fs::create_directories(dir_);
    CliResult s = run("samples -o " + shq(path("samples")));
    ASSERT_EQ(s.code, 0) << s.output;
    CliResult t = run(fmt::format("train {} -o {} --every 4 --iterations 20", shq(walk()), shq(model())));
    ASSERT_EQ(t.code, 0) << t.output;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string path(const std::string& name) { return (dir_ / name).string(); }
  static std::string walk() { return path("samples/walk.bvh"); }
  static std::string model() { return path("model.json"); }
  static fs::path dir_;
};
fs::path CliHardening::dir_;

// Item 6: the model (or --parts) as DIR/maps.json, named by any path.
TEST_F(CliHardening, MapsNeverReplacesItsOwnInput) {
  const fs::path out = path("in-out");
  fs::create_directories(out);
  fs::copy_file(model(), out / "maps.json");
  const std::string before = read_file(out / "maps.json");
  CliResult r = run(fmt::format("maps {} --base mean --grid 8 --size 80 -o {}", shq((out / "maps.json").string()),
                                shq(out.string())));
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_TRUE(has(r.output, "maps.json is an input of this command")) << r.output;
  EXPECT_EQ(read_file(out / "maps.json"), before);
  // The same file through another name (a hard link): refused by inode.
  ASSERT_EQ(::link((out / "maps.json").c_str(), path("linked-model.json").c_str()), 0);
  r = run(fmt::format("maps {} --base mean --grid 8 --size 80 -o {}", shq(path("linked-model.json")),
                      shq(out.string())));
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_EQ(read_file(out / "maps.json"), before);

  // --parts DIR/maps.json.
  const fs::path out2 = path("parts-out");
  fs::create_directories(out2);
  CliResult parts = run(fmt::format("parts {} --json", shq(model())), false);
  ASSERT_EQ(parts.code, 0);
  write_file_atomic(out2 / "maps.json", parts.output);
  r = run(fmt::format("maps {} --base mean --grid 8 --size 80 --parts {} -o {}", shq(model()),
                      shq((out2 / "maps.json").string()), shq(out2.string())));
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_TRUE(has(r.output, "is an input")) << r.output;
  EXPECT_EQ(read_file(out2 / "maps.json"), parts.output);
}

// Item 9 through the CLI: other files in -o stay, the new set replaces the old.
TEST_F(CliHardening, MapsBesideOtherFilesKeepsThemAndLeavesNoTemporaries) {
  const fs::path out = path("with-notes");
  fs::create_directories(out);
  write_file_atomic(out / "notes.txt", "mine");
  write_file_atomic(out / "model.json", read_file(model()));
  CliResult r = run(fmt::format("maps {} --base mean --grid 8 --size 80 -o {}", shq((out / "model.json").string()),
                                shq(out.string())));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(read_file(out / "notes.txt"), "mine");
  EXPECT_EQ(read_file(out / "model.json"), read_file(model()));
  EXPECT_TRUE(fs::exists(out / "maps.json"));
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_FALSE(has(e.path().filename().string(), ".tmp.")) << e.path();
}

// Item 14: a failed maps leaves none of the folders it made; -o onto a file.
TEST_F(CliHardening, AFailedMapsRemovesTheFoldersItMadeAndNamesAFileAFile) {
  CliResult r = run(fmt::format("maps {} --base frame:nosuch:0 -o {}", shq(model()), shq(path("made/a/b"))));
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_FALSE(fs::exists(path("made"))) << r.output;
  write_file_atomic(path("m.json"), "{}");
  r = run(fmt::format("maps {} --base mean -o {}", shq(model()), shq(path("m.json"))));
  EXPECT_NE(r.code, 0);
  EXPECT_TRUE(has(r.output, "is a file, not a folder")) << r.output;
  EXPECT_FALSE(has(r.output, "not a regular file")) << r.output;
}

// Item 14: nan and absurd counts refused by the parser, naming the option.
TEST_F(CliHardening, TheParserRefusesNanAndAbsurdThreadCounts) {
  struct Case {
    std::string args, option;
  };
  for (const Case& c : {Case{fmt::format("train {} -o {} --checkpoint nan", shq(walk()), shq(path("x.json"))),
                             "--checkpoint"},
                        Case{fmt::format("train {} -o {} --threads 100000", shq(walk()), shq(path("x.json"))),
                             "--threads"},
                        Case{fmt::format("render {} -o {} --floor nan", shq(walk()), shq(path("x.png"))), "--floor"},
                        Case{fmt::format("synth {} --key x:0,0 -o {} --blend inf", shq(model()), shq(path("x.bvh"))),
                             "--blend"}}) {
    CliResult r = run(c.args);
    EXPECT_NE(r.code, 0) << c.args << "\n" << r.output;
    EXPECT_TRUE(has(r.output, c.option)) << c.args << "\n" << r.output;
    EXPECT_FALSE(fs::exists(path("x.json")) || fs::exists(path("x.png")) || fs::exists(path("x.bvh")));
  }
}

// Item 14: a refusal says what to do instead, never an option that is refused too.
TEST_F(CliHardening, RefusedCombinationsSayWhatToDoInstead) {
  write_file_atomic(path("m.txt"), "1 2\n3 4\n5 6\n");
  CliResult r = run(fmt::format("train --matrix {} --every 2 -o {}", shq(path("m.txt")), shq(path("x.json"))));
  EXPECT_NE(r.code, 0);
  EXPECT_TRUE(has(r.output, "keep every K-th row of the matrix yourself")) << r.output;
  r = run(fmt::format("train {} --model sparse --dynamics 1 -o {}", shq(walk()), shq(path("x.json"))));
  EXPECT_NE(r.code, 0);
  EXPECT_TRUE(has(r.output, "--model dense")) << r.output;
  EXPECT_FALSE(has(r.output, "--every")) << r.output;  // --every does not make the sparse model take dynamics
}

// Terminal-safe messages: ESC, BEL, CR and LF in a path come out escaped.
TEST_F(CliHardening, ControlBytesInNamesDoNotReachTheTerminal) {
  const std::string evil = path("x\x1b]0;owned\x07\r\nposemap: forged.bvh");
  CliResult r = run("inspect " + shq(evil));
  EXPECT_NE(r.code, 0);
  EXPECT_TRUE(has(r.output, "x\\x1B]0;owned\\x07\\x0D\\x0Aposemap: forged.bvh")) << r.output;
  EXPECT_EQ(r.output.find('\x1b'), std::string::npos);
  EXPECT_EQ(r.output.find('\x07'), std::string::npos);
  EXPECT_EQ(r.output.find('\r'), std::string::npos);
  // One line: the LF in the name did not start a forged one.
  EXPECT_EQ(r.output.find('\n'), r.output.size() - 1) << r.output;
}

// The same for what a command prints when it succeeds: the "wrote" line
// names the output path, and inspect lists joint names from the file.
TEST_F(CliHardening, SummariesEscapeControlBytesInPathsAndJointNames) {
  const std::string out = path("out\x1b]0;owned\x07.bvh");
  CliResult r = run(fmt::format("convert {} -o {} --frames 0:10", shq(walk()), shq(out)));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(has(r.output, "wrote " + path("out\\x1B]0;owned\\x07.bvh"))) << r.output;
  EXPECT_EQ(r.output.find('\x1b'), std::string::npos);
  EXPECT_EQ(r.output.find('\x07'), std::string::npos);
  // A joint named with an ESC byte (valid UTF-8, so the parser keeps it).
  std::string text = read_file(walk());
  const std::size_t at = text.find("ROOT ");
  ASSERT_NE(at, std::string::npos);
  const std::size_t end = text.find_first_of("\r\n", at);
  text.replace(at, end - at, "ROOT Hips\x1b[2J");
  const std::string evil = path("evil-joint.bvh");
  write_file_atomic(evil, text);
  r = run("inspect " + shq(evil));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(has(r.output, "Hips\\x1B[2J")) << r.output;
  EXPECT_EQ(r.output.find('\x1b'), std::string::npos);
}

}  // namespace
}  // namespace posemap

namespace posemap {
namespace {

// Item 10: an x: key far outside the latent box is refused, as the studio
// refuses it, and no BVH is written.
TEST_F(CliHardening, SynthRefusesAKeyFarOutsideTheLatentBox) {
  const std::string out = path("far.bvh");
  CliResult r = run(fmt::format("synth {} --key x:1e308,0 --key x:0,0 -o {}", shq(model()), shq(out)));
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_TRUE(has(r.output, "key x:1e308,0")) << r.output;
  EXPECT_TRUE(has(r.output, "far outside the latent box")) << r.output;
  EXPECT_FALSE(fs::exists(out));
}

// Item 14: a FIFO or a symbolic link loop named *.bvh in a training folder
// is skipped with a warning naming it, not passed over in silence.
TEST_F(CliHardening, TrainingFolderEntriesThatAreNoFilesAreNamed) {
  const fs::path clips = path("clips");
  fs::create_directories(clips);
  fs::copy_file(walk(), clips / "a.bvh");
  ASSERT_EQ(::mkfifo((clips / "pipe.bvh").c_str(), 0644), 0);
  fs::create_symlink("loop.bvh", clips / "loop.bvh");
  CliResult r = run(fmt::format("train {} --every 8 --iterations 1 -o {}", shq(clips.string()),
                                shq(path("clips.json"))));
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(has(r.output, "skipped " + (clips / "pipe.bvh").string() + ": a FIFO")) << r.output;
  EXPECT_TRUE(has(r.output, "skipped " + (clips / "loop.bvh").string() + ": a symbolic link loop")) << r.output;
}

}  // namespace
}  // namespace posemap
