// Poses at latent points (/api/pose, /api/pose.bvh) and training clip playback (/api/clip).
#include "app/server_routes.h"

#include "motion/bvh.h"

namespace posemap::app::studio {

void add_pose_routes(HttpServer& http, Session& s) {
  http.Get("/api/pose", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    auto m = s.require_model();
    Eigen::MatrixXd X(1, 2);
    X(0, 0) = param_number(req, "x");
    X(0, 1) = param_number(req, "y");
    // One prediction gives f(x), σ²(x) and so h(x) (the hover calls this
    // for every mouse move; it predicted three times before).
    double height = 0.0, variance = 0.0;
    const motion::FrameMatrix ch = m->model.pose_channels(X, &variance, &height);
    json j = {{"x", {X(0, 0), X(0, 1)}}, {"height", height}, {"variance", variance}};
    if (req.get_param_value("positions") != "0") {
      thread_local motion::WorldPose wp;  // no allocation per request
      j["positions"] = positions_json(m->model.skeleton(), ch.row(0).data(), wp);
    }
    if (req.get_param_value("channels") != "0") {
      json c = json::array();
      for (Eigen::Index i = 0; i < ch.cols(); ++i) c.push_back(round_to(ch(0, i), 1e6));
      j["channels"] = c;
    }
    send_json(res, j);
  }));
  // A training clip, to play it back: its frames' world positions and their
  // latent points.  The captured frames when the clip the model was
  // trained on is still loaded (same name, same joints, enough frames);
  // otherwise the model's reconstruction f(x_i) of its rows, decoded as a
  // sequence so the root moves as captured.
  http.Get("/api/clip", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    auto m = s.require_model();
    m->model.require_motion("a clip");
    const auto& segs = m->model.segments();
    const int k = param_int(req, "segment", 0, 0, static_cast<int>(segs.size()) - 1);
    const motion::Segment& seg = segs[static_cast<std::size_t>(k)];
    const auto& sk = m->model.skeleton();
    motion::FrameMatrix frames;
    std::string source = "reconstructed";
    {
      std::lock_guard lock(s.state_mutex);
      for (const auto& c : s.clips) {
        if (c.name != seg.name || c.skeleton.channel_count != sk.channel_count ||
            c.skeleton.joints.size() != sk.joints.size())
          continue;
        bool same = true;
        for (std::size_t j = 0; j < sk.joints.size(); ++j) same = same && c.skeleton.joints[j].name == sk.joints[j].name;
        const long last = seg.source_first_frame + static_cast<long>(seg.rows - 1) * seg.step;
        if (!same || last >= c.frame_count()) continue;
        frames.resize(seg.rows, sk.channel_count);
        for (int r = 0; r < seg.rows; ++r) frames.row(r) = c.frames.row(seg.source_first_frame + r * seg.step);
        source = "captured";
      }
    }
    const Eigen::MatrixXd X = m->model.latent().middleRows(seg.first_row, seg.rows);
    if (source != "captured") {
      Eigen::MatrixXd F;
      m->model.predict(X, &F, nullptr);
      frames = m->model.encoding().decode(F);
    }
    const json positions = frames_positions_json(sk, frames);
    json path = json::array();
    for (Eigen::Index r = 0; r < X.rows(); ++r) path.push_back({X(r, 0), X(r, 1)});
    send_json(res, json{{"segment", k}, {"name", seg.name}, {"first_row", seg.first_row}, {"frames", seg.rows},
                        {"frame_time", m->model.frame_time()}, {"source", source}, {"positions", positions},
                        {"path", path}});
  }));
  http.Get("/api/pose.bvh", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    auto m = s.require_model();
    Eigen::MatrixXd X(1, 2);
    X(0, 0) = param_number(req, "x");
    X(0, 1) = param_number(req, "y");
    motion::Clip clip;
    clip.name = "pose";
    clip.skeleton = m->model.skeleton();
    clip.frame_time = m->model.frame_time();
    clip.frames = m->model.pose_channels(X);
    res.set_header("Content-Disposition", "attachment; filename=\"pose.bvh\"");
    res.set_content(motion::format_bvh(clip), "text/plain; charset=utf-8");
  }));
}

}  // namespace posemap::app::studio
