#include "gp/latent_gp.h"

#include "base/error.h"
#include "gp/sgplvm.h"
#include "gp/sparse_sgplvm.h"

namespace posemap::gp {

Eigen::VectorXd LatentGp::height(const Eigen::MatrixXd& X) const {
  Eigen::VectorXd var;
  predict(X, nullptr, &var);
  return -0.5 * static_cast<double>(modelled_features()) * var.array().log() -
         0.5 * X.rowwise().squaredNorm().array();
}

std::shared_ptr<const LatentGp> gp_from_json(const nlohmann::json& j) {
  if (!j.is_object()) fail("gp: expected an object");
  std::string kind = "dense";
  if (auto it = j.find("kind"); it != j.end()) {
    if (!it->is_string()) fail("gp: field 'kind' must be \"dense\" or \"sparse\"");
    kind = it->get<std::string>();
  }
  if (kind == "dense") return std::make_shared<const Sgplvm>(Sgplvm::from_json(j));
  if (kind == "sparse") return std::make_shared<const SparseSgplvm>(SparseSgplvm::from_json(j));
  fail("gp: field 'kind' must be \"dense\" or \"sparse\" (got \"{}\")", kind);
}

}  // namespace posemap::gp
