// The dense model's "gp" object (docs/model-format.md) and the JSON helpers
// the sparse model shares.
#include "gp/sgplvm.h"

#include "base/error.h"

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

}  // namespace

Eigen::MatrixXd matrix_from_json(const nlohmann::json& j, const char* name, Eigen::Index rows,
                                 Eigen::Index cols) {
  const auto& v = field(j, name);
  if (!v.is_array() || static_cast<Eigen::Index>(v.size()) != rows)
    fail("gp: field '{}' must be an array of {} rows", name, rows);
  Eigen::MatrixXd out(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i) {
    const auto& row = v[static_cast<std::size_t>(i)];
    if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != cols)
      fail("gp: field '{}' row {} must have {} numbers", name, i, cols);
    for (Eigen::Index c = 0; c < cols; ++c) {
      const auto& e = row[static_cast<std::size_t>(c)];
      if (!e.is_number()) fail("gp: field '{}' row {} entry {} is not a number", name, i, c);
      out(i, c) = e.get<double>();
    }
  }
  return out;
}

nlohmann::json rows_json(const Eigen::MatrixXd& m) {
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

nlohmann::json dense_fields_json(bool plain, ScaleMode scales, const Eigen::VectorXd& mean,
                                 const Eigen::MatrixXd& centred, const Eigen::MatrixXd& latent, double log_alpha,
                                 double log_beta, double log_gamma, const Eigen::VectorXd& log_scales,
                                 const std::vector<int>& active) {
  nlohmann::json j;
  j["mode"] = plain ? "plain" : "scaled";
  j["scales"] = scales == ScaleMode::Joint ? "joint" : "profile";
  j["rows"] = centred.rows();
  j["features"] = centred.cols();
  j["latent_dim"] = latent.cols();
  j["log_alpha"] = log_alpha;
  j["log_beta"] = log_beta;
  j["log_gamma"] = log_gamma;
  j["mean"] = vector_json(mean);
  j["log_scales"] = vector_json(log_scales);
  j["active_columns"] = active;
  j["latent"] = rows_json(latent);
  j["centred_data"] = rows_json(centred);
  return j;
}

nlohmann::json Sgplvm::to_json() const {
  nlohmann::json j =
      dense_fields_json(plain_, scale_mode_, mean_, Y_, X_, log_alpha_, log_beta_, log_gamma_, log_w_, active_);
  if (dynamics_) j["dynamics"] = dynamics_->to_json();
  return j;
}

Sgplvm Sgplvm::from_json(const nlohmann::json& j) {
  DenseFields d = dense_fields_from_json(j);
  Sgplvm m(std::move(d.mean), std::move(d.centred), std::move(d.latent), d.log_alpha, d.log_beta, d.log_gamma,
           std::move(d.log_scales), d.plain, d.scales, std::move(d.active));
  if (auto it = j.find("dynamics"); it != j.end()) m.dynamics_.emplace(GpdmDynamics::from_json(*it, m.X_));
  return m;
}

DenseFields dense_fields_from_json(const nlohmann::json& j) {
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
  return DenseFields{vector(j, "mean", D), matrix_from_json(j, "centred_data", N, D), matrix_from_json(j, "latent", N, q),
                     la, lb, lg, vector(j, "log_scales", D), mode == "plain",
                     sc == "joint" ? ScaleMode::Joint : ScaleMode::Profile, std::move(active)};
}

}  // namespace posemap::gp
