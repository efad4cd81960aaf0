// The latent picture (/api/latent...) and the pose maps (/api/maps...).
#include "app/server_routes.h"

#include "base/image.h"
#include "maps/latent_picture.h"
#include "maps/parts.h"
#include "maps/pictures.h"

namespace posemap::app::studio {

void add_maps_routes(HttpServer& http, Session& s) {
  http.Get("/api/latent/grid", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    auto m = s.require_model();
    const int grid = s.grid_param(req);
    auto poses = m->poses(grid);
    const auto field = maps::latent_field_from(poses->grid, poses->height);
    json h = json::array();
    for (Eigen::Index i = 0; i < field.height.size(); ++i) h.push_back(round_to(field.height[i], 1e3));
    send_json(res, json{{"grid", grid}, {"box", box_json(field.grid.box)}, {"height", h},
                        {"min", field.min}, {"max", field.max}});
  }));
  http.Get("/api/latent.png", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    auto m = s.require_model();
    const int grid = s.grid_param(req);
    maps::LatentPictureOptions o;
    o.size = param_int(req, "size", 640, 64, 2048);
    auto poses = m->poses(grid);
    const Image img = maps::render_latent_picture(m->model, maps::latent_field_from(poses->grid, poses->height), o);
    res.set_content(img.encode_png(), "image/png");
  }));

  // ---- pose maps
  http.Get("/api/maps", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    auto m = s.require_model();
    const maps::MapSpec spec = s.map_spec(req);
    // The document `posemap maps` writes as maps.json (docs/formats.md).
    send_json(res, maps::maps_to_json(*m->pose_maps(spec), m->model.skeleton()));
  }));
  http.Get(R"(/api/maps/([A-Za-z0-9_ ]+)\.png)", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    auto m = s.require_model();
    const std::string which = req.matches[1];
    int part = -1;
    if (which.size() == 1 && which[0] >= '0' && which[0] <= '4') part = which[0] - '0';
    else part = maps::parse_part(which);
    const maps::MapSpec spec = s.map_spec(req);
    maps::MapPictureOptions o;
    o.size = param_int(req, "size", 400, 32, 2048);
    const Image img = maps::render_pose_map(m->model, *m->pose_maps(spec), part, o);
    res.set_content(img.encode_png(), "image/png");
  }));
}

}  // namespace posemap::app::studio
