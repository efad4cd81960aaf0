// The API index and the status the page polls (docs/api.md).
#include "app/server_routes.h"

#include "app/web_assets.h"

namespace posemap::app::studio {

void add_status_routes(HttpServer& http, Session& s) {
  http.Get("/api", guarded([](const httplib::Request&, httplib::Response& res) {
    send_json(res, json{{"name", "posemap studio API"}, {"docs", "docs/api.md"},
                        {"routes", {"GET /api/status", "GET /api/model", "GET /api/model/file", "POST /api/model",
                                    "GET /api/latent/grid", "GET /api/latent.png", "GET /api/maps",
                                    "GET /api/maps/{part}.png", "GET /api/pose", "GET /api/pose.bvh", "GET /api/clip",
                                    "POST /api/query", "POST /api/synth", "GET /api/synth/{id}.bvh", "GET /api/synth/{id}.glb",
                                    "GET /api/clips", "POST /api/clips", "POST /api/clips/samples",
                                    "DELETE /api/clips", "DELETE /api/clips/{name}", "GET /api/train",
                                    "POST /api/train", "POST /api/train/cancel", "POST /api/train/partial",
                                    "GET /api/session", "POST /api/session", "GET /api/motion", "GET /api/project",
                                    "POST /api/project"}}});
  }));

  http.Get("/api/status", guarded([&s](const httplib::Request&, httplib::Response& res) {
    json j = {{"version", POSEMAP_VERSION}, {"web", !web_assets().empty()}};
    auto m = s.current();
    j["model"] = m ? json{{"name", m->name}, {"frames", m->model.latent().rows()}, {"id", m->summary["id"]}}
                   : json(nullptr);
    {
      std::lock_guard lock(s.state_mutex);
      j["clips"] = s.clips_json();
      j["model_revision"] = s.model_revision;
      j["clips_revision"] = s.clips_revision;
    }
    j["defaults"] = defaults_json();
    j["max_every"] = kMaxEvery;
    j["job"] = s.job_json(SIZE_MAX);
    send_json(res, j);
  }));
}

}  // namespace posemap::app::studio
