// The parts of the Scaled GPLVM the dense and the sparse model share, and
// their fields of the "gp" object (docs/model-format.md).
#include "gp/gplvm_base.h"

#include <cmath>
#include <utility>

#include "base/error.h"
#include "base/npz.h"
#include "gp/projection.h"

namespace posemap::gp {

namespace {

const nlohmann::json& field(const nlohmann::json& j, const char* name) {
  if (!j.is_object()) fail("gp: expected an object");
  auto it = j.find(name);
  if (it == j.end()) fail("gp: missing field '{}'", name);
  return *it;
}

double number(const nlohmann::json& j, const char* name) {
  const auto& v = field(j, name);
  if (!v.is_number()) fail("gp: field '{}' must be a number", name);
  return v.get<double>();
}

Eigen::VectorXd vector(const nlohmann::json& j, const char* name, Eigen::Index size) {
  const auto& v = field(j, name);
  if (!v.is_array() || static_cast<Eigen::Index>(v.size()) != size)
    fail("gp: field '{}' must be an array of {} numbers", name, size);
  Eigen::VectorXd out(size);
  for (Eigen::Index i = 0; i < size; ++i) {
    const auto& e = v[static_cast<std::size_t>(i)];
    if (!e.is_number()) fail("gp: field '{}' entry {} is not a number", name, i);
    out(i) = e.get<double>();
  }
  return out;
}

// The plausible magnitudes of docs/model-format.md.
constexpr double kMaxLogParameter = 50;  // e^50 ≈ 5·10^21
constexpr double kMaxModelValue = 1e6;

// Every entry of `m` finite and within ±`bound` (a log_alpha of
// 800 or centred data of 1e308 loaded and gave NaN poses with exit 0).
void check_range(const Eigen::MatrixXd& m, const char* name, double bound) {
  for (Eigen::Index i = 0; i < m.size(); ++i) {
    const double v = m.data()[i];
    if (!std::isfinite(v)) fail("gp: field '{}' holds a number that is not finite", name);
    if (std::abs(v) > bound) fail("gp: field '{}' holds {}, beyond the ±{:g} a model can hold", name, v, bound);
  }
}

}  // namespace

Eigen::MatrixXd matrix_from_json(const nlohmann::json& j, const char* name, Eigen::Index rows,
                                 Eigen::Index cols) {
  const auto& v = field(j, name);
  // A binary model (base/npz.h): the field names an array of the archive.
  if (v.is_object() && npz::current_archive()) return npz::current_archive()->matrix(v, rows, cols, name);
  if (!v.is_array() || static_cast<Eigen::Index>(v.size()) != rows)
    fail("gp: field '{}' must be an array of {} rows", name, rows);
  // The shape first: the matrix is allocated only for numbers the file holds
  // (a claimed latent_dim of 10^7 must not allocate N × 10^7 first).
  for (Eigen::Index i = 0; i < rows; ++i) {
    const auto& row = v[static_cast<std::size_t>(i)];
    if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != cols)
      fail("gp: field '{}' row {} must have {} numbers", name, i, cols);
  }
  Eigen::MatrixXd out(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i) {
    const auto& row = v[static_cast<std::size_t>(i)];
    for (Eigen::Index c = 0; c < cols; ++c) {
      const auto& e = row[static_cast<std::size_t>(c)];
      if (!e.is_number()) fail("gp: field '{}' row {} entry {} is not a number", name, i, c);
      out(i, c) = e.get<double>();
    }
  }
  return out;
}

nlohmann::json rows_json(const Eigen::MatrixXd& m) {
  if (npz::Writer* w = npz::current_writer()) return w->add(m);  // a binary model: the array beside the JSON
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(i, c));
    a.push_back(std::move(row));
  }
  return a;
}

