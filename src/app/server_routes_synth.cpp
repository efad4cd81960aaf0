// Motion synthesis between key points (POST /api/synth) and its BVH files.
#include "app/server_routes.h"

#include "app/gltf_export.h"
#include "app/motion_edit.h"
#include "motion/bvh.h"
#include "synth/continuation.h"
#include "synth/synth.h"

namespace posemap::app::studio {

void add_synth_file_routes(HttpServer& http, Session& s);
// The seconds of each segment from the keys' "time" (the timeline's), or
// none when no key has one.
std::vector<double> key_segment_seconds(const json& keys);
// Each key's "hold" in seconds (0 without one), or none when no key has one.
std::vector<double> key_holds(const json& keys);

void add_synth_routes(HttpServer& http, Session& s) {
  add_synth_file_routes(http, s);
  http.Post("/api/synth", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    auto m = s.require_model();
    const json body = parse_body(req);
    check_fields(body, {"keys", "path", "tempo", "frames_per_segment", "smooth", "base", "levels", "threshold",
                        "grid", "normalize", "nearest", "foot_lock", "exact_timing", "keep_heading", "continue",
                        "source", "blend"},
                 "POST /api/synth");
    if (!body.contains("keys") || !body["keys"].is_array()) http_fail(400, "'keys' must be an array of key points");
    const json& kj = body["keys"];
    // "continue": seconds of the dynamics' mean from the one key (method.md §6.6).
    double cont = 0.0;
    if (body.contains("continue")) {
      const json& c = body["continue"];
      if (!c.is_number() || !(c.get<double>() >= 0.1 && c.get<double>() <= 30.0))
        http_fail(400, "'continue' must be a number of seconds from 0.1 to 30");
      cont = c.get<double>();
    }
    const std::string source = body_string(body, "source", synth::source_name(synth::kDefaultSource));
    if (source != "captured" && source != "model") http_fail(400, "'source' must be \"captured\" or \"model\"");
    if (cont > 0 && source == "model" && !m->model.gp().dynamics())
      http_fail(400, "'continue' with \"source\": \"model\" needs a model trained with dynamics (train with "
                     "\"dynamics\": \"1\" or \"2\"; the captured source continues without)");
    if (cont > 0 && kj.size() != 1) http_fail(400, "'continue' continues from one key point; got {}", kj.size());
    if (cont == 0 && kj.size() < 2) http_fail(400, "at least two key points are needed (a start and an end)");
    if (kj.size() > 200) http_fail(400, "at most 200 key points");
    std::vector<synth::KeySpec> keys;
    for (std::size_t i = 0; i < kj.size(); ++i) {
      const json& k = kj[i];
      const std::string what = fmt::format("keys[{}]", i);
      if (k.is_object() && k.contains("x")) {
        const Eigen::Vector2d x = latent_point(k["x"], what + ".x");
        synth::check_key_near_box(m->box, x, what);
        synth::KeySpec key;
        key.kind = synth::KeySpec::Kind::Latent;
        key.x = x;
        key.text = fmt::format("x:{},{}", x[0], x[1]);
        keys.push_back(key);
      } else if (k.is_object() && k.contains("spec") && k["spec"].is_string()) {
        const std::string spec = k["spec"].get<std::string>();
        check_spec_is_local(spec, what.c_str());
        keys.push_back(synth::parse_key_spec(spec));
      } else if (k.is_string()) {
        check_spec_is_local(k.get<std::string>(), what.c_str());
        keys.push_back(synth::parse_key_spec(k.get<std::string>()));
      } else {
        http_fail(400, "{} must be {{\"x\": [x, y]}} or {{\"spec\": \"frame:CLIP:INDEX\"}}", what);
      }
    }
    synth::QueryContext ctx;
    ctx.maps = s.map_spec(body);
    ctx.maps.parts = m->parts;
    ctx.threshold = body_threshold(body);
    ctx.nearest = body_bool(body, "nearest", true);
    synth::SynthOptions o;
    o.source = synth::parse_source(source);
    if (body.contains("blend")) {
      const json& b = body["blend"];
      if (!b.is_number() || !(b.get<double>() > 0 && b.get<double>() <= 5))
        http_fail(400, "'blend' must be a number of seconds above 0, at most 5");
      o.blend_seconds = b.get<double>();
    }
    o.path = synth::parse_path_kind(body_string(body, "path", synth::path_kind_name(synth::kDefaultPath)));
    o.frames_per_segment = body_int(body, "frames_per_segment", synth::kDefaultFramesPerSegment, 1, 2000);
    // The training clips' pace (as `posemap synth`) unless a fixed tempo or frames per segment are asked.
    const std::string tempo = body_string(
        body, "tempo", synth::kDefaultTempoData && !body.contains("frames_per_segment") ? "data" : "fixed");
    if (tempo != "fixed" && tempo != "data") http_fail(400, "'tempo' must be \"fixed\" or \"data\"");
    o.tempo_data = tempo == "data";
    o.smooth = body_bool(body, "smooth", false);
    o.foot_lock = body_bool(body, "foot_lock", true);
    o.exact_timing = body_bool(body, "exact_timing", false);
    // Per-key times (the studio's timeline): each key reached at its time.
    if (std::vector<double> secs = key_segment_seconds(kj); !secs.empty()) {
      if (cont > 0) http_fail(400, "'time' on a key does not apply to 'continue'");
      double total = 0;
      for (double t : secs) total += t;
      if (total / synth::source_frame_time(m->model) > static_cast<double>(kMaxSynthFrames))
        http_fail(400, "the keys' times make a motion of {:.4g} s, over {} frames", total, kMaxSynthFrames);
      o.segment_seconds = std::move(secs);
      o.tempo_data = false;
    }
    if (o.path == synth::PathKind::Dynamics && !m->model.gp().dynamics())
      http_fail(400, "'path': \"dynamics\" needs a model trained with dynamics (train with \"dynamics\": \"1\" or \"2\")");
    // Before any work: a fixed tempo gives (keys - 1) × frames_per_segment frames.
    if (!o.tempo_data && (kj.size() - 1) * static_cast<std::size_t>(o.frames_per_segment) > kMaxSynthFrames) {
      http_fail(400, "the motion would have {} frames ({} keys × {} frames_per_segment; at most {})",
                (kj.size() - 1) * static_cast<std::size_t>(o.frames_per_segment), kj.size(),
                o.frames_per_segment, kMaxSynthFrames);
    }
    const auto resolved = synth::resolve_keys(m->model, keys, ctx);
    synth::SynthResult r = cont > 0 ? synth::synthesize_continuation(m->model, resolved.front(), cont, o)
                                    : synth::synthesize(m->model, resolved, o);
    // Holds (the timeline's): each key's pose kept still for its seconds.
    const std::vector<double> holds = key_holds(kj);
    const std::vector<int> held = holds.empty() ? std::vector<int>{} : apply_holds(r, holds);
    if (r.clip.frame_count() > static_cast<int>(kMaxSynthFrames))
      http_fail(400, "the motion would have {} frames (at most {})", r.clip.frame_count(), kMaxSynthFrames);
    int id = 0;
    std::string bvh = motion::format_bvh(r.clip);
    {
      std::lock_guard lock(s.state_mutex);
      id = s.next_synth++;
      s.synth_bvh[id] = bvh;
      while (s.synth_bvh.size() > 16) s.synth_bvh.erase(s.synth_bvh.begin());
    }
    // `posemap synth --json`'s document, with the motion's world positions
    // and where to download its BVH.
    json j = synth::synth_to_json(r, o);
    j["id"] = id;
    j["model_id"] = m->summary["id"];
    j["positions"] = frames_positions_json(m->model.skeleton(), r.clip.frames);
    j["bvh_url"] = fmt::format("/api/synth/{}.bvh", id);
    if (!held.empty()) j["holds"] = held;  // frames added after each key
    send_json(res, j);
    // The newest motion is the session's (a reload or a restart brings it back).
    s.set_last_motion(LastMotion{id, m->summary["id"].get<std::string>(), std::move(j), std::move(bvh)});
  }));
}

