// Trains a Scaled GPLVM on a numeric matrix (one row per line, numbers
// separated by spaces) with libposemap, and reports the objective and how well
// the model reconstructs its own rows.  Usage: train_matrix DATA.txt [ITERATIONS]
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <posemap/base/error.h>
#include <posemap/gp/sgplvm.h>

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: train_matrix DATA.txt [ITERATIONS]\n";
    return 2;
  }
  std::ifstream in(argv[1]);
  if (!in) {
    std::cerr << "train_matrix: cannot open " << argv[1] << "\n";
    return 1;
  }
  std::vector<std::vector<double>> rows;
  for (std::string line; std::getline(in, line);) {
    std::istringstream fields(line);
    std::vector<double> row;
    for (double v; fields >> v;) row.push_back(v);
    if (row.empty()) continue;
    if (!rows.empty() && row.size() != rows.front().size()) {
      std::cerr << "train_matrix: " << argv[1] << ":" << rows.size() + 1 << ": row of " << row.size()
                << " values, the first has " << rows.front().size() << "\n";
      return 1;
    }
    rows.push_back(std::move(row));
  }
  if (rows.size() < 3) {
    std::cerr << "train_matrix: " << argv[1] << " needs at least 3 rows\n";
    return 1;
  }
  Eigen::MatrixXd Y(rows.size(), rows.front().size());
  for (Eigen::Index i = 0; i < Y.rows(); ++i)
    for (Eigen::Index j = 0; j < Y.cols(); ++j) Y(i, j) = rows[i][j];

  try {
    posemap::gp::Sgplvm model = posemap::gp::Sgplvm::initialise(Y);
    posemap::gp::TrainOptions options;
    options.optimizer_options.max_iterations = argc > 2 ? std::stoi(argv[2]) : 200;
    posemap::gp::TrainReport report = model.train(options);
    Eigen::MatrixXd f;
    Eigen::VectorXd var;
    model.predict(model.latent(), &f, &var);
    double rms = std::sqrt((f - Y).squaredNorm() / static_cast<double>(Y.size()));
    std::cout << "rows " << Y.rows() << " columns " << Y.cols() << "\n"
              << "objective " << report.initial_objective << " -> " << report.objective << " in "
              << report.iterations << " iterations\n"
              << "reconstruction rms " << rms << " (data rms " << std::sqrt(Y.squaredNorm() / Y.size()) << ")\n";
  } catch (const posemap::Error& e) {
    std::cerr << "train_matrix: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
