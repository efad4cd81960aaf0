// Project files and the state folder's parts (project_file.h).
#include "app/project_file.h"

#include <fmt/format.h>

#include <system_error>

#include "base/atomic_file.h"
#include "base/content_hash.h"
#include "base/error.h"
#include "motion/bvh.h"

namespace posemap::app {

namespace {

namespace fs = std::filesystem;

json parse_json(const std::string& text, const std::string& name) {
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) fail("{}: not a JSON document (truncated or not a posemap file)", name);
  return j;
}

void check_format(const json& j, const char* format, const std::string& name) {
  if (!j.is_object() || !j.contains("format") || j["format"] != format)
    fail("{}: not a {} file (no \"format\": \"{}\" tag)", name, format, format);
  if (!j.contains("version") || !j["version"].is_number_integer())
    fail("{}: field 'version' must be an integer", name);
  const long long v = j["version"].get<long long>();
  if (v > kProjectVersion)
    fail("{}: format version {} is newer than this posemap reads ({}); update posemap", name, v, kProjectVersion);
  if (v < 1) fail("{}: field 'version' must be at least 1 (got {})", name, v);
}

std::string optional_string(const json& j, const char* field, const std::string& where) {
  if (!j.contains(field) || j[field].is_null()) return {};
  if (!j[field].is_string()) fail("{}: field '{}' must be a string", where, field);
  return j[field].get<std::string>();
}

std::vector<std::string> clip_names(const json& j, const std::string& where) {
  std::vector<std::string> out;
  if (!j.contains("clips") || j["clips"].is_null()) return out;
  const json& c = j["clips"];
  if (!c.is_array() || c.size() > 100000) fail("{}: field 'clips' must be an array of clip names", where);
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!c[i].is_string()) fail("{}: clips[{}] must be a string (a clip's name)", where, i);
    out.push_back(c[i].get<std::string>());
  }
  return out;
}

void check_key(const json& k, const std::string& where) {
  if (!k.is_object()) fail("{}: must be an object {{\"x\": [x, y], ...}}", where);
  if (!k.contains("x") || !k["x"].is_array() || k["x"].size() != 2 || !k["x"][0].is_number() || !k["x"][1].is_number())
    fail("{}: field 'x' must be [x, y] (two numbers)", where);
  if (k.contains("spec") && !k["spec"].is_string()) fail("{}: field 'spec' must be a string", where);
  if (k.contains("model") && !k["model"].is_null() && !k["model"].is_string() && !k["model"].is_number())
    fail("{}: field 'model' must be a model id (a string) or null", where);
}

void remove_part(const fs::path& file) {
  std::error_code ec;
  fs::remove(file, ec);
  if (ec) fail("{}: cannot remove it: {}", file.string(), ec.message());
}

}  // namespace

std::string model_id_of(const std::string& model_text) { return content_hash(model_text); }

void check_page_session(const json& s, const std::string& where) {
  if (s.is_null()) return;
  if (!s.is_object()) fail("{}: must be an object (the page's keys, labels, base and settings)", where);
  if (s.contains("keys")) {
    const json& k = s["keys"];
    if (!k.is_array() || k.size() > 1000) fail("{}: field 'keys' must be an array of at most 1000 keys", where);
    for (std::size_t i = 0; i < k.size(); ++i) check_key(k[i], fmt::format("{}: keys[{}]", where, i));
  }
  if (s.contains("labels")) {
    const json& l = s["labels"];
    bool ok = l.is_array() && l.size() == 5;
    for (std::size_t i = 0; ok && i < l.size(); ++i) ok = l[i].is_number_integer() && l[i].get<long long>() >= 0 && l[i].get<long long>() <= 256;
    if (!ok) fail("{}: field 'labels' must be 5 integers from 0 to 256 (right leg, left leg, right arm, left arm, body)", where);
  }
  for (const char* f : {"base", "normalize"})
    if (s.contains(f) && !s[f].is_string()) fail("{}: field '{}' must be a string", where, f);
  if (s.contains("levels") && !(s["levels"].is_number_integer() && s["levels"].get<long long>() >= 1 && s["levels"].get<long long>() <= 256))
    fail("{}: field 'levels' must be an integer from 1 to 256", where);
  if (s.contains("thresholdP") && !s["thresholdP"].is_number()) fail("{}: field 'thresholdP' must be a number", where);
  for (const char* f : {"form", "ranges"})
    if (s.contains(f) && !s[f].is_object()) fail("{}: field '{}' must be an object", where, f);
}

