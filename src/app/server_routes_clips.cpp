// The clips in memory (/api/clips...): upload, samples, removal.
#include "app/server_routes.h"

#include <algorithm>

#include "motion/bvh.h"

namespace posemap::app::studio {

void add_clip_routes(httplib::Server& http, Session& s) {
  http.Get("/api/clips", guarded([&s](const httplib::Request&, httplib::Response& res) {
    std::lock_guard lock(s.state_mutex);
    send_json(res, json{{"clips", s.clips_json()}});
  }));
  http.Post("/api/clips/samples", guarded([&s](const httplib::Request&, httplib::Response& res) {
    for (auto& c : builtin_sample_clips()) {
      s.check_clip_fits(c);
      s.add_clip(std::move(c));
    }
    std::lock_guard lock(s.state_mutex);
    send_json(res, json{{"clips", s.clips_json()}});
  }));
  http.Post("/api/clips", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    std::string name = param_string(req, "name", "clip");
    if (name.empty() || name.size() > 200) http_fail(400, "a clip name must have 1..200 characters");
    if (lower(name).size() > 4 && lower(name).ends_with(".bvh")) name.resize(name.size() - 4);
    if (req.body.empty()) http_fail(400, "the body must be the text of a BVH file");
    motion::Clip c = motion::parse_bvh(req.body, name + ".bvh");
    c.name = name;
    if (c.frame_count() < 1) http_fail(400, "{}.bvh has no frames", name);
    s.check_clip_fits(c);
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
  http.Delete(R"(/api/clips/(.+))", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    const std::string name = req.matches[1];
    std::lock_guard lock(s.state_mutex);
    auto it = std::find_if(s.clips.begin(), s.clips.end(), [&](const motion::Clip& c) { return c.name == name; });
    if (it == s.clips.end()) http_fail(404, "no clip named '{}'", name);
    s.clips.erase(it);
    ++s.clips_revision;
    send_json(res, json{{"clips", s.clips_json()}});
  }));
}

}  // namespace posemap::app::studio
