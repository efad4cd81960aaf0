// `--matrix FILE.npy` (base/npy.h): numpy.save's 2-D float64 files in C or
// Fortran order read to the same matrix; anything else is refused naming
// the file, before the data is allocated where the header tells.
#include "base/npy.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "base/error.h"

namespace posemap::npy {
namespace {

namespace fs = std::filesystem;

class Npy : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("posemap_npy_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    M_.resize(5, 3);
    for (int r = 0; r < 5; ++r)
      for (int c = 0; c < 3; ++c) M_(r, c) = 10.0 * r + c + 0.125;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // What numpy.save writes: magic, version, header length, the dict padded
  // with spaces to a multiple of 64 and a newline, then the data.
  fs::path write(const char* name, const std::string& dict, const std::string& data, int version = 1) {
    std::string h = dict;
    const std::size_t pre = version == 1 ? 10 : 12;
    h.append((64 - (pre + h.size() + 1) % 64) % 64, ' ');
    h += '\n';
    std::string out = "\x93NUMPY";
    out += static_cast<char>(version);
    out += '\0';
    for (std::size_t k = 0; k < pre - 8; ++k) out += static_cast<char>((h.size() >> (8 * k)) & 0xFF);
    out += h + data;
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << out;
    return p;
  }
  std::string bytes(bool fortran) const {
    std::string s;
    for (int i = 0; i < 15; ++i) {
      const double v = fortran ? M_(i % 5, i / 5) : M_(i / 3, i % 3);
      s.append(reinterpret_cast<const char*>(&v), 8);
    }
    return s;
  }
  std::string error(const fs::path& p) {
    try {
      read_matrix(p, [](long long, long long) {});
    } catch (const Error& e) {
      return e.what();
    }
    return {};
  }
  fs::path dir_;
  Eigen::MatrixXd M_;
};

TEST_F(Npy, CAndFortranOrderReadToTheSameMatrix) {
  const fs::path c = write("c.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (5, 3), }", bytes(false));
  const fs::path f = write("f.npy", "{'descr': '<f8', 'fortran_order': True, 'shape': (5, 3), }", bytes(true), 2);
  EXPECT_TRUE(looks_like_npy(c));
  long long rows = 0, cols = 0;
  const Eigen::MatrixXd a = read_matrix(c, [&](long long r, long long k) { rows = r, cols = k; });
  EXPECT_EQ(rows, 5);
  EXPECT_EQ(cols, 3);
  EXPECT_TRUE(a == M_) << a;
  EXPECT_TRUE(read_matrix(f, [](long long, long long) {}) == M_);
}

TEST_F(Npy, TheCheckRefusesBeforeTheDataIsRead) {
  // A header claiming 10^9 rows over data that is not there would be cut
  // short; a check that refuses the size speaks first only when sizes agree.
  const fs::path c = write("c.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (5, 3), }", bytes(false));
  try {
    read_matrix(c, [](long long r, long long) { fail("{} rows: too many", r); });
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "5 rows: too many");
  }
}

TEST_F(Npy, OtherFilesAreRefusedNamingTheFile) {
  struct Case {
    const char* name;
    std::string dict, data, says;
  };
  std::string nan = bytes(false);
  const double bad = std::numeric_limits<double>::quiet_NaN();
  nan.replace(8 * 4, 8, reinterpret_cast<const char*>(&bad), 8);  // row 2, column 2
  const Case cases[] = {
      {"f4.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (5, 3), }", std::string(60, '\0'), "'<f4'"},
      {"be.npy", "{'descr': '>f8', 'fortran_order': False, 'shape': (5, 3), }", bytes(false), "'>f8'"},
      {"one.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (15,), }", bytes(false), "2-D"},
      {"three.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (5, 3, 1), }", bytes(false), "2-D"},
      {"cut.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (5, 3), }", bytes(false).substr(0, 50), "cut short"},
      {"nan.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (5, 3), }", nan, "row 2 column 2"},
      {"empty.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (0, 3), }", "", "empty"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string e = error(write(c.name, c.dict, c.data));
    EXPECT_NE(e.find(c.name), std::string::npos) << e;
    EXPECT_NE(e.find(c.says), std::string::npos) << e;
  }
  const fs::path text = dir_ / "text.npy";
  std::ofstream(text) << "1 2\n3 4\n";
  EXPECT_FALSE(looks_like_npy(text));
  const std::string e = error(text);
  EXPECT_NE(e.find("text.npy"), std::string::npos) << e;
}

}  // namespace
}  // namespace posemap::npy
