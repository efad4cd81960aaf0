// The work kept on the server: the page's session
// (GET/POST /api/session), the last motion (GET /api/motion) and project
// files (GET/POST /api/project), all autosaved to the state folder.
#include "app/server_routes.h"

#include "app/server_limits.h"
#include "base/error.h"

namespace posemap::app::studio {

void add_project_routes(HttpServer& http, Session& s) {
  http.Get("/api/session", guarded([&s](const httplib::Request&, httplib::Response& res) {
    json j;
    {
      std::lock_guard lock(s.state_mutex);
      j = {{"session", s.page_session},
           {"motion", s.last_motion ? json{{"id", s.last_motion->id}, {"model_id", s.last_motion->model_id},
                                           {"frames", s.last_motion->doc.value("frames", 0)}}
                                    : json(nullptr)},
           {"autosave", !s.options.state_dir.empty()},
           {"state_dir", s.options.state_dir.string()},
           {"autosave_error", s.autosave_error.empty() ? json(nullptr) : json(s.autosave_error)}};
    }
    send_json(res, j);
  }));
  http.Post("/api/session", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    s.set_page_session(parse_body(req));
    std::lock_guard lock(s.state_mutex);
    send_json(res, json{{"saved", true}, {"autosave", !s.options.state_dir.empty()},
                        {"autosave_error", s.autosave_error.empty() ? json(nullptr) : json(s.autosave_error)}});
  }));
  http.Get("/api/motion", guarded([&s](const httplib::Request&, httplib::Response& res) {
    json doc;
    {
      std::lock_guard lock(s.state_mutex);
      if (!s.last_motion) http_fail(404, "no motion generated yet (POST /api/synth)");
      doc = s.last_motion->doc;
      doc["model_id"] = s.last_motion->model_id;
    }
    send_json(res, doc);
  }));
  http.Get("/api/project", guarded([&s](const httplib::Request&, httplib::Response& res) {
    const Project p = s.project();
    if (p.model_text.empty()) http_fail(409, "no model yet: a project holds one (train or open a model first)");
    res.set_header("Content-Disposition", "attachment; filename=\"studio.posemap\"");
    res.set_content(project_to_text(p), "application/json");
  }));
  http.Post("/api/project", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    if (req.body.empty()) http_fail(400, "the body must be a project file (Save project, or posemap pack)");
    // The embedded model's size first, as for a model upload.
    check_model_upload(req.body, s.options.max_model_bytes, "model");
    Project p;
    try {
      p = project_from_text(req.body, "the project");
    } catch (const Error& e) {
      http_fail(400, "{}", e.what());
    }
    if (p.model_text.empty()) http_fail(400, "the project holds no model (field 'model' is null)");
    s.open_project(p, true);
    json j = {{"model", s.current()->summary["id"]}, {"session", p.session}};
    {
      std::lock_guard lock(s.state_mutex);
      j["motion"] = s.last_motion ? json(s.last_motion->id) : json(nullptr);
    }
    send_json(res, j);
  }));
}

}  // namespace posemap::app::studio