void check_motion(const json& m, const std::string& bvh, const std::string& where) {
  if (m.is_null()) return;
  if (!m.is_object() || !m.contains("frames") || !m["frames"].is_number_integer() || !m.contains("frame_time") ||
      !m["frame_time"].is_number())
    fail("{}: the motion must be a synthesis document (posemap synth --json) with 'frames' and 'frame_time'", where);
  try {
    const motion::Clip c = motion::parse_bvh(bvh, "motion");
    if (c.frame_count() != m["frames"].get<long long>())
      fail("its BVH has {} frames, the document says {}", c.frame_count(), m["frames"].get<long long>());
  } catch (const Error& e) {
    fail("{}: the motion's BVH: {}", where, e.what());
  }
}

std::string project_to_text(const Project& p) {
  json j = {{"format", kProjectFormat}, {"version", kProjectVersion}};
  if (p.model_text.empty()) {
    j["model"] = nullptr;
  } else {
    j["model_id"] = model_id_of(p.model_text);
    j["model"] = json::parse(p.model_text);
  }
  j["model_name"] = p.model_name;
  j["clips"] = p.clips;
  j["session"] = p.session;
  j["motion"] = p.motion;
  if (!p.motion.is_null()) j["motion_bvh"] = p.motion_bvh;
  return j.dump() + "\n";
}

Project project_from_text(const std::string& text, const std::string& name) {
  const json j = parse_json(text, name);
  check_format(j, kProjectFormat, name);
  Project p;
  if (!j.contains("model")) fail("{}: missing field 'model' (a model document or null)", name);
  if (!j["model"].is_null()) {
    if (!j["model"].is_object()) fail("{}: field 'model' must be a model document (docs/model-format.md) or null", name);
    p.model_text = j["model"].dump() + "\n";
  }
  p.model_name = optional_string(j, "model_name", name);
  p.clips = clip_names(j, name);
  if (j.contains("session")) p.session = j["session"];
  check_page_session(p.session, name + ": field 'session'");
  if (j.contains("motion")) p.motion = j["motion"];
  if (!p.motion.is_null()) {
    p.motion_bvh = optional_string(j, "motion_bvh", name);
    check_motion(p.motion, p.motion_bvh, name + ": field 'motion'");
  }
  return p;
}

Project read_project_folder(const fs::path& dir) {
  Project p;
  std::error_code ec;
  if (fs::exists(dir / kModelFileName, ec)) p.model_text = read_file(dir / kModelFileName);
  if (fs::exists(dir / kSessionFileName, ec)) {
    const std::string name = (dir / kSessionFileName).string();
    const json s = parse_json(read_file(dir / kSessionFileName), name);
    check_format(s, kSessionFormat, name);
    p.model_name = optional_string(s, "model_name", name);
    p.clips = clip_names(s, name);
    if (s.contains("page")) p.session = s["page"];
    check_page_session(p.session, name + ": field 'page'");
  }
  if (fs::exists(dir / kMotionFileName, ec)) {
    const std::string name = (dir / kMotionFileName).string();
    p.motion = parse_json(read_file(dir / kMotionFileName), name);
    if (!fs::exists(dir / kMotionBvhFileName, ec)) fail("{}: its BVH, {}, is missing", name, kMotionBvhFileName);
    p.motion_bvh = read_file(dir / kMotionBvhFileName);
    check_motion(p.motion, p.motion_bvh, name);
  }
  return p;
}

void write_model_part(const fs::path& dir, const std::string& model_text) {
  if (model_text.empty()) remove_part(dir / kModelFileName);
  else write_file_atomic(dir / kModelFileName, model_text);
}

void write_session_part(const fs::path& dir, const Project& p) {
  const json s = {{"format", kSessionFormat}, {"version", kProjectVersion}, {"model_name", p.model_name},
                  {"clips", p.clips}, {"page", p.session}};
  write_file_atomic(dir / kSessionFileName, s.dump(1) + "\n");
}

void write_motion_part(const fs::path& dir, const json& motion, const std::string& bvh) {
  if (motion.is_null()) {
    remove_part(dir / kMotionFileName);
    remove_part(dir / kMotionBvhFileName);
    return;
  }
  // The BVH first: a motion.json is never there without its BVH.
  write_file_atomic(dir / kMotionBvhFileName, bvh);
  write_file_atomic(dir / kMotionFileName, motion.dump() + "\n");
}

}  // namespace posemap::app
