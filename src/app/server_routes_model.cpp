// The model routes (GET/POST /api/model, the model file) and the training job (/api/train...).
#include "app/server_routes.h"

#include "app/server_limits.h"

#include "gp/sgplvm.h"
#include "motion/encoding.h"

namespace posemap::app::studio {

void add_model_routes(HttpServer& http, Session& s) {
  http.Get("/api/model", guarded([&s](const httplib::Request&, httplib::Response& res) {
    send_json(res, s.require_model()->summary);
  }));
  http.Get("/api/model/file", guarded([&s](const httplib::Request&, httplib::Response& res) {
    auto m = s.require_model();
    res.set_header("Content-Disposition", "attachment; filename=\"model.posemap.json\"");
    res.set_content(m->model.to_text(), "application/json");
  }));
  http.Post("/api/model", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    if (req.body.empty()) http_fail(400, "the body must be a model file (posemap train -o MODEL)");
    // Its size from a streaming pass first: a dense model's N x N kernel
    // must be refused before anything that large is built.
    check_model_upload(req.body, s.options.max_model_bytes);
    s.set_model(model::PoseModel::from_text(req.body, "uploaded model"), param_string(req, "name", "uploaded"));
    send_json(res, s.current()->summary);
  }));

  // ---- training
  http.Get("/api/train", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    const int since = param_int(req, "since", 0, 0, 100000000);
    send_json(res, s.job_json(static_cast<std::size_t>(since)));
  }));
  http.Post("/api/train", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    const json body = parse_body(req);
    check_fields(body, {"every", "encoding", "iterations", "optimizer", "back_constraints", "dynamics", "latent_dim",
                        "frames"},
                 "POST /api/train");
    TrainSettings t;
    t.every = body_int(body, "every", 1, 1, kMaxEvery);
    t.iterations = body_int(body, "iterations", model::kDefaultIterations, 1, 100000);
    t.encoding = motion::parse_encoding_name(body_string(body, "encoding", motion::encoding_name(model::kDefaultEncoding)));
    t.optimizer = gp::parse_optimizer_name(body_string(body, "optimizer", "auto"));
    t.back_constraints = body_bool(body, "back_constraints", model::kDefaultBackConstraints);
    // GPDM (method.md §3.1): "none", "1", "2", "1-balanced" or "2-balanced".
    t.dynamics = gp::parse_dynamics(body_string(body, "dynamics", "none"));
    if (body.contains("latent_dim") && body_int(body, "latent_dim", 2, 1, 100) != 2) {
      http_fail(400, "the studio trains 2-D latent spaces (use `posemap train --latent-dim` for others)");
    }
    json frames = json::object();
    t.selections = s.clip_selections(body, frames);
    const int started = s.start_job(t, json{{"every", t.every}, {"iterations", t.iterations},
                      {"encoding", motion::encoding_name(t.encoding)},
                      {"optimizer", body_string(body, "optimizer", "auto")},
                      {"back_constraints", t.back_constraints},
                      {"dynamics", gp::dynamics_name(t.dynamics.order, t.dynamics.balanced)}, {"frames", frames}});
    // The status may already be a later job's (this one can end, and another
    // client start the next, before it is read): `started` names this one.
    json answer = s.job_json(0);
    answer["started"] = started;
    send_json(res, answer, 202);
  }));
  http.Post("/api/train/cancel", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    const json body = parse_body(req);
    check_fields(body, {"keep_partial"}, "POST /api/train/cancel");
    {
      std::lock_guard lock(s.job.m);
      if (s.job.state != "running") http_fail(409, "no training job is running");
      s.job.keep_partial = body_bool(body, "keep_partial", false);
      s.job.cancel = true;
    }
    send_json(res, s.job_json(SIZE_MAX));
  }));
  http.Post("/api/train/partial", guarded([&s](const httplib::Request&, httplib::Response& res) {
    std::shared_ptr<model::PoseModel> partial;
    std::string name;
    {
      std::lock_guard lock(s.job.m);
      partial = std::move(s.job.partial);
      s.job.partial.reset();
      name = s.job.settings.value("name", std::string("partial"));
      if (partial) {
        s.job.model_ready = true;
        s.job.message = fmt::format("stopped at iteration {}; the partial model is loaded", s.job.iteration);
      }
    }
    if (!partial) http_fail(409, "no partial model: only a cancelled job keeps one, until the next job starts");
    s.set_model(std::move(*partial), name);
    send_json(res, s.current()->summary);
  }));
}

}  // namespace posemap::app::studio
