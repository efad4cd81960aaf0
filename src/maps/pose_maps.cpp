#include "maps/pose_maps.h"

#include <Eigen/Geometry>

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cmath>
#include <limits>
#include <numbers>
#include <thread>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "base/error.h"
#include "base/parallel.h"
#include "model/pose_source.h"
#include "motion/fk.h"
#include "motion/fk_runtime.h"
#include "gp/grid_predict.h"

namespace posemap::maps {

// ---- grid ----------------------------------------------------------------

LatentBox latent_box(const model::PoseModel& model, double margin) {
  const Eigen::MatrixXd& X = model.latent();
  if (X.cols() != 2)
    fail("pose maps and latent pictures need a 2-D latent space; this model has {} latent "
         "dimension(s)",
         X.cols());
  if (X.rows() < 1) fail("the model has no training points");
  LatentBox b;
  b.x0 = X.col(0).minCoeff();
  b.x1 = X.col(0).maxCoeff();
  b.y0 = X.col(1).minCoeff();
  b.y1 = X.col(1).maxCoeff();
  auto widen = [margin](double& lo, double& hi) {
    if (!(hi - lo > 1e-12)) {
      double c = 0.5 * (lo + hi);
      lo = c - 0.5;
      hi = c + 0.5;
    }
    double m = margin * (hi - lo);
    lo -= m;
    hi += m;
  };
  widen(b.x0, b.x1);
  widen(b.y0, b.y1);
  return b;
}

Eigen::Vector2d Grid::point(int ix, int iy) const {
  double s = static_cast<double>(size - 1);
  return {box.x0 + (box.x1 - box.x0) * ix / s, box.y0 + (box.y1 - box.y0) * iy / s};
}

Eigen::MatrixXd Grid::points() const {
  Eigen::MatrixXd P(cells(), 2);
  for (int iy = 0; iy < size; ++iy)
    for (int ix = 0; ix < size; ++ix) P.row(index(ix, iy)) = point(ix, iy).transpose();
  return P;
}

int Grid::nearest_cell(const Eigen::Vector2d& x) const {
  double s = static_cast<double>(size - 1);
  auto cell = [&](double v, double lo, double hi) {
    double t = (v - lo) / (hi - lo) * s;
    return static_cast<int>(std::clamp(std::lround(t), 0L, static_cast<long>(size - 1)));
  };
  return index(cell(x.x(), box.x0, box.x1), cell(x.y(), box.y0, box.y1));
}

Grid make_grid(const model::PoseModel& model, int size, double margin) {
  if (size < 2 || size > 4096) fail("the grid size must be between 2 and 4096 (got {})", size);
  return Grid{latent_box(model, margin), size};
}

// ---- normalised positions ------------------------------------------------

namespace {

// Asks for transparent huge pages on a large output buffer (Linux, where THP
// is "madvise"): the first touch of 4 KiB pages dominates the 512×512 grid
// on virtual machines (~240 MB of positions).  Only a hint; errors ignored.
void advise_huge_pages([[maybe_unused]] void* data, [[maybe_unused]] std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t kPage = 4096;
  auto begin = (reinterpret_cast<std::uintptr_t>(data) + kPage - 1) & ~(kPage - 1);
  auto end = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kPage - 1);
  if (bytes >= (std::size_t{8} << 20) && end > begin)
    (void)madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#endif
}

int thread_count(int requested, int cells) {
  int hw = static_cast<int>(std::thread::hardware_concurrency());
  int t = requested > 0 ? requested : std::clamp(hw, 1, 4);
  if (cells < 2000) t = 1;  // not worth a thread
  return std::max(1, t);
}

}  // namespace

// ---- base poses ----------------------------------------------------------

namespace {

int parse_int(std::string_view s, std::string_view what, std::string_view spec) {
  int v = 0;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size() || s.empty())
    fail("'{}': {} '{}' is not an integer", spec, what, s);
  return v;
}

std::string clip_names(const model::PoseModel& model) {
  std::string out;
  for (const auto& s : model.segments()) out += (out.empty() ? "" : ", ") + s.name;
  return out;
}

