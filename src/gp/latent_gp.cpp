#include "gp/latent_gp.h"

#include <algorithm>

#include "base/error.h"
#include "base/npz.h"
#include "gp/sgplvm.h"
#include "gp/sparse_sgplvm.h"
#include "gp/train_estimate.h"

namespace posemap::gp {

Eigen::VectorXd LatentGp::height(const Eigen::MatrixXd& X) const {
  Eigen::VectorXd var;
  predict(X, nullptr, &var);
  return -0.5 * static_cast<double>(modelled_features()) * var.array().log() -
         0.5 * X.rowwise().squaredNorm().array();
}

namespace {

// Far above any model posemap trains (q is 2 or 3; a rig has a few hundred
// channels), far below what would exhaust memory before the arrays are read.
constexpr long long kMaxLatentDim = 1000;
constexpr long long kMaxFeatures = 1'000'000;

// A count field as written, or -1 when it is not an integer (the readers
// then refuse it, naming it).
long long claimed(const nlohmann::json& j, const char* name) {
  auto it = j.find(name);
  return it != j.end() && it->is_number_integer() ? it->get<long long>() : -1;
}

}  // namespace

std::shared_ptr<const LatentGp> gp_from_json(const nlohmann::json& j) {
  if (!j.is_object()) fail("gp: expected an object");
  std::string kind = "dense";
  const bool has_kind = j.contains("kind");
  if (has_kind) {
    const auto& k = j["kind"];
    if (!k.is_string()) fail("gp: field 'kind' must be \"dense\" or \"sparse\"");
    kind = k.get<std::string>();
  }
  if (kind != "dense" && kind != "sparse") fail("gp: field 'kind' must be \"dense\" or \"sparse\" (got \"{}\")", kind);
  // The kind agrees with the fields: sparse fields without
  // "kind": "sparse" once loaded silently as a dense model.
  const bool sparse_fields = j.contains("inducing") || j.contains("inducing_jitter");
  if (kind == "dense" && sparse_fields)
    fail("gp: field 'inducing' belongs to the sparse model, but {}; a sparse model says \"kind\": \"sparse\"",
         has_kind ? "'kind' is \"dense\"" : "the file has no 'kind' (so it reads as dense)");
  if (kind == "sparse" && j.contains("dynamics"))
    fail("gp: field 'dynamics' belongs to the dense model, but 'kind' is \"sparse\"");
  // The sizes claimed, checked before anything of that size is allocated:
  // a latent_dim of 10^7, or a dense N whose N × N matrices would not fit.
  const long long N = claimed(j, "rows"), D = claimed(j, "features"), q = claimed(j, "latent_dim");
  if (q > kMaxLatentDim) fail("gp: field 'latent_dim' is {}; at most {} is read", q, kMaxLatentDim);
  if (D > kMaxFeatures) fail("gp: field 'features' is {}; at most {} is read", D, kMaxFeatures);
  if (N > 0 && D > 0 && q > 0) {
    const auto it = j.find("inducing");
    const long long M = kind != "sparse" || it == j.end() ? 0
                        : it->is_array()                  ? static_cast<long long>(it->size())
                                                          : std::max(0LL, npz::Archive::reference_rows(*it));
    check_model_fits(kind == "sparse", N, D, q, M, available_memory_bytes());
  }
  if (kind == "dense") return std::make_shared<const Sgplvm>(Sgplvm::from_json(j));
  return std::make_shared<const SparseSgplvm>(SparseSgplvm::from_json(j));
}

}  // namespace posemap::gp
