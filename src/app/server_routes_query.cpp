// Target-pose queries (POST /api/query).
#include "app/server_routes.h"

#include "maps/parts.h"
#include "maps/query.h"
#include "maps/query_json.h"

namespace posemap::app::studio {

namespace {

void handle_query(const Session& s, ModelState& m, const json& body, httplib::Response& res) {
  check_fields(body, {"labels", "levels", "base", "threshold", "grid", "limit", "normalize", "nearest", "keep_heading"},
               "POST /api/query");
  const maps::MapSpec spec = s.map_spec(body);
  const int levels = spec.levels;
  const bool nearest = body_bool(body, "nearest", true);
  maps::Query q;
  q.levels = levels;
  if (!body.contains("labels")) http_fail(400, "'labels' is required: five labels L0..L{} (right leg, left leg, right arm, left arm, body)", levels);
  const json& lj = body["labels"];
  if (lj.is_string()) {
    q.labels = maps::parse_labels(lj.get<std::string>());
  } else if (lj.is_array() && lj.size() == maps::kPartCount) {
    for (int p = 0; p < maps::kPartCount; ++p) q.labels[p] = body_label(lj[p], p, levels);
  } else {
    http_fail(400, "'labels' must be five labels, e.g. [1, 1, 1, 2, 2] or \"L1,L1,L1,L2,L2\"");
  }
  for (int p = 0; p < maps::kPartCount; ++p) {
    if (q.labels[p] < 0 || q.labels[p] > levels) http_fail(400, "labels[{}] = {} is outside L0..L{}", p, q.labels[p], levels);
  }
  q.threshold = body_threshold(body);
  const auto maps = m.pose_maps(spec);
  const maps::QueryAnswer a = maps::run_query(m.model, *maps, q);
  const int limit = body_int(body, "limit", 20, 0, 1000);
  json j = maps::query_answer_json(a, *maps, limit);
  if (!nearest) {
    j.erase("nearest");
    j.erase("nearest_distance");
  }
  send_json(res, j);
}

}  // namespace

void add_query_routes(HttpServer& http, Session& s) {
  http.Post("/api/query", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    auto m = s.require_model();
    const json body = parse_body(req);
    handle_query(s, *m, body, res);
  }));
}

}  // namespace posemap::app::studio