Eigen::RowVectorXd rest_channels(const motion::Skeleton& s) {
  Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(s.channel_count);
  if (s.position_reading == motion::PositionReading::Replace) {
    // Replace reading: position channels stand for the OFFSET, so the rest
    // pose writes the OFFSET there.
    for (const motion::Joint& j : s.joints)
      for (size_t c = 0; c < j.channels.size(); ++c)
        if (motion::is_position(j.channels[c]))
          row(j.first_channel + static_cast<int>(c)) = j.offset[motion::channel_axis(j.channels[c])];
  }
  return row;
}

}  // namespace

int training_row(const model::PoseModel& model, std::string_view clip, int index) {
  const auto& segs = model.segments();
  const motion::Segment* seg = nullptr;
  for (const auto& s : segs)
    if (s.name == clip) seg = &s;
  if (!seg && !clip.empty() && std::all_of(clip.begin(), clip.end(), ::isdigit)) {
    int k = parse_int(clip, "clip number", clip);
    if (k >= 0 && k < static_cast<int>(segs.size())) seg = &segs[static_cast<size_t>(k)];
  }
  if (!seg) fail("the model has no clip '{}' (its clips: {})", clip, clip_names(model));
  int i = index < 0 ? seg->rows + index : index;
  if (i < 0 || i >= seg->rows)
    fail("clip '{}' has {} training frames: index {} is out of range (use 0..{} or -1 for the last)",
         seg->name, seg->rows, index, seg->rows - 1);
  return seg->first_row + i;
}

BasePose resolve_base_pose(const model::PoseModel& model, std::string_view spec) {
  model.require_motion("a base pose");
  BasePose base;
  base.spec = std::string(spec);
  const motion::Skeleton& s = model.skeleton();
  if (spec == "rest") {
    base.channels = rest_channels(s);
    base.description = "rest pose";
    return base;
  }
  if (spec == "mean") {
    Eigen::RowVectorXd mu = model.gp().mean().transpose();
    base.channels = model.encoding().decode_pose(mu);
    base.description = "mean pose";
    return base;
  }
  if (spec.starts_with("frame:")) {
    std::string_view rest = spec.substr(6);
    auto colon = rest.rfind(':');
    if (colon == std::string_view::npos)
      fail("base pose '{}': expected frame:CLIP:INDEX", spec);
    std::string clip(rest.substr(0, colon));
    int index = parse_int(rest.substr(colon + 1), "frame index", spec);
    int row = training_row(model, clip, index);
    Eigen::MatrixXd x = model.latent().row(row);
    base.channels = model.pose_channels(x).row(0);
    base.latent = Eigen::Vector2d(x(0, 0), x.cols() > 1 ? x(0, 1) : 0.0);
    base.training_row = row;
    const motion::Segment* seg = nullptr;
    for (const auto& sg : model.segments())
      if (row >= sg.first_row && row < sg.first_row + sg.rows) seg = &sg;
    base.description = fmt::format("{} frame {} (training row {})", seg ? seg->name : clip,
                                   seg ? row - seg->first_row : index, row);
    return base;
  }
  if (spec.starts_with("pose:")) {
    std::string_view rest = spec.substr(5);
    auto colon = rest.rfind(':');
    if (colon == std::string_view::npos || colon == 0)
      fail("base pose '{}': expected pose:FILE.bvh:FRAME", spec);
    std::string path(rest.substr(0, colon));
    int frame = parse_int(rest.substr(colon + 1), "frame", spec);
    model::PoseFromFile pose = model::read_pose_frame(model, path, frame);
    base.channels = pose.channels;
    Eigen::MatrixXd x = model.project(pose.features);
    if (x.cols() >= 2) base.latent = Eigen::Vector2d(x(0, 0), x(0, 1));
    base.description = fmt::format("{} frame {}", std::filesystem::path(path).filename().string(), frame);
    return base;
  }
  fail("unknown base pose '{}' (expected frame:CLIP:INDEX, rest, mean or pose:FILE.bvh:FRAME)", spec);
}

// ---- grid poses and maps -------------------------------------------------

