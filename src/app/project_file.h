// The studio's work as files (docs/formats.md, "Project files"): a project
// file (`.posemap`) holds a model, the page's session (keys, labels, base,
// levels, settings), the names of the clips the studio held and the last
// generated motion; `posemap serve`'s state folder and `posemap unpack`
// hold the same parts as separate files, so an unpacked project is a state
// folder and a state folder packs into a project.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace posemap::app {

using nlohmann::json;

inline constexpr const char* kProjectFormat = "posemap-project";
inline constexpr const char* kSessionFormat = "posemap-session";
inline constexpr int kProjectVersion = 1;
// The parts' files in a state folder or an unpacked project.
inline constexpr const char* kModelFileName = "model.posemap.json";
inline constexpr const char* kSessionFileName = "session.json";
inline constexpr const char* kMotionFileName = "motion.json";
inline constexpr const char* kMotionBvhFileName = "motion.bvh";

struct Project {
  std::string model_text;          // a model file (docs/model-format.md); "" for none
  std::string model_name;
  std::vector<std::string> clips;  // names only: the clips' frames stay in their BVH files
  json session = nullptr;          // the page's work (an object), or null
  json motion = nullptr;           // the last motion's synth document without positions, or null
  std::string motion_bvh;          // its BVH ("" when motion is null)
};

// A model's identity: content_hash of its file text (PoseModel::to_text),
// the same across restarts, uploads and project files.
std::string model_id_of(const std::string& model_text);

// The project document (one JSON object; the model embedded as an object).
std::string project_to_text(const Project& p);
// Throws Error naming `name` and the field on anything malformed.
Project project_from_text(const std::string& text, const std::string& name);

// Shape checks of the parts (the page's POST /api/session too): the page's
// session is an object whose known fields have their types (keys: at most
// 1000 of {x: [x, y], ...}; labels: 5 integers; base, normalize: strings;
// levels: an integer; thresholdP: a number; form, ranges: objects).
void check_page_session(const json& session, const std::string& where);
// A motion: an object with "frames" and "frame_time", and a BVH text.
void check_motion(const json& motion, const std::string& bvh, const std::string& where);

// The parts read from a folder (a missing file is a missing part); throws
// Error naming the file on one that cannot be read or is malformed.
Project read_project_folder(const std::filesystem::path& dir);
// Each writes its files atomically (base/atomic_file.h); an empty part
// removes its files.
void write_model_part(const std::filesystem::path& dir, const std::string& model_text);
void write_session_part(const std::filesystem::path& dir, const Project& p);  // model_name, clips, session
void write_motion_part(const std::filesystem::path& dir, const json& motion, const std::string& bvh);

}  // namespace posemap::app
