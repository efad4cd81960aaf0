// Data helpers for the GP tests.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "test_support.h"

namespace posemap::testing {

// A whitespace-separated matrix file (the shared bench matrices); empty if absent.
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
  if (rows.empty()) return {};
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(rows[0].size()));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t j = 0; j < rows[0].size(); ++j)
      m(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = rows[i].at(j);
  return m;
}

// Small synthetic data: points on a noisy curve mapped into D dimensions with
// columns of very different scales (deterministic).
inline Eigen::MatrixXd synthetic_data(int n, int d) {
  Eigen::MatrixXd Y(n, d);
  for (int i = 0; i < n; ++i) {
    double t = 6.0 * i / n;
    for (int k = 0; k < d; ++k) {
      double scale = std::pow(10.0, (k % 4) - 1);
      Y(i, k) = scale * (std::sin((k + 1) * 0.7 * t + k) + 0.3 * std::cos(3.1 * t * (k % 3 + 1)) +
                         0.01 * std::sin(97.0 * i + 13.0 * k));
    }
  }
  return Y;
}

}  // namespace posemap::testing
