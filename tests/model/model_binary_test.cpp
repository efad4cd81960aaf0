// The binary model file (docs/model-format.md, "Binary"): a NumPy archive of
// the large arrays beside the JSON document.  Saved and loaded, a model is
// the same to the last bit, in a file little larger than its arrays; a
// damaged archive is refused, naming the file.  A sparse model stores its
// prediction's caches: loaded, it predicts as before without a pass over the
// rows, and trains on (--resume) as the original does.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/npz.h"
#include "gp/sparse_sgplvm.h"
#include "model/pose_model.h"
#include "test_support.h"

namespace posemap::model {
namespace {

namespace fs = std::filesystem;

class ModelBinary : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("posemap_model_binary_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  static fs::path fixture(const char* name) { return posemap::testing::source_dir() / "tests" / "model" / "data" / name; }
  std::string load_error(const fs::path& p) {
    try {
      PoseModel::load(p);
    } catch (const Error& e) {
      return e.what();
    }
    return {};
  }
  fs::path dir_;
};

TEST_F(ModelBinary, DenseAndSparseModelsComeBackBitForBit) {
  for (const char* name : {"model_v1.json", "model_v2.json"}) {
    SCOPED_TRACE(name);
    const PoseModel m = PoseModel::load(fixture(name));
    const fs::path bin = dir_ / (std::string(name) + ".npz");
    m.save(bin);
    ASSERT_TRUE(PoseModel::is_binary_path(bin));
    const PoseModel back = PoseModel::load(bin);
    EXPECT_EQ(back.to_text(), m.to_text());  // every number to the last bit
    // Little beyond the arrays and the document without them: a few
    // hundred bytes of headers per entry.
    const npz::Archive archive(bin);
    const double document = static_cast<double>(archive.text(kBinaryDocument).size());
    double arrays = 8.0 * static_cast<double>(m.gp().rows()) * (m.gp().features() + m.latent_dim());
    if (m.gp().kind() == gp::ModelKind::Sparse) {
      // Z, and the prediction's caches (M × D and M × M).
      const double M = static_cast<double>(m.gp().to_json()["inducing"].size());
      arrays += 8.0 * M * (m.latent_dim() + m.gp().features() + M);
    }
    EXPECT_LE(static_cast<double>(fs::file_size(bin)), document + arrays + 4 * 512.0)
        << fs::file_size(bin) << " bytes for " << arrays << " bytes of arrays and a " << document << "-byte document";
  }
}

TEST_F(ModelBinary, ADamagedArchiveIsRefusedNamingTheFile) {
  const PoseModel m = PoseModel::load(fixture("model_v1.json"));
  const fs::path bin = dir_ / "m.npz";
  m.save(bin);
  const std::string bytes = read_file(bin);
  const fs::path cut = dir_ / "cut.npz";
  write_file_atomic(cut, bytes.substr(0, bytes.size() / 2));
  std::string e = load_error(cut);
  EXPECT_NE(e.find("cut.npz"), std::string::npos) << e;
  EXPECT_NE(e.find("cut short"), std::string::npos) << e;
  // An array of another shape than the document says.
  std::string wrong = bytes;
  const std::size_t at = wrong.find("'shape': (");
  ASSERT_NE(at, std::string::npos);
  wrong[at + 10] = wrong[at + 10] == '9' ? '8' : '9';
  const fs::path bad = dir_ / "bad.npz";
  write_file_atomic(bad, wrong);
  e = load_error(bad);
  EXPECT_NE(e.find("bad.npz"), std::string::npos) << e;
  EXPECT_NE(e.find("float64 column-major array"), std::string::npos) << e;
}

// A trained sparse model of a plain matrix (the caches are then far from
// their start).
PoseModel trained_sparse(int rows, int features, int inducing) {
  Eigen::MatrixXd Y(rows, features);
  for (int i = 0; i < rows; ++i)
    for (int k = 0; k < features; ++k)
      Y(i, k) = std::sin(0.05 * i * (k + 1) + k) * (1.0 + k) + 0.01 * std::cos(7.0 * i + k);
  gp::SgplvmOptions o;
  o.warn = [](const std::string&) {};
  gp::SparseOptions so;
  so.inducing = inducing;
  gp::SparseSgplvm gp = gp::SparseSgplvm::initialise(Y, o, so);
  gp::TrainOptions t;
  t.optimizer_options.max_iterations = 15;
  gp.train(t);
  motion::Segment seg;
  seg.name = "m";
  seg.rows = rows;
  return PoseModel::matrix_model({seg}, std::make_shared<const gp::SparseSgplvm>(std::move(gp)));
}

double relative_gap(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1e-300, b.cwiseAbs().maxCoeff());
}

TEST_F(ModelBinary, ASparseModelLoadedWithItsCachesPredictsAsBefore) {
  const PoseModel m = trained_sparse(300, 7, 20);
  const fs::path bin = dir_ / "sparse.npz", text = dir_ / "sparse.json";
  m.save(bin);
  m.save(text);
  // The binary form holds the caches; the JSON form does not (it recomputes).
  const npz::Archive archive(bin);
  const auto doc = nlohmann::json::parse(archive.text(kBinaryDocument));
  ASSERT_TRUE(doc["gp"].contains("predictive"));
  EXPECT_EQ(doc["gp"]["predictive"]["weights"]["shape"], nlohmann::json({20, 7}));
  EXPECT_EQ(doc["gp"]["predictive"]["variance_factor"]["shape"], nlohmann::json({20, 20}));
  EXPECT_FALSE(nlohmann::json::parse(read_file(text))["gp"].contains("predictive"));
  // At training points, between them and far outside.
  Eigen::MatrixXd X(12, m.latent_dim());
  X.topRows(6) = m.latent().topRows(6);
  for (int i = 6; i < 12; ++i)
    for (int c = 0; c < X.cols(); ++c) X(i, c) = (i - 8.5) * 0.7 + 0.3 * c;
  Eigen::MatrixXd F0;
  Eigen::VectorXd v0;
  m.predict(X, &F0, &v0);
  for (const fs::path& p : {bin, text}) {
    SCOPED_TRACE(p.filename().string());
    const PoseModel back = PoseModel::load(p);
    Eigen::MatrixXd F;
    Eigen::VectorXd v;
    back.predict(X, &F, &v);
    EXPECT_LE(relative_gap(F, F0), 1e-12);
    EXPECT_LE(relative_gap(v, v0), 1e-12);
    EXPECT_LE(relative_gap(back.height(X), m.height(X)), 1e-12);
    // The grid's basis (the maps) is the same too.
    const gp::GridBasis a = back.gp().grid_basis(), b = m.gp().grid_basis();
    EXPECT_LE(relative_gap(*a.weights, *b.weights), 1e-12);
    EXPECT_LE(relative_gap(*a.quad, *b.quad), 1e-12);
    EXPECT_LE(relative_gap(*a.quad_factor, *b.quad_factor), 1e-12);
  }
}

TEST_F(ModelBinary, ASparseModelLoadedWithItsCachesTrainsOnAsTheOriginal) {
  const PoseModel m = trained_sparse(200, 5, 15);
  const fs::path bin = dir_ / "resume.npz";
  m.save(bin);
  const PoseModel back = PoseModel::load(bin);
  gp::SparseSgplvm a = dynamic_cast<const gp::SparseSgplvm&>(m.gp());
  gp::SparseSgplvm b = dynamic_cast<const gp::SparseSgplvm&>(back.gp());
  EXPECT_EQ(a.objective(), b.objective());
  gp::TrainOptions t;
  t.optimizer_options.max_iterations = 5;
  const gp::TrainReport ra = a.train(t), rb = b.train(t);
  EXPECT_EQ(ra.iterations, rb.iterations);
  EXPECT_LT(rb.objective, rb.initial_objective);
  EXPECT_LE(std::abs(ra.objective - rb.objective), 1e-12 * std::abs(ra.objective));
  EXPECT_LE(relative_gap(a.parameters(), b.parameters()), 1e-12);
  // Trained on, the caches are its own again: saved and loaded, it predicts alike.
  const PoseModel trained = PoseModel::matrix_model(m.segments(), std::make_shared<const gp::SparseSgplvm>(b));
  trained.save(bin);
  Eigen::MatrixXd F0, F;
  trained.predict(trained.latent(), &F0, nullptr);
  PoseModel::load(bin).predict(trained.latent(), &F, nullptr);
  EXPECT_LE(relative_gap(F, F0), 1e-12);
}

TEST_F(ModelBinary, ACacheOfTheWrongShapeIsRefusedNamingTheField) {
  const PoseModel m = trained_sparse(60, 4, 8);
  nlohmann::json doc = nlohmann::json::parse(m.to_text());
  // Caches (which JSON files do not hold, but may) of 8 × 3 where 8 × 4 is due.
  doc["gp"]["predictive"] = {{"weights", nlohmann::json::array()}, {"variance_factor", nlohmann::json::array()}};
  for (int r = 0; r < 8; ++r) {
    doc["gp"]["predictive"]["weights"].push_back({0.0, 0.0, 0.0});
    doc["gp"]["predictive"]["variance_factor"].push_back(std::vector<double>(8, 0.0));
  }
  const fs::path bad = dir_ / "badcache.json";
  write_file_atomic(bad, doc.dump());
  std::string e = load_error(bad);
  EXPECT_NE(e.find("badcache.json"), std::string::npos) << e;
  EXPECT_NE(e.find("predictive"), std::string::npos) << e;
  EXPECT_NE(e.find("4 numbers"), std::string::npos) << e;
  // One missing.
  doc["gp"]["predictive"].erase("weights");
  write_file_atomic(bad, doc.dump());
  e = load_error(bad);
  EXPECT_NE(e.find("predictive.weights"), std::string::npos) << e;
}

}  // namespace
}  // namespace posemap::model
