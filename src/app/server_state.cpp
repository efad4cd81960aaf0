// The studio's work kept on the server: the page's
// session, the last motion, projects in and out, and the state folder they
// are autosaved to (server_session.h, project_file.h).
#include "app/server_session.h"

#include <cstdio>

#include "base/error.h"
#include "base/terminal.h"
#include "motion/bvh.h"

namespace posemap::app::studio {

void Session::autosave(const std::function<void(const std::filesystem::path&)>& write) {
  if (options.state_dir.empty()) return;
  std::string error;
  {
    std::lock_guard io(io_mutex);
    try {
      write(options.state_dir);
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  std::lock_guard lock(state_mutex);
  if (!error.empty() && error != autosave_error) {
    const std::string line = printable("warning: autosave failed (the work stays in memory): " + error) + "\n";
    std::fputs(line.c_str(), stderr);
  }
  autosave_error = error;
}

// The snapshot is taken under io_mutex, so of two saves the later state is
// the one on disk.
void Session::autosave_session() {
  autosave([this](const std::filesystem::path& dir) {
    Project p;
    {
      std::lock_guard lock(state_mutex);
      if (model) p.model_name = model->name;
      for (const auto& c : clips) p.clips.push_back(c.name);
      p.session = page_session;
    }
    write_session_part(dir, p);
  });
}

void Session::set_page_session(json session) {
  if (!session.is_object()) http_fail(400, "POST /api/session: the body must be an object (the page's work)");
  check_page_session(session, "POST /api/session");
  {
    std::lock_guard lock(state_mutex);
    page_session = std::move(session);
  }
  autosave_session();
}

void Session::set_last_motion(LastMotion m) {
  json doc = m.doc;
  doc.erase("positions");  // derived from the BVH when it is read back
  const std::string bvh = m.bvh;
  {
    std::lock_guard lock(state_mutex);
    last_motion = std::move(m);
  }
  autosave([&](const std::filesystem::path& dir) { write_motion_part(dir, doc, bvh); });
}

Project Session::project() {
  Project p;
  std::shared_ptr<ModelState> m;
  {
    std::lock_guard lock(state_mutex);
    m = model;
    for (const auto& c : clips) p.clips.push_back(c.name);
    p.session = page_session;
    if (last_motion) {
      p.motion = last_motion->doc;
      p.motion.erase("positions");
      p.motion_bvh = last_motion->bvh;
    }
  }
  if (m) {
    p.model_name = m->name;
    p.model_text = m->model.to_text();
  }
  return p;
}

void Session::open_project(const Project& p, bool persist) {
  if (!p.model_text.empty())
    set_model(model::PoseModel::from_text(p.model_text, "the project's model"),
              p.model_name.empty() ? "project" : p.model_name, persist);
  {
    std::lock_guard lock(state_mutex);
    page_session = p.session;
  }
  auto m = current();
  const std::string id = m ? m->summary["id"].get<std::string>() : "";
  // A motion made on another model is not this one's (its frames would be
  // read against another skeleton's meaning).
  if (!p.motion.is_null() && m && p.motion.value("model_id", std::string()) == id) {
    const motion::Clip clip = motion::parse_bvh(p.motion_bvh, "the project's motion");
    if (clip.skeleton.joints.size() != m->model.skeleton().joints.size())
      fail("the project's motion has {} joints, its model {}", clip.skeleton.joints.size(),
           m->model.skeleton().joints.size());
    LastMotion lm;
    lm.model_id = id;
    lm.bvh = p.motion_bvh;
    lm.doc = p.motion;
    lm.doc["positions"] = frames_positions_json(clip.skeleton, clip.frames);
    {
      // Its old id when free (a restart: the page's download link stays good).
      std::lock_guard lock(state_mutex);
      const int want = p.motion.value("id", 0);
      lm.id = want > 0 && !synth_bvh.contains(want) ? want : next_synth;
      next_synth = std::max(next_synth, lm.id + 1);
      synth_bvh[lm.id] = lm.bvh;
      while (synth_bvh.size() > 16) synth_bvh.erase(synth_bvh.begin());
    }
    lm.doc["id"] = lm.id;
    lm.doc["bvh_url"] = fmt::format("/api/synth/{}.bvh", lm.id);
    if (persist) {
      set_last_motion(std::move(lm));
    } else {
      std::lock_guard lock(state_mutex);
      last_motion = std::move(lm);
    }
  } else if (persist) {
    {
      std::lock_guard lock(state_mutex);
      last_motion.reset();
    }
    autosave([](const std::filesystem::path& dir) { write_motion_part(dir, nullptr, ""); });
  }
  if (persist) autosave_session();
}

std::string Session::restore_state(bool with_model) {
  if (options.state_dir.empty()) return {};
  Project p = read_project_folder(options.state_dir);
  if (!with_model) p.model_text.clear();
  open_project(p, false);
  std::vector<std::string> what;
  if (!p.model_text.empty()) what.push_back(fmt::format("the model '{}'", p.model_name));
  if (p.session.is_object())
    what.push_back(fmt::format("the page's session ({} keys)", p.session.contains("keys") ? p.session["keys"].size() : 0));
  {
    std::lock_guard lock(state_mutex);
    if (last_motion) what.push_back(fmt::format("the last motion ({} frames)", last_motion->doc.value("frames", 0)));
  }
  std::string out;
  for (std::size_t i = 0; i < what.size(); ++i) out += (i ? i + 1 == what.size() ? " and " : ", " : "") + what[i];
  return out;
}

}  // namespace posemap::app::studio
