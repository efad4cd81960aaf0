// posemap pack / unpack: the studio's project files (docs/formats.md,
// "Project files") from and to their parts, so the CLI reads and writes
// what the studio's Save project and Open project do.  An unpacked project
// is a state folder (`posemap serve --state DIR` opens it) and a state
// folder packs into a project.
#include <fmt/format.h>

#include <filesystem>
#include <memory>
#include <string>

#include "app/cli_options.h"
#include "app/commands.h"
#include "app/project_file.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "base/terminal.h"
#include "model/pose_model.h"

namespace posemap::app {
namespace {

namespace fs = std::filesystem;

struct PackArgs {
  std::string input;
  std::string output;
  std::string name;
};

// What a project holds, in a few words (both commands print it).
std::string describe(const Project& p) {
  std::string out = fmt::format("model '{}' (id {})", p.model_name, model_id_of(p.model_text));
  if (!p.clips.empty()) out += fmt::format(", {} clip name{}", p.clips.size(), p.clips.size() == 1 ? "" : "s");
  if (p.session.is_object()) {
    const std::size_t keys = p.session.contains("keys") ? p.session["keys"].size() : 0;
    out += fmt::format(", a session with {} key{}", keys, keys == 1 ? "" : "s");
  }
  if (!p.motion.is_null()) out += fmt::format(", a motion of {} frames", p.motion.value("frames", 0));
  return out;
}

// The model checked and in its canonical text, so its id is the studio's.
void canonical_model(Project& p, const std::string& where) {
  if (p.model_text.empty()) fail("{}: no model ({} is missing)", where, kModelFileName);
  const model::PoseModel m = model::PoseModel::from_text(p.model_text, where);
  p.model_text = m.to_text();
  if (!p.motion.is_null() && p.motion.value("model_id", std::string()) != model_id_of(p.model_text)) {
    fmt::print(stderr, "note: {}: the motion was made on another model; it is left out\n", printable(where));
    p.motion = nullptr;
    p.motion_bvh.clear();
  }
}

void run_pack(const PackArgs& a) {
  check_output_path(a.output);
  Project p;
  if (fs::is_directory(a.input)) {
    p = read_project_folder(a.input);
  } else {
    // Any model file a command reads (the JSON document or a .npz archive).
    p.model_text = model::PoseModel::load(a.input).to_text();
    p.model_name = fs::path(a.input).stem().string();
  }
  canonical_model(p, a.input);
  if (!a.name.empty()) p.model_name = a.name;
  if (p.model_name.empty()) p.model_name = "model";
  write_file_atomic(a.output, project_to_text(p));
  print_text(is_stdout_path(a.output) ? stderr : stdout, fmt::format("wrote {}: {}\n", a.output, describe(p)));
}

void run_unpack(const PackArgs& a) {
  Project p = project_from_text(read_file(a.input), a.input);
  canonical_model(p, a.input);
  OutputFolder out(a.output);
  std::vector<std::string> names{kModelFileName, kSessionFileName};
  if (!p.motion.is_null()) names.insert(names.end(), {kMotionFileName, kMotionBvhFileName});
  out.check_names(names);
  write_file_atomic(out.file(kModelFileName), p.model_text);
  const json s = {{"format", kSessionFormat}, {"version", kProjectVersion}, {"model_name", p.model_name},
                  {"clips", p.clips}, {"page", p.session}};
  write_file_atomic(out.file(kSessionFileName), s.dump(1) + "\n");
  if (!p.motion.is_null()) {
    write_file_atomic(out.file(kMotionBvhFileName), p.motion_bvh);
    write_file_atomic(out.file(kMotionFileName), p.motion.dump() + "\n");
  }
  out.commit();
  print_text(stdout, fmt::format("wrote {}/: {} ({})\n", a.output, describe(p), fmt::join(names, ", ")));
}

}  // namespace

void add_pack_commands(CLI::App& app) {
  auto pack = std::make_shared<PackArgs>();
  auto* cmd = app.add_subcommand(
      "pack", "Write a project file (the studio's Save project) from a model file, or from a folder of a project's "
              "parts (posemap unpack's output, or posemap serve's state folder)");
  cmd->add_option("input", pack->input, "MODEL file (.json or .npz), or a folder holding model.posemap.json [session.json] [motion.json motion.bvh]")
      ->required();
  cmd->add_option("-o,--output", pack->output, "Project file to write (.posemap)")->required();
  cmd->add_option("--name", pack->name, "The model's name in the studio (default: the file's or the session's)");
  cmd->callback([pack] { run_pack(*pack); });

  auto unpack = std::make_shared<PackArgs>();
  auto* un = app.add_subcommand(
      "unpack", "Write a project file's parts into a folder: model.posemap.json (for every command that takes a "
                "MODEL), session.json and, when it has one, motion.json and motion.bvh");
  un->add_option("project", unpack->input, "Project file (.posemap)")->required();
  un->add_option("-o,--output", unpack->output, "Folder to write (posemap serve --state DIR opens it)")->required();
  un->callback([unpack] { run_unpack(*unpack); });
}

}  // namespace posemap::app
