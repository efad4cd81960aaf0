// Route registration for the studio server: one function per resource,
// each in its own file (server_routes_<resource>.cpp); StudioServer's
// routes() calls them in order (the static pages' catch-all last).
#pragma once

#include "app/server_session.h"
#include "app/server_http.h"

namespace posemap::app::studio {

void add_status_routes(HttpServer& http, Session& s);  // GET /api, GET /api/status
void add_model_routes(HttpServer& http, Session& s);   // /api/model, /api/train...
void add_maps_routes(HttpServer& http, Session& s);    // /api/latent..., /api/maps...
void add_pose_routes(HttpServer& http, Session& s);    // /api/pose, /api/pose.bvh, /api/clip
void add_query_routes(HttpServer& http, Session& s);   // POST /api/query
void add_synth_routes(HttpServer& http, Session& s);   // POST /api/synth, GET /api/synth/{id}.bvh
void add_clip_routes(HttpServer& http, Session& s);    // /api/clips...
void add_project_routes(HttpServer& http, Session& s);  // /api/session, /api/motion, /api/project
// Unknown /api routes (404 JSON) and the embedded front end: register last.
void add_static_routes(HttpServer& http);

}  // namespace posemap::app::studio