GridPoses compute_grid_poses(const model::PoseModel& model, const GridPoseOptions& options) {
  model.require_motion("pose maps");
  GridPoses out;
  out.grid = make_grid(model, options.grid, options.margin);
  out.keep_heading = options.keep_heading;
  const motion::Skeleton& s = model.skeleton();
  out.joints = static_cast<int>(s.joints.size());
  const int cells = out.grid.cells();
  out.positions.resize(cells, 3 * out.joints);
  advise_huge_pages(out.positions.data(), static_cast<std::size_t>(out.positions.size()) * sizeof(double));
  if (options.with_height) out.height.resize(cells);
  const motion::CompiledSkeleton fk(s);
  // f(x) and σ²(x) tile by tile (gp/grid_predict.h: exact to a stated
  // truncation bound), decoded and put through FK inside the same workers.
  gp::GridPredictOptions po;
  po.variance = options.with_height;
  po.threads = thread_count(options.threads, cells);
  Eigen::VectorXd xs(out.grid.size), ys(out.grid.size);
  for (int a = 0; a < out.grid.size; ++a) {
    xs(a) = out.grid.point(a, 0).x();
    ys(a) = out.grid.point(0, a).y();
  }
  const gp::LatentGp& g = model.gp();
  gp::predict_grid_tiles(g, xs, ys, po, [&](const gp::GridTile& t) {
    std::vector<Eigen::Vector3d> pos;
    std::vector<Eigen::Matrix3d> rot;
    motion::LocalPose local;
    // Positions of the tile's cells, one cell per row (each cell's writes
    // contiguous), then copied into the joint-major out.positions in runs of
    // whole tile rows (scattered single writes into the cells × 3J matrix
    // miss the cache at every one; a column-major tile buffer, whose column
    // stride is a power of two for square tiles, was slower still: its 3J
    // writes per cell share one L1 set).  A cell's features are a
    // contiguous row of the row-major t.features, decoded in place.
    thread_local Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> tp;
    const Eigen::Index tcells = static_cast<Eigen::Index>(t.nx) * t.ny;
    tp.resize(tcells, 3 * out.joints);
    for (Eigen::Index cell = 0; cell < tcells; ++cell) {
      model.encoding().decode_pose_local(t.features.row(cell), fk, local);
      fk.normalized(local, options.keep_heading, pos, rot, [&](int k, const Eigen::Vector3d& p) {
        tp(cell, 3 * k) = p.x();
        tp(cell, 3 * k + 1) = p.y();
        tp(cell, 3 * k + 2) = p.z();
      });
    }
    for (int ly = 0; ly < t.ny; ++ly) {
      const int c0 = out.grid.index(t.ix0, t.iy0 + ly);
      out.positions.block(c0, 0, t.nx, tp.cols()) = tp.middleRows(static_cast<Eigen::Index>(ly) * t.nx, t.nx);
      if (options.with_height)
        for (int lx = 0; lx < t.nx; ++lx)
          out.height(c0 + lx) = gp::height_from_variance(g, xs(t.ix0 + lx), ys(t.iy0 + ly),
                                                         t.variance(static_cast<Eigen::Index>(ly) * t.nx + lx));
    }
  });
  return out;
}

int level_of(double b, int levels) {
  int l = static_cast<int>(std::floor(b * levels / 256.0)) + 1;
  return std::clamp(l, 1, levels);
}

double brightness_of(const std::vector<double>& knots, int levels, double d) {
  if (knots.size() == 2) {  // eq. (10) between a min and a max
    const double lo = knots[0], hi = knots[1];
    return hi - lo > 0 ? std::clamp(255.0 * (hi - d) / (hi - lo), 0.0, 255.0) : 255.0;
  }
  if (knots.size() != static_cast<size_t>(levels) + 1) fail("a balanced scale needs {} knots (got {})", levels + 1, knots.size());
  if (d <= knots.front()) return 255.0;
  if (d >= knots.back()) return 0.0;
  // Knot k sits at b = 256·(B−k)/B: the top of band B−k.  Ties (equal knots)
  // are skipped, so d falls in the last band that starts at or below it.
  size_t k = static_cast<size_t>(std::upper_bound(knots.begin(), knots.end(), d) - knots.begin()) - 1;
  const double B = levels;
  const double t = (d - knots[k]) / (knots[k + 1] - knots[k]);
  return std::clamp(256.0 * (B - static_cast<double>(k) - t) / B, 0.0, 255.0);
}