namespace {

nlohmann::json vector_json(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

}  // namespace

GplvmBase::GplvmBase(GplvmData d)
    : mean_(std::move(d.mean)),
      Y_(std::move(d.centred)),
      X_(std::move(d.latent)),
      log_alpha_(d.log_alpha),
      log_beta_(d.log_beta),
      log_gamma_(d.log_gamma),
      log_w_(std::move(d.log_scales)),
      plain_(d.plain),
      scale_mode_(d.scales),
      active_(std::move(d.active)) {
  if (active_.empty())
    for (int k = 0; k < Y_.cols(); ++k) active_.push_back(k);
  for (std::size_t i = 0; i < active_.size(); ++i)
    if (active_[i] < 0 || active_[i] >= Y_.cols() || (i > 0 && active_[i] <= active_[i - 1]))
      fail("the model's active columns must be increasing column numbers below {}", Y_.cols());
  if (Y_.rows() < 1 || Y_.cols() < 1) fail("the model has no data");
  if (mean_.size() != Y_.cols() || log_w_.size() != Y_.cols() || X_.rows() != Y_.rows() || X_.cols() < 1)
    fail("the model's parts disagree in size (data {}×{}, mean {}, scales {}, latent {}×{})", Y_.rows(), Y_.cols(),
         mean_.size(), log_w_.size(), X_.rows(), X_.cols());
}

Eigen::MatrixXd GplvmBase::active_data() const {
  if (static_cast<Eigen::Index>(active_.size()) == Y_.cols()) return Y_;
  Eigen::MatrixXd out(Y_.rows(), static_cast<Eigen::Index>(active_.size()));
  for (std::size_t a = 0; a < active_.size(); ++a) out.col(static_cast<Eigen::Index>(a)) = Y_.col(active_[a]);
  return out;
}

void GplvmBase::write_kernel_parameters(Eigen::VectorXd& p, Eigen::Index o) const {
  p(o) = log_alpha_;
  p(o + 1) = log_beta_;
  p(o + 2) = log_gamma_;
  if (joint_scales())
    for (std::size_t a = 0; a < active_.size(); ++a) p(o + 3 + static_cast<Eigen::Index>(a)) = log_w_(active_[a]);
}

void GplvmBase::read_kernel_parameters(const Eigen::VectorXd& p, Eigen::Index o, const Eigen::VectorXd& log_scales) {
  log_alpha_ = p(o);
  log_beta_ = p(o + 1);
  log_gamma_ = p(o + 2);
  for (std::size_t a = 0; a < active_.size(); ++a) log_w_(active_[a]) = log_scales(static_cast<Eigen::Index>(a));
}

Eigen::VectorXd GplvmBase::parameters() const {
  const Eigen::Index nx = X_.size();
  const Eigen::MatrixXd* Z = inducing_parameters();
  const Eigen::Index nz = Z ? Z->size() : 0;
  const Eigen::VectorXd tail = trailing_parameters();
  Eigen::VectorXd p(nx + nz + kernel_parameter_count() + tail.size());
  p.head(nx) = Eigen::Map<const Eigen::VectorXd>(X_.data(), nx);
  if (Z) p.segment(nx, nz) = Eigen::Map<const Eigen::VectorXd>(Z->data(), nz);
  write_kernel_parameters(p, nx + nz);
  p.tail(tail.size()) = tail;
  return p;
}

void GplvmBase::set_parameters(const Eigen::VectorXd& p, const Eigen::VectorXd& log_scales) {
  const Eigen::Index nx = X_.size();
  const Eigen::MatrixXd* Z = inducing_parameters();
  const Eigen::Index nz = Z ? Z->size() : 0;
  X_ = Eigen::Map<const Eigen::MatrixXd>(p.data(), X_.rows(), X_.cols());
  read_kernel_parameters(p, nx + nz, log_scales);
  adopt_parameters(p, nx, nx + nz + kernel_parameter_count());
}

Eigen::MatrixXd GplvmBase::project(const Eigen::MatrixXd& features, int starts) const {
  ProjectOptions o;
  o.starts = starts;
  return project_features(static_cast<const LatentGp&>(*this), features, o);
}

double GplvmBase::projection_score(const Eigen::RowVectorXd& y, const Eigen::RowVectorXd& x) const {
  const GridBasis g = grid_basis();
  const ProjectionBasis b{*g.points, *g.quad, *g.weights, kernel(), modelled_features(), projection_floor()};
  return -projection_phi(b, y - mean_.transpose(), scales().array().square(), x.transpose(), nullptr);
}

GridBasis GplvmBase::basis(const Eigen::MatrixXd& points, const Eigen::MatrixXd& weights, const Eigen::MatrixXd& quad,
                           double quad_norm) const {
  GridBasis b;
  b.points = &points;
  b.weights = &weights;
  b.quad = &quad;
  b.mean = &mean_;
  b.alpha = alpha();
  b.gamma = gamma();
  b.noise = 1.0 / beta();
  b.quad_norm = quad_norm;
  return b;
}

nlohmann::json GplvmBase::fields_json() const {
  nlohmann::json j;
  j["mode"] = plain_ ? "plain" : "scaled";
  j["scales"] = scale_mode_ == ScaleMode::Joint ? "joint" : "profile";
  j["rows"] = Y_.rows();
  j["features"] = Y_.cols();
  j["latent_dim"] = X_.cols();
  j["log_alpha"] = log_alpha_;
  j["log_beta"] = log_beta_;
  j["log_gamma"] = log_gamma_;
  j["mean"] = vector_json(mean_);
  j["log_scales"] = vector_json(log_w_);
  j["active_columns"] = active_;
  j["latent"] = rows_json(X_);
  j["centred_data"] = rows_json(Y_);
  return j;
}

GplvmData GplvmData::from_json(const nlohmann::json& j) {
  const auto& mode = field(j, "mode");
  if (!mode.is_string() || (mode != "plain" && mode != "scaled"))
    fail("gp: field 'mode' must be \"plain\" or \"scaled\"");
  const auto& sc = field(j, "scales");
  if (!sc.is_string() || (sc != "joint" && sc != "profile"))
    fail("gp: field 'scales' must be \"joint\" or \"profile\"");
  auto count = [&](const char* name, int min) {
    const auto& v = field(j, name);
    if (!v.is_number_integer() || v.get<long long>() < min || v.get<long long>() > 10'000'000)
      fail("gp: field '{}' must be an integer ≥ {}", name, min);
    return static_cast<Eigen::Index>(v.get<long long>());
  };
  Eigen::Index N = count("rows", 1), D = count("features", 1), q = count("latent_dim", 1);
  double la = number(j, "log_alpha"), lb = number(j, "log_beta"), lg = number(j, "log_gamma");
  std::vector<int> active;
  if (j.contains("active_columns")) {
    const auto& a = j["active_columns"];
    if (!a.is_array()) fail("gp: field 'active_columns' must be an array of column numbers");
    for (const auto& e : a) {
      if (!e.is_number_integer() || e.get<long long>() < 0 || e.get<long long>() >= D)
        fail("gp: field 'active_columns' must hold column numbers below {}", D);
      active.push_back(static_cast<int>(e.get<long long>()));
    }
    if (active.empty()) fail("gp: field 'active_columns' is empty");
  }
  // Plausible magnitudes (docs/model-format.md): a log-parameter beyond ±50
  // is e^50 ≈ 5·10^21, no fit; data and latent points beyond 10^6 are no
  // motion (a model of 10^308 gave NaN poses).
  for (auto [name, v] : {std::pair{"log_alpha", la}, std::pair{"log_beta", lb}, std::pair{"log_gamma", lg}})
    check_range(Eigen::MatrixXd::Constant(1, 1, v), name, kMaxLogParameter);
  Eigen::VectorXd mean = vector(j, "mean", D), log_w = vector(j, "log_scales", D);
  check_range(mean, "mean", kMaxModelValue);
  check_range(log_w, "log_scales", kMaxLogParameter);
  Eigen::MatrixXd Y = matrix_from_json(j, "centred_data", N, D);
  check_range(Y, "centred_data", kMaxModelValue);
  Eigen::MatrixXd X = matrix_from_json(j, "latent", N, q);
  check_range(X, "latent", kMaxModelValue);
  return GplvmData{std::move(mean), std::move(Y), std::move(X), la, lb, lg, std::move(log_w), mode == "plain",
                   sc == "joint" ? ScaleMode::Joint : ScaleMode::Profile, std::move(active)};
}

}  // namespace posemap::gp
