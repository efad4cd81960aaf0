// Scaled conjugate gradients (Møller 1993) with netlab's semantics
// (scg.m): σ₀ = 1e-4 for the curvature probe, the scale β kept in
// [1e-15, 1e100], a restart to steepest descent every n successes, and
// convergence on a small successful step with a small change of f.
#pragma once

#include "gp/optimizer.h"

namespace posemap::gp {

struct ScgOptions {
  // The first scale β (Møller's λ₁).  Netlab starts at 1; Møller suggests
  // ≤ 1e-6.  With β at its floor SCG is conjugate gradients with exact line
  // searches on a quadratic (convergence in n steps).
  double initial_scale = 1.0;
};

OptimizerResult scg(const ObjectiveFn& f, Eigen::VectorXd x0, const OptimizerOptions& options = {},
                    const ScgOptions& scg_options = {});

}  // namespace posemap::gp