namespace {
// Puts the order statistics at the sorted, distinct positions [pb, pe) of
// v[0..n) in place (v[pos] as a full sort would leave it): nth_element at the
// middle position, then each side on its own, N log k work for k positions.
void place_order_statistics(double* v, std::size_t n, const std::size_t* pb, const std::size_t* pe,
                            std::size_t offset) {
  if (pb == pe) return;
  const std::size_t* mid = pb + (pe - pb) / 2;
  const std::size_t at = *mid - offset;
  std::nth_element(v, v + at, v + n);
  place_order_statistics(v, at, pb, mid, offset);
  place_order_statistics(v + at + 1, n - at - 1, mid + 1, pe, offset + at + 1);
}
}  // namespace

std::vector<double> quantile_knots(std::vector<double> v, int levels) {
  if (v.empty()) fail("a balanced scale needs captured poses");
  // Only the order statistics either side of each knot are needed (the
  // values a sort would give, without sorting 100,000 distances per part).
  std::vector<std::size_t> at;
  for (int k = 0; k <= levels; ++k) {
    const double pos = static_cast<double>(k) / levels * static_cast<double>(v.size() - 1);
    const auto i = static_cast<size_t>(std::floor(pos));
    at.push_back(i);
    at.push_back(std::min(i + 1, v.size() - 1));
  }
  std::sort(at.begin(), at.end());
  at.erase(std::unique(at.begin(), at.end()), at.end());
  place_order_statistics(v.data(), v.size(), at.data(), at.data() + at.size(), 0);
  std::vector<double> q(static_cast<size_t>(levels) + 1);
  for (int k = 0; k <= levels; ++k) {
    const double pos = static_cast<double>(k) / levels * static_cast<double>(v.size() - 1);
    const auto i = static_cast<size_t>(std::floor(pos));
    const size_t j = std::min(i + 1, v.size() - 1);
    q[static_cast<size_t>(k)] = v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
  }
  return q;
}

