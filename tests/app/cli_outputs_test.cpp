// Outputs that never clobber or half-write, inputs that cannot hang the CLI,
// and interrupts that keep work (issue 14): -o onto a FIFO, a symbolic link
// or the input itself is refused, -o - writes to standard output, maps killed
// midway leaves its destination as it was, SIGTERM ends train with the model
// so far written and --resume goes on from it.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "base/atomic_file.h"
#include "model/pose_model.h"
#include "motion/bvh.h"
#include "cli_runner.h"
#include "test_support.h"

namespace posemap {
namespace {

namespace fs = std::filesystem;
// shq, run, CliResult, mocap_dir, ... (cli_runner.h, test_support.h).
using namespace testing;

// posemap ARGS in the background, stdout and stderr into `log` (with
// TMPDIR=`tmpdir` if given).
pid_t spawn(const std::vector<std::string>& args, const fs::path& log, const std::string& tmpdir = {}) {
  pid_t pid = ::fork();
  if (pid == 0) {
    if (!tmpdir.empty()) ::setenv("TMPDIR", tmpdir.c_str(), 1);
    int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    std::vector<char*> argv;
    std::string bin = testing::posemap_binary().string();
    argv.push_back(bin.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(bin.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

// Polls `ready` every 10 ms for at most `seconds`.
bool wait_for(const std::function<bool()>& ready, double seconds = 60) {
  for (int i = 0; i < static_cast<int>(seconds * 100); ++i) {
    if (ready()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

int wait_status(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

// What `posemap ARGS` writes to stderr (its stdout dropped).
std::string stderr_of(const std::string& args) {
  std::string out;
  FILE* p = popen((shq(posemap_binary().string()) + " " + args + " 2>&1 >/dev/null").c_str(), "r");
  if (!p) return out;
  char buf[4096];
  for (size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  pclose(p);
  return out;
}

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// A log the child may not have opened yet ("" then).
std::string log_of(const std::string& log) { return fs::exists(log) ? read_file(log) : std::string(); }

std::map<std::string, std::string> folder_contents(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out[e.path().filename().string()] = read_file(e.path());
  return out;
}

std::vector<std::string> hidden_temporaries(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.starts_with(".") && n.find(".tmp") != std::string::npos) out.push_back(n);
  }
  return out;
}

class CliOutputs : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / fmt::format("posemap_cli_outputs_{}", ::getpid());
    fs::create_directories(dir_);
    CliResult s = run("samples -o " + shq(path("samples")));
    ASSERT_EQ(s.code, 0) << s.output;
    CliResult t = run(fmt::format("train {} -o {} --every 4 --iterations 30", shq(walk()), shq(model())));
    ASSERT_EQ(t.code, 0) << t.output;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string path(const std::string& name) { return (dir_ / name).string(); }
  static std::string walk() { return path("samples/walk.bvh"); }
  static std::string model() { return path("model.json"); }
  static fs::path dir_;
};
fs::path CliOutputs::dir_;

TEST_F(CliOutputs, OutputOntoAFifoIsRefused) {
  const std::string fifo = path("out.fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  CliResult r = run(fmt::format("convert {} -o {} --every 2", shq(walk()), shq(fifo)));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("FIFO"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::is_fifo(fifo)) << "the FIFO was replaced";
  CliResult t = run(fmt::format("train {} -o {} --iterations 1", shq(walk()), shq(fifo)));
  EXPECT_EQ(t.code, 1) << t.output;
  EXPECT_TRUE(fs::is_fifo(fifo));
  // A device too (not /dev/full: tests do not touch devices; /dev/null is
  // the harmless one).
  CliResult d = run(fmt::format("convert {} -o /dev/null", shq(walk())));
  EXPECT_EQ(d.code, 1) << d.output;
  EXPECT_NE(d.output.find("device"), std::string::npos) << d.output;
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
}

TEST_F(CliOutputs, OutputOntoASymlinkIsRefused) {
  const std::string target = path("target.bvh"), link = path("link.bvh");
  write_file_atomic(target, "keep me\n");
  fs::create_symlink(target, link);
  CliResult r = run(fmt::format("convert {} -o {}", shq(walk()), shq(link)));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("symbolic link"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(read_file(target), "keep me\n");
}

TEST_F(CliOutputs, OutputOntoTheInputIsRefused) {
  const std::string clip = path("clip.bvh");
  fs::copy_file(walk(), clip, fs::copy_options::overwrite_existing);
  const std::string before = read_file(clip);
  CliResult c = run(fmt::format("convert {0} -o {0} --every 2", shq(clip)));
  EXPECT_EQ(c.code, 1) << c.output;
  EXPECT_NE(c.output.find("input"), std::string::npos) << c.output;
  // train refuses before training, not after.
  CliResult t = run(fmt::format("train {0} -o {0} --iterations 100000", shq(clip)));
  EXPECT_EQ(t.code, 1) << t.output;
  EXPECT_NE(t.output.find("input"), std::string::npos) << t.output;
  // The same file by another name (a hard link) is still the input.
  const std::string hard = path("hard.bvh");
  fs::create_hard_link(clip, hard);
  CliResult h = run(fmt::format("convert {} -o {} --every 2", shq(clip), shq(hard)));
  EXPECT_EQ(h.code, 1) << h.output;
  EXPECT_EQ(read_file(clip), before);
}

TEST_F(CliOutputs, DashWritesToStandardOutput) {
  CliResult r = run(fmt::format("convert {} -o - --frames 0:3", shq(walk())), false);
  ASSERT_EQ(r.code, 0) << r.output;
  motion::Clip c = motion::parse_bvh(r.output, "stdout");
  EXPECT_EQ(c.frame_count(), 3);
  EXPECT_FALSE(fs::exists(path("-")));
}

TEST_F(CliOutputs, NonRegularInputsAreRefusedAtOnce) {
  CliResult z = run(fmt::format("convert /dev/zero -o {}", shq(path("zero.bvh"))));
  EXPECT_EQ(z.code, 1) << z.output;
  EXPECT_NE(z.output.find("regular files only"), std::string::npos) << z.output;
  // A FIFO with no writer would block a plain open forever.
  const std::string fifo = path("in.fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  CliResult f = run(fmt::format("inspect {}", shq(fifo)));
  EXPECT_EQ(f.code, 1) << f.output;
  EXPECT_NE(f.output.find("FIFO"), std::string::npos) << f.output;
}

TEST_F(CliOutputs, MapsKilledMidwayLeavesTheDestinationAsItWas) {
  const fs::path out = path("maps");
  CliResult first = run(fmt::format("maps {} --base mean --grid 12 --size 120 -o {}", shq(model()), shq(out.string())));
  ASSERT_EQ(first.code, 0) << first.output;
  const auto before = folder_contents(out);
  ASSERT_EQ(before.size(), 8u);
  // A slow second run over it, stopped once it has started writing its set.
  for (int sig : {SIGTERM, SIGINT}) {
    pid_t pid = spawn({"maps", model(), "--base", "rest", "--grid", "220", "--size", "900", "-o", out.string()},
                      path("maps.log"));
    ASSERT_TRUE(wait_for([&] { return !hidden_temporaries(dir_).empty(); })) << "no temporary folder appeared";
    ::kill(pid, sig);
    const int status = wait_status(pid);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == sig) << "status " << status;
    EXPECT_EQ(folder_contents(out), before) << "signal " << sig;
    EXPECT_TRUE(hidden_temporaries(dir_).empty()) << hidden_temporaries(dir_)[0];
  }
  // SIGKILL cannot be caught: its temporary folder stays, named by the dead
  // process, until the next run for the same folder sweeps it.
  {
    pid_t pid = spawn({"maps", model(), "--base", "rest", "--grid", "220", "--size", "900", "-o", out.string()},
                      path("maps.log"));
    ASSERT_TRUE(wait_for([&] { return !hidden_temporaries(dir_).empty(); })) << "no temporary folder appeared";
    ::kill(pid, SIGKILL);
    wait_status(pid);
    EXPECT_EQ(folder_contents(out), before);
    const auto left = hidden_temporaries(dir_);
    ASSERT_EQ(left.size(), 1u);
    EXPECT_NE(left[0].find(".maps.tmp." + std::to_string(pid) + "."), std::string::npos) << left[0];
    // A live process's folder is not swept: this test's own, under its pid.
    const fs::path mine = dir_ / fmt::format(".maps.tmp.{}.keepme", ::getpid());
    fs::create_directory(mine);
    CliResult next = run(fmt::format("maps {} --base mean --grid 12 --size 120 -o {}", shq(model()), shq(out.string())));
    ASSERT_EQ(next.code, 0) << next.output;
    EXPECT_EQ(hidden_temporaries(dir_), std::vector<std::string>{mine.filename().string()});
    fs::remove(mine);
  }
  // A failing run leaves no folder; a new folder appears whole.
  CliResult bad = run(fmt::format("maps {} --base frame:nosuch:0 -o {}", shq(model()), shq(path("never"))));
  EXPECT_EQ(bad.code, 1) << bad.output;
  EXPECT_FALSE(fs::exists(path("never")));
  EXPECT_TRUE(hidden_temporaries(dir_).empty());
  // A rerun replaces the whole set.
  CliResult again = run(fmt::format("maps {} --base rest --grid 12 --size 100 -o {}", shq(model()), shq(out.string())));
  ASSERT_EQ(again.code, 0) << again.output;
  const auto after = folder_contents(out);
  EXPECT_EQ(after.size(), 8u);
  EXPECT_NE(after.at("maps.json"), before.at("maps.json"));
}

// The signal tests train without back-constraints: with them the small walk
// can converge ("no-progress") before the signal comes.
TEST_F(CliOutputs, SigtermEndsTrainWithTheModelSoFarAndResumeGoesOn) {
  const std::string out = path("long.json");
  pid_t pid = spawn({"train", walk(), "-o", out, "--every", "2", "--no-back-constraints", "--iterations", "100000", "--checkpoint", "0.05"},
                    path("train.log"));
  // A checkpoint on disk shows training is under way.
  ASSERT_TRUE(wait_for([&] { return fs::exists(out); })) << read_file(path("train.log"));
  const nlohmann::json checkpoint = nlohmann::json::parse(read_file(out));
  EXPECT_TRUE(checkpoint["training"]["checkpoint"].get<bool>());
  ::kill(pid, SIGTERM);
  const int status = wait_status(pid);
  // Ends as stopped (143 in a shell) after writing its model (issue 25).
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM) << status << "\n" << read_file(path("train.log"));
  EXPECT_NE(read_file(path("train.log")).find("interrupted at iteration"), std::string::npos);
  const nlohmann::json stopped = nlohmann::json::parse(read_file(out));
  EXPECT_EQ(stopped["training"]["stop_reason"], "stopped");
  const int done = stopped["training"]["iterations"].get<int>();
  EXPECT_GT(done, 0);
  EXPECT_LT(done, 100000);

  // --resume continues from it, in place.
  CliResult r = run(fmt::format("train --resume {0} -o {0} --iterations 5 --json", shq(out)), false);
  ASSERT_EQ(r.code, 0) << r.output;
  const nlohmann::json resumed = nlohmann::json::parse(r.output);
  EXPECT_EQ(resumed["iterations"], 5);
  EXPECT_LE(resumed["objective"].get<double>(), stopped["training"]["objective"].get<double>() + 1e-9);
  const nlohmann::json file = nlohmann::json::parse(read_file(out));
  EXPECT_EQ(file["training"]["resumed_from"], out);
  // Still a full model: the maps of it can be drawn.
  CliResult m = run(fmt::format("latent {} -o {}", shq(out), shq(path("resumed.png"))));
  EXPECT_EQ(m.code, 0) << m.output;
}

TEST_F(CliOutputs, SparseTrainingCheckpointsStopsOnSigtermAndResumes) {
  const std::string out = path("sparse.json");
  // All three samples with 60 inducing inputs and SCG (L-BFGS, the sparse
  // default, stops within a second here): far from converged when the signal comes.
  pid_t pid = spawn({"train", walk(), path("samples/jump_down.bvh"), path("samples/climb_ladder.bvh"), "-o", out,
                     "--model", "sparse", "--inducing", "60", "--optimizer", "scg", "--iterations", "100000",
                     "--checkpoint", "0.05"},
                    path("sparse.log"));
  ASSERT_TRUE(wait_for([&] { return fs::exists(out); })) << read_file(path("sparse.log"));
  const nlohmann::json checkpoint = nlohmann::json::parse(read_file(out));
  EXPECT_TRUE(checkpoint["training"]["checkpoint"].get<bool>());
  EXPECT_EQ(checkpoint["gp"]["kind"], "sparse") << checkpoint["gp"].dump().substr(0, 200);
  ::kill(pid, SIGTERM);
  const int status = wait_status(pid);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM) << status << "\n" << read_file(path("sparse.log"));
  const nlohmann::json stopped = nlohmann::json::parse(read_file(out));
  EXPECT_EQ(stopped["training"]["stop_reason"], "stopped");
  EXPECT_EQ(stopped["gp"]["kind"], "sparse");
  // --resume goes on with the sparse model and its 60 inducing inputs.
  CliResult r = run(fmt::format("train --resume {0} -o {0} --iterations 3 --json", shq(out)), false);
  ASSERT_EQ(r.code, 0) << r.output;
  const nlohmann::json resumed = nlohmann::json::parse(r.output);
  EXPECT_EQ(resumed["iterations"], 3);
  EXPECT_LE(resumed["objective"].get<double>(), stopped["training"]["objective"].get<double>() + 1e-9);
  const nlohmann::json file = nlohmann::json::parse(read_file(out));
  EXPECT_EQ(file["gp"]["kind"], "sparse");
  EXPECT_EQ(file["gp"]["inducing"].size(), 60u);
}

TEST_F(CliOutputs, AKilledTrainingResumesFromItsLastCheckpoint) {
  const std::string out = path("killed.json");
  pid_t pid = spawn({"train", walk(), "-o", out, "--no-back-constraints", "--iterations", "100000", "--checkpoint", "0.05"},
                    path("killed.log"));
  ASSERT_TRUE(wait_for([&] { return fs::exists(out); })) << read_file(path("killed.log"));
  ::kill(pid, SIGKILL);
  wait_status(pid);
  // The last checkpoint is whole (written atomically) and resumes.
  const nlohmann::json checkpoint = nlohmann::json::parse(read_file(out));
  EXPECT_TRUE(checkpoint["training"]["checkpoint"].get<bool>());
  CliResult r = run(fmt::format("train --resume {} -o {} --iterations 2", shq(out), shq(path("killed2.json"))));
  EXPECT_EQ(r.code, 0) << r.output;
  // Resuming takes no clips.
  CliResult bad = run(fmt::format("train --resume {} {} -o {}", shq(out), shq(walk()), shq(path("x.json"))));
  EXPECT_EQ(bad.code, 1) << bad.output;
  EXPECT_NE(bad.output.find("--resume"), std::string::npos) << bad.output;
}

TEST_F(CliOutputs, EarlyClearFailures) {
  // 5,000 sibling joints: refused by train at once (it used to run for minutes at 3.5 GB).
  std::string wide = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n";
  for (int i = 0; i < 5000; ++i) wide += fmt::format("  JOINT j{}\n  {{\n    OFFSET 0 1 0\n  }}\n", i);
  wide += "}\nMOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0\n1 1 1\n";
  write_file_atomic(path("wide.bvh"), wide);
  CliResult w = run(fmt::format("train {} -o {}", shq(path("wide.bvh")), shq(path("wide.json"))));
  EXPECT_EQ(w.code, 1) << w.output;
  EXPECT_NE(w.output.find("5001 joints"), std::string::npos) << w.output;
  // A grid whose poses cannot fit is refused before any work, with a size that would.
  CliResult g = run(fmt::format("maps {} --base mean --grid 20000 -o {}", shq(model()), shq(path("huge"))));
  EXPECT_EQ(g.code, 1) << g.output;
  EXPECT_NE(g.output.find("--grid 20000"), std::string::npos) << g.output;
  EXPECT_NE(g.output.find("use --grid"), std::string::npos) << g.output;
  EXPECT_FALSE(fs::exists(path("huge")));
  // A number beyond double range in a model file is a model-file error, not an internal one.
  std::string text = read_file(model());
  const auto at = text.find("\"log_alpha\":");
  ASSERT_NE(at, std::string::npos);
  const auto end = text.find_first_of(",}", at);
  text.replace(at, end - at, "\"log_alpha\": 1e999");
  write_file_atomic(path("overflow.json"), text);
  CliResult m = run("latent " + shq(path("overflow.json")) + " -o " + shq(path("overflow.png")));
  EXPECT_EQ(m.code, 1) << m.output;
  EXPECT_NE(m.output.find("overflow.json: not a valid model file"), std::string::npos) << m.output;
  EXPECT_EQ(m.output.find("internal error"), std::string::npos) << m.output;
}

// Issue 25: with -o - the data alone goes to standard output (the summary to
// stderr), and a folder output refuses "-".
TEST_F(CliOutputs, DashPutsOnlyTheDataOnStandardOutput) {
  const std::string w = shq(walk()), m = shq(model());
  CliResult t = run(fmt::format("train {} -o - --every 4 --iterations 3", w), false);
  ASSERT_EQ(t.code, 0) << t.output.substr(0, 300);
  write_file_atomic(path("stdout-model.json"), t.output);
  EXPECT_NO_THROW((void)model::PoseModel::load(path("stdout-model.json"))) << t.output.substr(0, 300);
  EXPECT_TRUE(has(stderr_of(fmt::format("train {} -o - --every 4 --iterations 3", w)), "wrote -: "));
  CliResult tj = run(fmt::format("train {} -o - --every 4 --iterations 3 --json", w), false);
  ASSERT_EQ(tj.code, 0);
  EXPECT_TRUE(nlohmann::json::parse(tj.output).contains("gp")) << "stdout is not the model alone";
  EXPECT_TRUE(has(run(fmt::format("train {} -o - --checkpoint 5", w)).output, "--checkpoint"));

  CliResult r = run(fmt::format("reconstruct {} --at 0,0 -o -", m), false);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(motion::parse_bvh(r.output, "stdout").frame_count(), 1);
  EXPECT_TRUE(has(stderr_of(fmt::format("reconstruct {} --at 0,0 -o -", m)), "wrote -: the pose at"));

  const std::string keys = "--key frame:walk:0 --key frame:walk:20";
  CliResult sy = run(fmt::format("synth {} {} -o -", m, keys), false);
  ASSERT_EQ(sy.code, 0) << run(fmt::format("synth {} {} -o -", m, keys)).output.substr(0, 2000);
  EXPECT_GT(motion::parse_bvh(sy.output, "stdout").frame_count(), 1);
  CliResult syj = run(fmt::format("synth {} {} -o - --json", m, keys), false);
  ASSERT_EQ(syj.code, 0);
  EXPECT_GT(motion::parse_bvh(syj.output, "stdout").frame_count(), 1);

  CliResult v = run(fmt::format("latent {} --grid 10 --size 100 -o {} --values -", m, shq(path("l.png"))), false);
  ASSERT_EQ(v.code, 0) << v.output;
  EXPECT_NO_THROW({
    const nlohmann::json j = nlohmann::json::parse(v.output);
    EXPECT_FALSE(j.is_null());
  }) << v.output.substr(0, 300);
  CliResult png = run(fmt::format("latent {} --grid 10 --size 100 -o -", m), false);
  ASSERT_EQ(png.code, 0);
  EXPECT_EQ(png.output.substr(0, 8), "\x89PNG\r\n\x1a\n");
  EXPECT_EQ(png.output.find("wrote"), std::string::npos);
  CliResult both = run(fmt::format("latent {} --grid 10 -o - --values -", m));
  EXPECT_EQ(both.code, 1) << both.output;

  const bool dash_before = fs::exists("-");
  CliResult mp = run(fmt::format("maps {} --base mean --grid 8 --size 80 -o -", m));
  EXPECT_EQ(mp.code, 1) << mp.output;
  EXPECT_TRUE(has(mp.output, "-o -: this command writes a folder of files")) << mp.output;
  EXPECT_EQ(fs::exists("-"), dash_before) << "maps made a folder named '-'";
}

// Issue 25: train checks that -o can be written before it trains, not after.
TEST_F(CliOutputs, TrainChecksItsOutputFolderBeforeTraining) {
  CliResult missing = run(fmt::format("train {} -o {} --iterations 50", shq(walk()), shq(path("nosuch/m.json"))));
  EXPECT_EQ(missing.code, 1) << missing.output;
  EXPECT_TRUE(has(missing.output, "folder " + path("nosuch") + " does not exist")) << missing.output;
  EXPECT_FALSE(has(missing.output, "training")) << "it trained first:\n" << missing.output;
  write_file_atomic(path("plain-file"), "x\n");
  CliResult file = run(fmt::format("train {} -o {} --iterations 50", shq(walk()), shq(path("plain-file/m.json"))));
  EXPECT_EQ(file.code, 1) << file.output;
  EXPECT_TRUE(has(file.output, path("plain-file") + " is a file, not a folder")) << file.output;
  if (::geteuid() != 0) {  // root may write into a read-only folder
    fs::create_directories(path("readonly"));
    ::chmod(path("readonly").c_str(), 0555);
    CliResult ro = run(fmt::format("train {} -o {} --iterations 50", shq(walk()), shq(path("readonly/m.json"))));
    EXPECT_EQ(ro.code, 1) << ro.output;
    EXPECT_TRUE(has(ro.output, "cannot write into folder " + path("readonly"))) << ro.output;
    ::chmod(path("readonly").c_str(), 0755);
  }
}

// Issue 25: SIGHUP (a closed terminal) stops train as SIGTERM and Ctrl-C do:
// the model so far is written, and the run ends as stopped (129 / 143 / 130
// in a shell) so that `posemap train ... && next` does not go on.
TEST_F(CliOutputs, TrainStoppedBySignalWritesItsModelAndEndsAsStopped) {
  for (int sig : {SIGHUP, SIGTERM, SIGINT}) {
    SCOPED_TRACE(strsignal(sig));
    const std::string out = path(fmt::format("signal{}.json", sig)), log = path(fmt::format("signal{}.log", sig));
    pid_t pid = spawn({"train", walk(), "-o", out, "--every", "2", "--no-back-constraints", "--iterations", "100000"}, log);
    ASSERT_TRUE(wait_for([&] { return has(log_of(log), "objective"); })) << log_of(log);  // progress
    ::kill(pid, sig);
    const int status = wait_status(pid);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == sig) << status << "\n" << read_file(log);
    EXPECT_TRUE(has(read_file(log), "interrupted at iteration")) << read_file(log);
    ASSERT_TRUE(fs::exists(out)) << read_file(log);
    const model::PoseModel m = model::PoseModel::load(out);
    EXPECT_EQ(m.training_info()["stop_reason"], "stopped");
  }
}

// Issue 25: a checkpoint that cannot be written is a warning (the run goes
// on and writes later ones); a final save that fails puts the model in
// $TMPDIR and says where, and the run fails.
TEST_F(CliOutputs, AFailedCheckpointWarnsAndAFailedSaveIsRescued) {
  const std::string out = path("ck.json"), log = path("ck.log");
  const fs::path tmp = dir_ / "tmpdir";
  fs::create_directories(tmp);
  pid_t pid = spawn({"train", walk(), "-o", out, "--every", "2", "--no-back-constraints", "--iterations", "100000", "--checkpoint", "0.05"},
                    log, tmp.string());
  ASSERT_TRUE(wait_for([&] { return fs::exists(out); })) << read_file(log);
  auto make_folder = [&] {  // -o becomes a folder, which no write may replace
    return wait_for([&] {
      std::error_code ec;
      fs::remove(out, ec);
      fs::create_directory(out, ec);
      return fs::is_directory(out);
    });
  };
  ASSERT_TRUE(make_folder());
  ASSERT_TRUE(wait_for([&] { return has(read_file(log), "warning: checkpoint not written"); })) << read_file(log);
  EXPECT_EQ(::waitpid(pid, nullptr, WNOHANG), 0) << "a failed checkpoint ended the run\n" << read_file(log);
  fs::remove(out);
  ASSERT_TRUE(wait_for([&] { return fs::is_regular_file(out); })) << read_file(log);
  EXPECT_TRUE(wait_for([&] { return has(read_file(log), "checkpoint written again"); })) << read_file(log);
  ASSERT_TRUE(make_folder());
  ::kill(pid, SIGTERM);
  const int status = wait_status(pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << status << "\n" << read_file(log);
  const std::string rescue = (tmp / fmt::format("posemap-rescue-{}.json", pid)).string();
  EXPECT_TRUE(has(read_file(log), "saved to " + rescue + " instead")) << read_file(log);
  ASSERT_TRUE(fs::exists(rescue));
  EXPECT_EQ(model::PoseModel::load(rescue).training_info()["stop_reason"], "stopped");
}

// Issue 25: --resume of a --back-constraints run goes on with them (the
// checkpoint records them; --resume used to drop them).
TEST_F(CliOutputs, ResumeKeepsTheBackConstraints) {
  const std::string bc = path("bc.json");
  pid_t pid = spawn({"train", walk(), "-o", bc, "--every", "4", "--back-constraints", "--iterations", "100000",
                     "--checkpoint", "0.05"},
                    path("bc.log"));
  ASSERT_TRUE(wait_for([&] { return fs::exists(bc); })) << read_file(path("bc.log"));
  ::kill(pid, SIGKILL);
  wait_status(pid);
  const nlohmann::json checkpoint = nlohmann::json::parse(read_file(bc));
  EXPECT_EQ(checkpoint["training"]["back_constraints"], true) << checkpoint["training"].dump();
  for (const auto& [from, to] : {std::pair{bc, path("bc2.json")}, std::pair{path("bc2.json"), path("bc3.json")}}) {
    SCOPED_TRACE(from);
    const std::string cmd = fmt::format("train --resume {} -o {} --iterations 3", shq(from), shq(to));
    CliResult r = run(cmd + " --json", false);
    ASSERT_EQ(r.code, 0) << run(cmd).output;
    EXPECT_EQ(nlohmann::json::parse(r.output)["back_constraints"], true);
    EXPECT_EQ(nlohmann::json::parse(read_file(to))["training"]["back_constraints"], true);
    // Even asked to drop them: the model's parameters are theirs.
    EXPECT_TRUE(has(stderr_of(cmd + " --no-back-constraints"), "was trained with back-constraints; training goes on with them"));
  }
}

}  // namespace
}  // namespace posemap
