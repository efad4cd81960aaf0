// Limited-memory BFGS (Nocedal & Wright, Alg. 7.4/7.5) with a line search
// satisfying the strong Wolfe conditions (Alg. 3.5/3.6, cubic interpolation).
#pragma once

#include "gp/optimizer.h"

namespace posemap::gp {

struct LbfgsOptions {
  int memory = 10;
  double c1 = 1e-4;  // sufficient decrease
  double c2 = 0.9;   // curvature
};

OptimizerResult lbfgs(const ObjectiveFn& f, Eigen::VectorXd x0, const OptimizerOptions& options = {},
                      const LbfgsOptions& lbfgs_options = {});

}  // namespace posemap::gp