PoseMaps compute_pose_maps(const model::PoseModel& model, const GridPoses& poses, const Parts& parts,
                           const BasePose& base, const MapOptions& options) {
  const int levels = options.levels;
  if (levels < 1 || levels > 256) fail("the number of levels must be between 1 and 256 (got {})", levels);
  const motion::Skeleton& s = model.skeleton();
  if (parts.part_of_joint.size() != s.joints.size())
    fail("the body-part assignment has {} joints; the model's skeleton has {}",
         parts.part_of_joint.size(), s.joints.size());
  if (base.channels.size() != s.channel_count)
    fail("the base pose has {} channels; the model's skeleton has {}", base.channels.size(),
         s.channel_count);
  PoseMaps m;
  m.grid = poses.grid;
  m.levels = levels;
  m.keep_heading = poses.keep_heading;
  m.base = base;
  m.parts = parts;
  m.height = poses.height;
  m.normalization = options.normalization;
  // Cells that set the min and max of eq. (10).
  std::vector<int> norm_cells;
  if (options.normalization == Normalization::Confident) {
    if (poses.height.size() != m.grid.cells()) fail("confident normalisation needs the grid's heights h(x)");
    if (!(options.confident_percentile >= 0 && options.confident_percentile <= 100))
      fail("the confident percentile must be between 0 and 100 (got {})", options.confident_percentile);
    Eigen::VectorXd ht = model.height(model.latent());
    std::vector<double> v(ht.data(), ht.data() + ht.size());
    std::sort(v.begin(), v.end());
    double thr = v[static_cast<size_t>(std::floor(options.confident_percentile / 100.0 * static_cast<double>(v.size() - 1)))];
    for (int c = 0; c < m.grid.cells(); ++c)
      if (poses.height(c) >= thr) norm_cells.push_back(c);
  }
  Eigen::MatrixX3d P = motion::normalized_positions(s, base.channels.data(), poses.keep_heading);
  // Data normalisation: the training points' reconstructions f(x_i), the
  // poses the model was shown, set the range.
  // Every normalisation also gives the captured poses their levels.
  const bool data_scale = options.normalization == Normalization::Data || options.normalization == Normalization::Balanced;
  const Eigen::MatrixXf& data_poses = model.training_positions(poses.keep_heading);
  const auto captured = static_cast<size_t>(data_poses.rows());
  m.captured_level.assign(captured, {});
  const int cells = m.grid.cells();
  const int threads =
      captured + static_cast<size_t>(cells) >= 20000 ? std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, 2) : 1;
  // Three phases, each split so that two threads share it evenly: the
  // captured poses' distances by (part, block of rows), then each part's
  // map and scale, then the captured poses' levels by blocks of rows (each
  // block writes its own rows of captured_level).
  constexpr Eigen::Index kBlock = 2048;
  const auto n_captured = static_cast<Eigen::Index>(captured);
  const int blocks = static_cast<int>((n_captured + kBlock - 1) / kBlock);
  std::array<std::vector<double>, kPartCount> e;
  std::array<std::vector<double>, kPartCount> e_lo, e_hi;  // per block
  for (int j = 0; j < kPartCount; ++j) {
    e[static_cast<size_t>(j)].resize(captured);
    e_lo[static_cast<size_t>(j)].resize(static_cast<size_t>(blocks));
    e_hi[static_cast<size_t>(j)].resize(static_cast<size_t>(blocks));
  }
  parallel_for(kPartCount * blocks, threads, [&](int task) {
    const auto ju = static_cast<size_t>(task / blocks);
    const int block = task % blocks;
    const Eigen::Index r0 = static_cast<Eigen::Index>(block) * kBlock, nb = std::min(kBlock, n_captured - r0);
    // Eq. (9) for every captured pose, the part's joints only, a coordinate
    // column at a time within the block: on 100,000 rows memory traffic is
    // the cost, so the columns are single precision and so is the block's
    // sum (a few parts in 10⁶ of a distance, far below a level's width).
    Eigen::ArrayXf sum = Eigen::ArrayXf::Zero(nb);
    for (int k : parts.joints[ju])
      for (int a = 0; a < 3; ++a)
        sum += (data_poses.col(3 * k + a).segment(r0, nb).array() - static_cast<float>(P(k, a))).square();
    Eigen::Map<Eigen::ArrayXd>(e[ju].data() + r0, nb) = sum.cast<double>();
    e_lo[ju][static_cast<size_t>(block)] = static_cast<double>(sum.minCoeff());
    e_hi[ju][static_cast<size_t>(block)] = static_cast<double>(sum.maxCoeff());
  });
  parallel_for(kPartCount, threads, [&](int j) {
    auto ju = static_cast<size_t>(j);
    // Eq. (9), one coordinate column at a time (vectorised over the grid).
    Eigen::ArrayXd d = Eigen::ArrayXd::Zero(cells);
    for (int k : parts.joints[ju])
      for (int a = 0; a < 3; ++a) d += (poses.positions.col(3 * k + a).array() - P(k, a)).square();
    m.d[ju].assign(d.data(), d.data() + cells);
    // Eq. (10): dark = different, bright = similar.
    double lo = d.minCoeff(), hi = d.maxCoeff();
    if (!norm_cells.empty()) {
      lo = hi = d(norm_cells[0]);
      for (int c : norm_cells) {
        lo = std::min(lo, d(c));
        hi = std::max(hi, d(c));
      }
    }
    std::vector<double> knots;
    if (data_scale && captured > 0) {
      lo = *std::min_element(e_lo[ju].begin(), e_lo[ju].end());
      hi = *std::max_element(e_hi[ju].begin(), e_hi[ju].end());
      if (options.normalization == Normalization::Balanced) knots = quantile_knots(e[ju], levels);
    }
    if (knots.empty()) knots = {lo, hi};
    m.norm_min[ju] = lo;
    m.norm_max[ju] = hi;
    m.b[ju].resize(static_cast<size_t>(cells));
    m.level[ju].resize(static_cast<size_t>(cells));
    for (int c = 0; c < cells; ++c) {
      const double b = brightness_of(knots, levels, d(c));
      m.b[ju][static_cast<size_t>(c)] = b;
      m.level[ju][static_cast<size_t>(c)] = level_of(b, levels);
    }
    m.knots[ju] = std::move(knots);
  });
  parallel_for(blocks, threads, [&](int block) {
    const auto r0 = static_cast<size_t>(block) * static_cast<size_t>(kBlock);
    const size_t r1 = std::min(captured, r0 + static_cast<size_t>(kBlock));
    for (size_t j = 0; j < kPartCount; ++j)
      for (size_t r = r0; r < r1; ++r) m.captured_level[r][j] = level_of(brightness_of(m.knots[j], levels, e[j][r]), levels);
  });
  return m;
}

