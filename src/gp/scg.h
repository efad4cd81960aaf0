// Scaled conjugate gradients (Møller 1993) with netlab's semantics
// (scg.m): σ₀ = 1e-4 for the curvature probe, the scale β kept in
// [1e-15, 1e100], a restart to steepest descent every n successes, and
// convergence on a small successful step with a small change of f.
#pragma once

#include "gp/optimizer.h"

namespace posemap::gp {

OptimizerResult scg(const ObjectiveFn& f, Eigen::VectorXd x0, const OptimizerOptions& options = {});

}  // namespace posemap::gp
