// The clips in memory (/api/clips...): upload, samples, removal.
#include "app/server_routes.h"

#include <algorithm>

#include "app/server_limits.h"
#include "base/terminal.h"
#include "base/utf8.h"
#include "motion/bvh.h"

namespace posemap::app::studio {

namespace {

// The clips' count and memory with `incoming` (of `name`, replacing a clip
// of that name) added: 413 over serve's caps.  `bytes` is the clip's frames
// or, before parsing, the body's size (a BVH's text is about as large as its
// values in memory).
void check_clip_room(Session& s, const std::string& name, std::size_t bytes) {
  std::lock_guard lock(s.state_mutex);
  std::size_t count = 0, total = bytes;
  for (const auto& c : s.clips) {
    if (c.name == name) continue;
    ++count;
    total += clip_bytes(c);
  }
  if (count + 1 > s.options.max_clips) {
    http_fail(413, "the studio holds at most {} clips (posemap serve --max-clips): remove some first", s.options.max_clips);
  }
  if (total > s.options.max_clip_bytes) {
    http_fail(413, "the clips would take {} MiB in memory, over the studio's {} MiB (posemap serve --max-clips-mb): "
                   "remove some first",
              total >> 20, s.options.max_clip_bytes >> 20);
  }
}

}  // namespace

void add_clip_routes(HttpServer& http, Session& s) {
  http.Get("/api/clips", guarded([&s](const httplib::Request&, httplib::Response& res) {
    std::lock_guard lock(s.state_mutex);
    send_json(res, json{{"clips", s.clips_json()}});
  }));
  http.Post("/api/clips/samples", guarded([&s](const httplib::Request&, httplib::Response& res) {
    for (auto& c : builtin_sample_clips()) {
      s.check_clip_fits(c);
      check_clip_room(s, c.name, clip_bytes(c));
      s.add_clip(std::move(c));
    }
    std::lock_guard lock(s.state_mutex);
    send_json(res, json{{"clips", s.clips_json()}});
  }));
  http.Post("/api/clips", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    std::string name = param_string(req, "name", "clip");
    if (name.empty() || name.size() > 200) http_fail(400, "a clip name must have 1..200 characters");
    // A name the page could not show or send back (a newline, invalid
    // UTF-8) would make a clip that cannot be removed.
    if (!is_utf8(name) || printable(name) != name) {
      http_fail(400, "a clip name must be UTF-8 text without control characters, not '{}'", printable(name));
    }
    if (lower(name).size() > 4 && lower(name).ends_with(".bvh")) name.resize(name.size() - 4);
    if (req.body.empty()) http_fail(400, "the body must be the text of a BVH file");
    check_clip_room(s, name, req.body.size() / 2);
    motion::Clip c = motion::parse_bvh(req.body, name + ".bvh");
    c.name = name;
    if (c.frame_count() < 1) http_fail(400, "{}.bvh has no frames", name);
    s.check_clip_fits(c);
    check_clip_room(s, c.name, clip_bytes(c));
    json warnings = json::array();
    // 120 Hz captures: neighbouring frames are nearly equal, and 3000 rows
    // are 25 s.  Suggest the step that brings the clip near 30 Hz.
    if (c.frame_time > 0 && 1.0 / c.frame_time > 45.0) {
      const int every = std::max(2, static_cast<int>(std::lround(1.0 / (30.0 * c.frame_time))));
      warnings.push_back(fmt::format("{} is captured at {:.0f} Hz: set Subsample to {} to train at about {:.0f} Hz",
                                     name, 1.0 / c.frame_time, every, 1.0 / (every * c.frame_time)));
    }
    s.add_clip(std::move(c));
    std::lock_guard lock(s.state_mutex);
    send_json(res, json{{"clips", s.clips_json()}, {"warnings", warnings}});
  }));
  http.Delete("/api/clips", guarded([&s](const httplib::Request&, httplib::Response& res) {
    std::lock_guard lock(s.state_mutex);
    s.clips.clear();
    ++s.clips_revision;
    send_json(res, json{{"clips", s.clips_json()}});
  }));
  // [\s\S]: any byte, a newline too (a clip read from a file name with one).
  http.Delete(R"(/api/clips/([\s\S]+))", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    const std::string name = req.matches[1];
    std::lock_guard lock(s.state_mutex);
    auto it = std::find_if(s.clips.begin(), s.clips.end(), [&](const motion::Clip& c) { return c.name == name; });
    if (it == s.clips.end()) http_fail(404, "no clip named '{}'", printable(name));
    s.clips.erase(it);
    ++s.clips_revision;
    send_json(res, json{{"clips", s.clips_json()}});
  }));
}

}  // namespace posemap::app::studio