PoseMaps compute_pose_maps(const model::PoseModel& model, const GridPoses& poses, const Parts& parts,
                           const BasePose& base, int levels) {
  MapOptions o;
  o.levels = levels;
  return compute_pose_maps(model, poses, parts, base, o);
}

Normalization parse_normalization(std::string_view text) {
  if (text == "balanced") return Normalization::Balanced;
  if (text == "grid") return Normalization::Grid;
  if (text == "confident") return Normalization::Confident;
  if (text == "data") return Normalization::Data;
  fail("unknown normalisation '{}' (expected balanced, grid, confident or data)", text);
}

std::string_view normalization_name(Normalization n) {
  switch (n) {
    case Normalization::Balanced: return "balanced";
    case Normalization::Grid: return "grid";
    case Normalization::Confident: return "confident";
    case Normalization::Data: return "data";
  }
  return "balanced";
}

PoseMaps compute_pose_maps(const model::PoseModel& model, const Parts& parts, const BasePose& base,
                           int levels, const GridPoseOptions& options) {
  GridPoses poses = compute_grid_poses(model, options);
  return compute_pose_maps(model, poses, parts, base, levels);
}

nlohmann::json box_to_json(const LatentBox& box) {
  return {{"x0", box.x0}, {"x1", box.x1}, {"y0", box.y0}, {"y1", box.y1}};
}

void put_grid_json(nlohmann::json& j, const Grid& grid) {
  j["grid"] = grid.size;
  j["box"] = box_to_json(grid.box);
  j["layout"] = "index = iy*grid + ix; x = x0 + ix*(x1-x0)/(grid-1); y = y0 + iy*(y1-y0)/(grid-1)";
}

nlohmann::json maps_to_json(const PoseMaps& maps, const motion::Skeleton& skeleton, bool include_grids) {
  nlohmann::json j;
  j["format"] = "posemap-maps";
  j["version"] = 1;
  put_grid_json(j, maps.grid);
  j["levels"] = maps.levels;
  j["keep_heading"] = maps.keep_heading;
  j["normalization"] = std::string(normalization_name(maps.normalization));
  nlohmann::json base = {{"spec", maps.base.spec}, {"description", maps.base.description}};
  base["latent"] = maps.base.latent ? nlohmann::json{maps.base.latent->x(), maps.base.latent->y()} : nlohmann::json(nullptr);
  base["training_row"] = maps.base.training_row;  // -1: not a training frame
  // World positions of the base pose, x y z per joint (the studio's ghost).
  nlohmann::json positions = nlohmann::json::array();
  if (maps.base.channels.size() == skeleton.channel_count) {
    motion::WorldPose wp;
    motion::forward_kinematics(skeleton, maps.base.channels.data(), wp);
    for (const auto& p : wp.position)
      for (int k = 0; k < 3; ++k) positions.push_back(std::isfinite(p[k]) ? std::round(p[k] * 1e5) / 1e5 : p[k]);
  }
  base["positions"] = positions;
  j["base"] = base;
  j["parts"] = parts_to_json(maps.parts, skeleton)["parts"];
  if (include_grids && maps.height.size() > 0)
    j["height"] = std::vector<double>(maps.height.data(), maps.height.data() + maps.height.size());
  nlohmann::json parts = nlohmann::json::object();
  for (int p = 0; p < kPartCount; ++p) {
    auto pu = static_cast<size_t>(p);
    nlohmann::json e;
    e["d_min"] = *std::min_element(maps.d[pu].begin(), maps.d[pu].end());
    e["d_max"] = *std::max_element(maps.d[pu].begin(), maps.d[pu].end());
    e["norm_min"] = maps.norm_min[pu];
    e["norm_max"] = maps.norm_max[pu];
    e["knots"] = maps.knots[pu];
    if (include_grids) {
      e["d"] = maps.d[pu];
      e["b"] = maps.b[pu];
      e["level"] = maps.level[pu];
    }
    parts[std::string(part_key(p))] = e;
  }
  j["maps"] = parts;
  return j;
}

}  // namespace posemap::maps