namespace {

// ?in=A&out=B (frames kept, 0-based, inclusive) and ?in_place=1 (the root's
// ground travel removed) on a download (motion_edit.h).
bool wants_edit(const httplib::Request& req) {
  return req.has_param("in") || req.has_param("out") || req.has_param("in_place");
}

motion::Clip download_clip(Session& s, const httplib::Request& req, const std::string& text, int id) {
  motion::Clip clip = motion::parse_bvh(text, fmt::format("motion-{}", id));
  if (!wants_edit(req)) return clip;
  DownloadEdit e;
  const int last = clip.frame_count() - 1;
  e.in = param_int(req, "in", 0, 0, last);
  e.out = param_int(req, "out", last, 0, last);
  if (e.out < e.in) http_fail(400, "'out' ({}) is before 'in' ({})", e.out, e.in);
  const std::string place = param_string(req, "in_place", "0");
  if (place != "0" && place != "1") http_fail(400, "parameter 'in_place' must be 0 or 1, got '{}'", place.substr(0, 20));
  e.in_place = place == "1";
  if (auto m = s.current(); m && m->model.has_motion()) e.up_axis = m->model.encoding().up_axis();
  return edit_for_download(clip, e);
}

}  // namespace

std::vector<double> key_segment_seconds(const json& kj) {
  bool any = false;
  for (std::size_t i = 1; i < kj.size(); ++i) any = any || (kj[i].is_object() && kj[i].contains("time"));
  if (!any) return {};
  std::vector<double> t(kj.size(), 0.0), out;
  for (std::size_t i = 0; i < kj.size(); ++i) {
    const bool has = kj[i].is_object() && kj[i].contains("time");
    if (!has && i > 0) http_fail(400, "keys[{}]: no 'time' (give every key after the first a time, or none)", i);
    if (!has) continue;
    const json& v = kj[i]["time"];
    if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < 0 || v.get<double>() > 3600)
      http_fail(400, "keys[{}].time must be a number of seconds from 0 to 3600", i);
    t[i] = v.get<double>();
    if (i == 0 && t[0] != 0) http_fail(400, "keys[0].time must be 0 (the motion starts at the first key)");
    if (i > 0 && !(t[i] > t[i - 1])) http_fail(400, "keys[{}].time ({}) must be later than keys[{}]'s ({})", i, t[i], i - 1, t[i - 1]);
    if (i > 0) out.push_back(t[i] - t[i - 1]);
  }
  return out;
}

