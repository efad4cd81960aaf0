// The binary model file (docs/model-format.md, "Binary"): a NumPy archive of
// the large arrays beside the JSON document.  Saved and loaded, a model is
// the same to the last bit, in a file little larger than its arrays; a
// damaged archive is refused, naming the file.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/npz.h"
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
    if (m.gp().kind() == gp::ModelKind::Sparse) arrays += 8.0 * static_cast<double>(m.gp().to_json()["inducing"].size()) * m.latent_dim();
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

}  // namespace
}  // namespace posemap::model
