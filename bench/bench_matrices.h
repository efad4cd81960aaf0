// The bench matrices of ../shared/bench (bench_gp, bench_project): read from
// their whitespace-separated text, and tiled to any number of rows the way the
// bench README builds its large matrices.
#pragma once

#include <Eigen/Core>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace posemap::bench {

// One row per line; empty when the file is absent or has no numbers.
inline Eigen::MatrixXd read_matrix_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::vector<double> row;
    double v;
    while (ls >> v) row.push_back(v);
    if (!row.empty()) rows.push_back(std::move(row));
  }
  Eigen::MatrixXd m;
  if (rows.empty()) return m;
  m.resize(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(rows[0].size()));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t j = 0; j < rows[0].size(); ++j)
      m(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = rows[i].at(j);
  return m;
}

// Rows of `base` repeated to N rows with Gaussian jitter of 1e-3 × the
// column's standard deviation, re-centred (the bench README's construction;
// seed 1).
inline Eigen::MatrixXd tiled(const Eigen::MatrixXd& base, Eigen::Index N) {
  Eigen::RowVectorXd sd = ((base.rowwise() - base.colwise().mean()).colwise().squaredNorm() /
                           static_cast<double>(base.rows())).cwiseSqrt();
  std::mt19937_64 rng(1);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd Y(N, base.cols());
  for (Eigen::Index i = 0; i < N; ++i)
    for (Eigen::Index k = 0; k < base.cols(); ++k) Y(i, k) = base(i % base.rows(), k) + 1e-3 * sd(k) * normal(rng);
  return Y.rowwise() - Y.colwise().mean();
}

}  // namespace posemap::bench
