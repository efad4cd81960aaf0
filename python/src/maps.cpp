// posemap.maps and posemap.query: the five pose maps (method.md §4) and
// the target-pose query (§5) on a MapSpec, as `posemap maps` and `posemap
// query` compute them (maps::compute_maps, maps::run_query).
#include <fmt/format.h>

#include <string>

#include "base/error.h"
#include "bindings.h"
#include "maps/map_spec.h"
#include "maps/parts.h"
#include "maps/pose_maps.h"
#include "maps/query.h"
#include "maps/query_json.h"
#include "model/pose_model.h"

namespace posemap::python {
namespace {

// The options of the CLI's --base, --grid, --levels, --keep-heading,
// --normalize and --parts (app/map_args.cpp), checked before any work.
maps::MapSpec make_spec(const model::PoseModel& m, const std::string& base, int grid, int levels,
                        bool keep_heading, const std::string& normalize, const std::string& parts) {
  m.require_motion("pose maps");
  maps::MapSpec s;
  s.base = base;
  s.grid = grid;
  s.levels = levels;
  s.keep_heading = keep_heading;
  s.normalization = maps::parse_normalization(normalize);
  maps::check_grid_fits(m, grid);
  s.parts = maps::model_parts(m, parts);
  for (const auto& w : s.parts->warnings) warn(w);
  return s;
}

// One part's per-cell values as G x G (row iy, column ix: the cell at
// index iy*G + ix, row 0 at the bottom of the box).
template <typename T, typename V>
void put_grid(py::array_t<T>& a, int part, const V& values, int g) {
  T* d = a.mutable_data() + static_cast<std::size_t>(part) * static_cast<std::size_t>(g) * static_cast<std::size_t>(g);
  std::copy(values.begin(), values.end(), d);
}

py::dict maps_dict(const model::PoseModel& m, const maps::PoseMaps& pm) {
  const int g = pm.grid.size;
  const auto G = static_cast<py::ssize_t>(g);
  py::array_t<double> d({py::ssize_t{maps::kPartCount}, G, G}), b({py::ssize_t{maps::kPartCount}, G, G});
  py::array_t<int> level({py::ssize_t{maps::kPartCount}, G, G});
  for (int p = 0; p < maps::kPartCount; ++p) {
    const auto pu = static_cast<std::size_t>(p);
    put_grid(d, p, pm.d[pu], g);
    put_grid(b, p, pm.b[pu], g);
    put_grid(level, p, pm.level[pu], g);
  }
  py::array_t<double> height({G, G});
  std::copy(pm.height.data(), pm.height.data() + pm.height.size(), height.mutable_data());
  py::array_t<int> captured({static_cast<py::ssize_t>(pm.captured_level.size()), py::ssize_t{maps::kPartCount}});
  for (std::size_t i = 0; i < pm.captured_level.size(); ++i)
    std::copy(pm.captured_level[i].begin(), pm.captured_level[i].end(), captured.mutable_data() + 5 * i);
  py::list parts;
  for (int p = 0; p < maps::kPartCount; ++p) parts.append(std::string(maps::part_key(p)));
  py::dict out;
  out["d"] = d;
  out["b"] = b;
  out["level"] = level;
  out["height"] = height;
  out["captured_level"] = captured;
  out["box"] = py::make_tuple(pm.grid.box.x0, pm.grid.box.x1, pm.grid.box.y0, pm.grid.box.y1);
  out["parts"] = parts;
  out["grid"] = g;
  out["levels"] = pm.levels;
  // Everything else of maps.json (base pose, parts' joints, knots), without the grids.
  out["info"] = json_to_python(maps::maps_to_json(pm, m.skeleton(), false));
  return out;
}

std::string labels_text(const py::handle& labels) {
  if (py::isinstance<py::str>(labels)) return labels.cast<std::string>();
  std::string out;
  for (const py::handle& l : labels) {
    const std::string item = py::isinstance<py::str>(l) ? l.cast<std::string>() : "L" + py::str(l).cast<std::string>();
    out += (out.empty() ? "" : ",") + item;
  }
  return out;
}

const char* kMapsDoc = R"(The five pose maps against a base pose, as `posemap maps` computes them.

Returns a dict: 'd' (eq. 9), 'b' (eq. 10, 0..255) and 'level' (1..levels), each
5 x grid x grid (parts in 'parts' order: right_leg, left_leg, right_arm,
left_arm, body; [part, iy, ix] is the latent point x0 + ix (x1-x0)/(G-1),
y0 + iy (y1-y0)/(G-1)); 'height' h(x) (grid x grid); 'captured_level' (N x 5,
the training poses' levels); 'box' (x0, x1, y0, y1); 'grid', 'levels', 'parts'
and 'info' (the rest of maps.json).  base: 'mean', 'rest', 'frame:CLIP:INDEX' or
'pose:FILE.bvh:FRAME'; normalize: 'balanced', 'grid', 'confident' or 'data';
parts: a parts JSON file ('' for the automatic parts).)";

}  // namespace

void bind_maps(py::module_& m) {
  m.def(
      "maps",
      [](const model::PoseModel& model, const std::string& base, int grid, int levels, bool keep_heading,
         const std::string& normalize, const std::string& parts) {
        const maps::MapSpec spec = make_spec(model, base, grid, levels, keep_heading, normalize, parts);
        std::optional<maps::PoseMaps> pm;
        {
          py::gil_scoped_release release;
          pm.emplace(maps::compute_maps(model, spec));
        }
        return maps_dict(model, *pm);
      },
      py::arg("model"), py::kw_only(), py::arg("base") = std::string(maps::kDefaultBase),
      py::arg("grid") = maps::kDefaultGrid, py::arg("levels") = maps::kDefaultLevels,
      py::arg("keep_heading") = false, py::arg("normalize") = std::string(maps::kDefaultNormalization),
      py::arg("parts") = "", kMapsDoc);
  m.def(
      "query",
      [](const model::PoseModel& model, const py::handle& labels, const std::string& threshold, int candidates,
         const std::string& base, int grid, int levels, bool keep_heading, const std::string& normalize,
         const std::string& parts) {
        model.require_motion("a target-pose query");
        maps::Query q;
        q.labels = maps::parse_labels(labels_text(labels));
        q.levels = levels;
        q.threshold = maps::parse_threshold(threshold);
        const maps::MapSpec spec = make_spec(model, base, grid, levels, keep_heading, normalize, parts);
        nlohmann::json j;
        {
          py::gil_scoped_release release;
          const maps::PoseMaps pm = maps::compute_maps(model, spec);
          j = maps::query_answer_json(maps::run_query(model, pm, q), pm, candidates);
        }
        return json_to_python(j);
      },
      py::arg("model"), py::arg("labels"), py::kw_only(), py::arg("threshold") = std::string(maps::kDefaultThreshold),
      py::arg("candidates") = 10, py::arg("base") = std::string(maps::kDefaultBase),
      py::arg("grid") = maps::kDefaultGrid, py::arg("levels") = maps::kDefaultLevels,
      py::arg("keep_heading") = false, py::arg("normalize") = std::string(maps::kDefaultNormalization),
      py::arg("parts") = "",
      R"(The target-pose query of method.md section 5, as `posemap query --json`.

labels: five labels (right leg, left leg, right arm, left arm, body) as 'L1,L1,L1,L2,L2'
  or a list like [1, 1, 1, 2, 2] (0 or '*': any).  threshold: a height, 'pP' (the P-th
  percentile of the training points' h) or 'none'.  The map options as in maps().
Returns the answer as a dict: exact or nearest candidates (latent point, h, levels,
cells), the captured poses with those levels, and the diagnosis of an empty answer.)");
}

}  // namespace posemap::python