std::vector<double> key_holds(const json& kj) {
  std::vector<double> out(kj.size(), 0.0);
  bool any = false;
  for (std::size_t i = 0; i < kj.size(); ++i) {
    if (!kj[i].is_object() || !kj[i].contains("hold")) continue;
    const json& v = kj[i]["hold"];
    if (!v.is_number() || !(v.get<double>() >= 0 && v.get<double>() <= 10))
      http_fail(400, "keys[{}].hold must be a number of seconds from 0 to 10", i);
    out[i] = v.get<double>();
    any = any || out[i] > 0;
  }
  return any ? out : std::vector<double>{};
}

// The generated motions' files: BVH as made, glTF made from it; either
// trimmed or in place when asked.
// The BVH of generated motion `id`, or 404.
static std::string stored_bvh(Session& s, int id) {
  std::lock_guard lock(s.state_mutex);
  auto it = s.synth_bvh.find(id);
  if (it == s.synth_bvh.end()) http_fail(404, "no generated motion {} (only the newest 16 are kept)", id);
  return it->second;
}

void add_synth_file_routes(HttpServer& http, Session& s) {
  http.Get(R"(/api/synth/(\d{1,9})\.bvh)", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    const int id = std::stoi(req.matches[1]);
    std::string text = stored_bvh(s, id);
    if (wants_edit(req)) text = motion::format_bvh(download_clip(s, req, text, id));
    res.set_header("Content-Disposition", fmt::format("attachment; filename=\"motion-{}.bvh\"", id));
    res.set_content(text, "text/plain; charset=utf-8");
  }));
  // The same motion as binary glTF (gltf_export.h), made from its BVH.
  http.Get(R"(/api/synth/(\d{1,9})\.glb)", guarded([&s](const httplib::Request& req, httplib::Response& res) {
    const int id = std::stoi(req.matches[1]);
    std::string text = stored_bvh(s, id);
    const std::string glb = clip_to_glb(download_clip(s, req, text, id));
    res.set_header("Content-Disposition", fmt::format("attachment; filename=\"motion-{}.glb\"", id));
    res.set_content(glb, "model/gltf-binary");
  }));
}

}  // namespace posemap::app::studio
