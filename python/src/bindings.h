// Shared pieces of the `posemap` Python module (issue 28): numpy
// conversions, JSON to Python objects, and one bind_* per source file.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "motion/skeleton.h"

namespace py = pybind11;

namespace posemap::python {

void bind_clip(py::module_& m);
void bind_model(py::module_& m);
void bind_train(py::module_& m);
void bind_maps(py::module_& m);
void bind_synth(py::module_& m);

// A JSON document as Python dicts, lists and numbers (through the json
// module: the same conversion a reader of the CLI's --json output gets).
py::object json_to_python(const nlohmann::json& j);

// An array-like of `cols` columns (any numeric dtype; a 1-D array of
// `cols` values is one row) as an Eigen matrix; throws posemap::Error naming
// `what` on another shape.  cols < 0: any width.
Eigen::MatrixXd to_matrix(const py::handle& data, const std::string& what, long cols = -1);

// A column-major Eigen matrix as a read-only numpy view kept alive by
// `owner` (no copy).
py::array view_of(const Eigen::MatrixXd& m, const py::handle& owner);
// A copy as a new C-ordered array.
py::array_t<double> copy_of(const Eigen::MatrixXd& m);
py::array_t<double> copy_of(const Eigen::VectorXd& v);

// Sends the library's notes to Python's warnings module.
void warn(const std::string& message);

}  // namespace posemap::python
