// posemap.Model: a trained pose model (model/pose_model.h), loaded from or
// saved to the CLI's model files, with GPy-shaped predictions.
#include <fmt/format.h>

#include <memory>
#include <string>

#include "base/error.h"
#include "bindings.h"
#include "model/pose_model.h"
#include "model/projection.h"
#include "motion/dataset.h"

namespace posemap::python {
namespace {

using model::PoseModel;

// GPy's predict: mean (M x D) and variance (M x 1).
py::tuple predict(const PoseModel& m, const py::handle& X) {
  const Eigen::MatrixXd x = to_matrix(X, "X", m.latent_dim());
  Eigen::MatrixXd f;
  Eigen::VectorXd var;
  {
    py::gil_scoped_release release;
    m.predict(x, &f, &var);
  }
  return py::make_tuple(copy_of(f), copy_of(Eigen::MatrixXd(var)));
}

// The CLI's `project`: a clip is retargeted to the model's skeleton (a
// T-pose first frame dropped, as there); frames (motion model: BVH channel
// rows on the model's skeleton, every row kept; matrix model: feature rows)
// are projected as they are.  Consecutive rows warm-start each other.
py::tuple infer_new(const PoseModel& m, const py::handle& data, int starts, int threads, bool joint_guard) {
  Eigen::MatrixXd Y;
  if (py::isinstance<motion::Clip>(data)) {
    m.require_motion("infer_new of a clip");
    motion::DatasetOptions options;
    options.reference = m.skeleton();
    options.reference_name = "the model's";
    motion::Dataset d = motion::build_dataset({data.cast<const motion::Clip&>()}, options);
    for (const std::string& n : d.notes) warn(n);
    Y = m.encoding().encode(d);
  } else if (m.has_motion()) {
    motion::Clip c;
    c.name = "frames";
    c.skeleton = m.skeleton();
    c.frame_time = m.frame_time();
    c.frames = to_matrix(data, "frames", m.skeleton().channel_count);
    motion::DatasetOptions options;
    options.drop_tpose = false;
    Y = m.encoding().encode(motion::build_dataset({c}, options));
  } else {
    Y = to_matrix(data, "rows", m.gp().features());
  }
  Eigen::MatrixXd X;
  Eigen::VectorXd var;
  {
    py::gil_scoped_release release;
    gp::ProjectOptions po;
    po.sequential = true;
    po.threads = threads;
    po.starts = starts;
    X = model::project_poses(m, Y, po, joint_guard).latent;
    m.predict(X, nullptr, &var);
  }
  return py::make_tuple(copy_of(X), copy_of(Eigen::MatrixXd(var)));
}

// The poses at latent points: a Clip (motion model) or feature rows (matrix model).
py::object reconstruct(const PoseModel& m, const py::handle& X, const std::string& name) {
  const Eigen::MatrixXd x = to_matrix(X, "X", m.latent_dim());
  if (!m.has_motion()) {
    Eigen::MatrixXd f;
    {
      py::gil_scoped_release release;
      m.predict(x, &f, nullptr);
    }
    return copy_of(f);
  }
  auto clip = std::make_shared<motion::Clip>();
  clip->name = name;
  clip->skeleton = m.skeleton();
  clip->frame_time = m.frame_time();
  {
    py::gil_scoped_release release;
    clip->frames = m.pose_channels(x);
  }
  return py::cast(clip);
}

py::list segments(const PoseModel& m) {
  py::list out;
  for (const motion::Segment& s : m.segments()) {
    py::dict d;
    d["name"] = s.name;
    d["first_row"] = s.first_row;
    d["rows"] = s.rows;
    d["source_first_frame"] = s.source_first_frame;
    d["step"] = s.step;
    out.append(d);
  }
  return out;
}

}  // namespace

void bind_model(py::module_& m) {
  py::class_<PoseModel, std::shared_ptr<PoseModel>>(
      m, "Model",
      "A trained Scaled GPLVM pose model (posemap.train, Model.load): latent points, GP parameters, the "
      "skeleton and encoding of its clips.  Immutable.")
      .def_static("load", [](const std::string& path) {
        py::gil_scoped_release release;
        return std::make_shared<PoseModel>(PoseModel::load(path));
      }, py::arg("path"), "Read a model file (as written by `posemap train` or Model.save).")
      .def("save", [](const PoseModel& self, const std::string& path) {
        py::gil_scoped_release release;
        self.save(path);
      }, py::arg("path"), "Write the model file (atomically), the same format as `posemap train -o`.")
      .def_static("from_text", [](const std::string& text, const std::string& name) {
        return std::make_shared<PoseModel>(PoseModel::from_text(text, name));
      }, py::arg("text"), py::arg("name") = "<string>", "A model from the text of a model file.")
      .def("to_text", &PoseModel::to_text, "The model file's text.")
      .def_property_readonly("latent", [](py::object self) {
        return view_of(self.cast<const PoseModel&>().latent(), self);
      }, "The training latent points X (N x Q, float64): a read-only view of the model's own array.")
      .def_property_readonly("latent_dim", &PoseModel::latent_dim)
      .def_property_readonly("rows", [](const PoseModel& s) { return s.gp().rows(); }, "Training rows N.")
      .def_property_readonly("features", [](const PoseModel& s) { return s.gp().features(); }, "Features D.")
      .def_property_readonly("kind", [](const PoseModel& s) { return std::string(gp::model_kind_name(s.gp().kind())); }, "'dense' or 'sparse'.")
      .def_property_readonly("plain", [](const PoseModel& s) { return s.gp().plain(); })
      .def_property_readonly("alpha", [](const PoseModel& s) { return s.gp().alpha(); })
      .def_property_readonly("beta", [](const PoseModel& s) { return s.gp().beta(); })
      .def_property_readonly("gamma", [](const PoseModel& s) { return s.gp().gamma(); })
      .def_property_readonly("scales", [](const PoseModel& s) { return copy_of(s.gp().scales()); },
                             "The feature scales w (D).")
      .def_property_readonly("dynamics", [](const PoseModel& s) {
        return s.gp().dynamics() ? s.gp().dynamics()->name() : std::string("none");
      }, "GPDM dynamics the model was trained with ('none', '1', '2', ...).")
      .def_property_readonly("has_motion", &PoseModel::has_motion,
                             "False for a model of a plain matrix (no skeleton).")
      .def_property_readonly("skeleton", [](const PoseModel& s) -> const motion::Skeleton& {
        s.require_motion("Model.skeleton");
        return s.skeleton();
      }, py::return_value_policy::reference_internal)
      .def_property_readonly("frame_time", &PoseModel::frame_time)
      .def_property_readonly("segments", &segments, "The training clips: name, first_row, rows, ...")
      .def_property_readonly("training", [](const PoseModel& s) { return json_to_python(s.training_info()); },
                             "The training record stored in the file (optimizer, objective, time, ...).")
      .def("predict", &predict, py::arg("X"),
           "GPy's predict: (mean, variance) at the latent points X (M x Q): the mean features f(x) (M x D, "
           "the encoded features the GP models) and sigma^2(x) (M x 1).")
      .def("height", [](const PoseModel& s, const py::handle& X) {
        const Eigen::MatrixXd x = to_matrix(X, "X", s.latent_dim());
        Eigen::VectorXd h;
        {
          py::gil_scoped_release release;
          h = s.height(x);
        }
        return copy_of(h);
      }, py::arg("X"), "h(x) = -D/2 ln sigma^2(x) - |x|^2/2 at each row of X (M).")
      .def("infer_new", &infer_new, py::arg("data"), py::arg("starts") = 3, py::arg("threads") = 0,
           py::arg("joint_guard") = true,
           "GPy's infer_newX: latent points (M x Q) and their variance (M x 1) of a Clip (as `posemap "
           "project`: retargeted, a T-pose first frame dropped) or of rows (frames x channels on the model's "
           "skeleton, or feature rows of a matrix model).")
      .def("reconstruct", &reconstruct, py::arg("X"), py::arg("name") = "reconstruction",
           "The poses f(x) at the latent points X: a Clip with one frame per row (a matrix model: its rows).")
      .def("__repr__", [](const PoseModel& s) {
        return fmt::format("<posemap.Model: {} GP, {} rows x {} features, latent dimension {}, {} clip(s)>",
                           gp::model_kind_name(s.gp().kind()), s.gp().rows(), s.gp().features(), s.latent_dim(), s.segments().size());
      });
}

}  // namespace posemap::python
