// The `_posemap` extension: the exception type and the shared conversions;
// the bindings themselves are in clip.cpp, model.cpp, train.cpp, maps.cpp
// and synth.cpp.
#include <fmt/format.h>

#include "base/error.h"
#include "bindings.h"

namespace posemap::python {

py::object json_to_python(const nlohmann::json& j) {
  // Kept for the life of the process: a static py::object would be
  // released after the interpreter is gone.
  static py::handle loads = py::object(py::module_::import("json").attr("loads")).release();
  return loads(j.dump());
}

Eigen::MatrixXd to_matrix(const py::handle& data, const std::string& what, long cols) {
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(data);
  } catch (const py::error_already_set&) {
  }
  if (!a) fail("{}: expected an array of numbers", what);
  if (a.ndim() == 1 && cols > 0 && a.shape(0) == cols) a = a.reshape({1L, cols});
  if (a.ndim() != 2) fail("{}: expected a 2-D array (rows x {}), got {} dimension(s)", what, cols > 0 ? std::to_string(cols) : "columns", a.ndim());
  if (cols >= 0 && a.shape(1) != cols) fail("{}: expected {} column(s), got {}", what, cols, a.shape(1));
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  return Eigen::Map<const RowMajor>(a.data(), a.shape(0), a.shape(1));
}

py::array view_of(const Eigen::MatrixXd& m, const py::handle& owner) {
  const auto s = static_cast<py::ssize_t>(sizeof(double));
  py::array a(py::dtype::of<double>(), {m.rows(), m.cols()}, {s, s * m.rows()}, m.data(), owner);
  // The model is immutable: a write through the view would change it behind its caches.
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

py::array_t<double> copy_of(const Eigen::MatrixXd& m) {
  py::array_t<double> a({m.rows(), m.cols()});
  auto r = a.mutable_unchecked<2>();
  for (Eigen::Index j = 0; j < m.cols(); ++j)
    for (Eigen::Index i = 0; i < m.rows(); ++i) r(i, j) = m(i, j);
  return a;
}

py::array_t<double> copy_of(const Eigen::VectorXd& v) {
  py::array_t<double> a(v.size());
  std::copy(v.data(), v.data() + v.size(), a.mutable_data());
  return a;
}

void warn(const std::string& message) {
  py::module_::import("warnings").attr("warn")(message, py::module_::import("builtins").attr("UserWarning"), 2);
}

}  // namespace posemap::python

PYBIND11_MODULE(_posemap, m) {
  using namespace posemap::python;
  m.doc() =
      "posemap: motion-capture clips in a Scaled GPLVM latent space (pose maps, pose queries, motion synthesis).\n\n"
      "The compiled core of the `posemap` package; import `posemap`, not this module.";
  m.attr("__version__") = POSEMAP_VERSION;
  // One exception type for the library's errors (bad files, options,
  // shapes), with the CLI's message: a RuntimeError (the library's type
  // derives from std::runtime_error) and a ValueError (most are bad input).
  py::tuple bases = py::make_tuple(py::handle(PyExc_RuntimeError), py::handle(PyExc_ValueError));
  static py::handle error(PyErr_NewExceptionWithDoc(
      "posemap.Error", "An error from posemap: the message names the file, line or field at fault.", bases.ptr(),
      nullptr));
  m.attr("Error") = error;
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const posemap::Error& e) {
      PyErr_SetString(error.ptr(), e.what());
    }
  });
  bind_clip(m);
  bind_model(m);
  bind_train(m);
  bind_maps(m);
  bind_synth(m);
}
