#include "maps/latent_picture.h"

#include <fmt/format.h>

#include <algorithm>
#include <thread>

#include "base/error.h"
#include "gp/grid_predict.h"

namespace posemap::maps {

LatentField latent_field_from(const Grid& grid, const Eigen::VectorXd& height) {
  if (height.size() != grid.cells())
    fail("the height field has {} values; a {}×{} grid needs {}", height.size(), grid.size,
         grid.size, grid.cells());
  LatentField f;
  f.grid = grid;
  f.height = height;
  f.min = height.minCoeff();
  f.max = height.maxCoeff();
  return f;
}

LatentField compute_latent_field(const model::PoseModel& model, int grid, double margin) {
  Grid g = make_grid(model, grid, margin);
  Eigen::VectorXd xs(g.size), ys(g.size);
  for (int a = 0; a < g.size; ++a) {
    xs(a) = g.point(a, 0).x();
    ys(a) = g.point(0, a).y();
  }
  // Tiled, exact to the bound of gp/grid_predict.h; two workers on big grids.
  int threads = g.cells() >= 2000 ? static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 4u)) : 1;
  return latent_field_from(g, gp::height_grid(model.gp(), xs, ys, threads));
}

nlohmann::json latent_field_to_json(const model::PoseModel& model, const LatentField& field) {
  nlohmann::json j;
  j["format"] = "posemap-latent";
  j["version"] = 1;
  put_grid_json(j, field.grid);
  j["height"] = std::vector<double>(field.height.data(), field.height.data() + field.height.size());
  j["min"] = field.min;
  j["max"] = field.max;
  nlohmann::json pts = nlohmann::json::array();
  const Eigen::MatrixXd& X = model.latent();
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    nlohmann::json p = nlohmann::json::array();
    for (Eigen::Index k = 0; k < X.cols(); ++k) p.push_back(X(i, k));
    pts.push_back(p);
  }
  j["points"] = pts;
  nlohmann::json clips = nlohmann::json::array();
  for (const auto& s : model.segments())
    clips.push_back({{"name", s.name}, {"first_row", s.first_row}, {"rows", s.rows}});
  j["clips"] = clips;
  return j;
}

}  // namespace posemap::maps
