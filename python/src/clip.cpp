// posemap.Clip and posemap.Skeleton (motion/skeleton.h), read_bvh,
// write_bvh and the built-in samples.  Clip.frames is a writable numpy view
// of the clip's own frame matrix (row-major, frames x channels).
#include <fmt/format.h>

#include <memory>
#include <string>

#include "base/error.h"
#include "bindings.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "motion/samples.h"

namespace posemap::python {
namespace {

using motion::Clip;
using motion::Skeleton;

std::vector<std::vector<std::string>> channel_names(const Skeleton& s) {
  std::vector<std::vector<std::string>> out;
  for (const auto& j : s.joints) {
    std::vector<std::string> c;
    for (motion::Channel ch : j.channels) c.emplace_back(motion::channel_name(ch));
    out.push_back(std::move(c));
  }
  return out;
}

// "ZXY" for Zrotation Xrotation Yrotation; "" for a joint without rotations.
std::vector<std::string> rotation_orders(const Skeleton& s) {
  std::vector<std::string> out;
  for (const auto& j : s.joints) {
    std::string o;
    for (motion::Channel ch : j.channels)
      if (motion::is_rotation(ch)) o += "XYZ"[motion::channel_axis(ch)];
    out.push_back(o);
  }
  return out;
}

py::array frames_view(py::object self) {
  Clip& c = self.cast<Clip&>();
  const auto s = static_cast<py::ssize_t>(sizeof(double));
  return py::array(py::dtype::of<double>(), {c.frames.rows(), c.frames.cols()}, {s * c.frames.cols(), s},
                   c.frames.data(), self);
}

// In place, so that views handed out before stay valid; another frame
// count is a new clip (with_frames).
void set_frames(Clip& c, const py::handle& value) {
  Eigen::MatrixXd f = to_matrix(value, "Clip.frames", c.skeleton.channel_count);
  if (f.rows() != c.frames.rows())
    fail("Clip.frames: {} frames given for a clip of {} (use clip.with_frames(array) for another frame count)",
         f.rows(), c.frames.rows());
  c.frames = f;
}

std::shared_ptr<Clip> with_frames(const Clip& c, const py::handle& value) {
  auto out = std::make_shared<Clip>();
  out->name = c.name;
  out->skeleton = c.skeleton;
  out->frame_time = c.frame_time;
  out->frames = to_matrix(value, "frames", c.skeleton.channel_count);
  return out;
}

py::array_t<double> positions(const Clip& c) {
  std::vector<std::vector<Eigen::Vector3d>> p;
  {
    py::gil_scoped_release release;
    p = motion::world_positions(c);
  }
  const auto joints = static_cast<py::ssize_t>(c.skeleton.joints.size());
  py::array_t<double> out({static_cast<py::ssize_t>(p.size()), joints, py::ssize_t{3}});
  double* d = out.mutable_data();
  for (const auto& frame : p)
    for (const auto& x : frame) {
      d[0] = x.x(), d[1] = x.y(), d[2] = x.z();
      d += 3;
    }
  return out;
}

void bind_skeleton(py::module_& m) {
  py::class_<Skeleton>(m, "Skeleton",
                       "A BVH skeleton: joints in depth-first order (parents first), End Sites included as "
                       "'<parent>_end' joints without channels.")
      .def_property_readonly("names", [](const Skeleton& s) {
        std::vector<std::string> n;
        for (const auto& j : s.joints) n.push_back(j.name);
        return n;
      }, "Joint names (list of str).")
      .def_property_readonly("parents", [](const Skeleton& s) {
        py::array_t<int> a(static_cast<py::ssize_t>(s.joints.size()));
        for (std::size_t i = 0; i < s.joints.size(); ++i) a.mutable_data()[i] = s.joints[i].parent;
        return a;
      }, "Parent index of each joint (int array; -1 for the root).")
      .def_property_readonly("offsets", [](const Skeleton& s) {
        py::array_t<double> a({static_cast<py::ssize_t>(s.joints.size()), py::ssize_t{3}});
        for (std::size_t i = 0; i < s.joints.size(); ++i)
          for (int k = 0; k < 3; ++k) a.mutable_data()[3 * i + static_cast<std::size_t>(k)] = s.joints[i].offset[k];
        return a;
      }, "OFFSET of each joint (joints x 3), in file units.")
      .def_property_readonly("channels", &channel_names,
                             "Channel names of each joint in file order ('Xposition', ..., 'Zrotation').")
      .def_property_readonly("rotation_orders", &rotation_orders,
                             "Rotation order of each joint as listed ('ZXY': R = Rz Ry Rx); '' without rotations.")
      .def_property_readonly("end_sites", [](const Skeleton& s) {
        std::vector<bool> e;
        for (const auto& j : s.joints) e.push_back(j.end_site);
        return e;
      }, "Whether each joint is an End Site.")
      .def_property_readonly("first_channels", [](const Skeleton& s) {
        std::vector<int> f;
        for (const auto& j : s.joints) f.push_back(j.first_channel);
        return f;
      }, "Column of each joint's first channel in a frame row.")
      .def_readonly("channel_count", &Skeleton::channel_count, "Channels per frame.")
      .def("find", &Skeleton::find, py::arg("name"), "Index of the joint named `name`, or -1.")
      .def("__len__", [](const Skeleton& s) { return s.joints.size(); })
      .def("__repr__", [](const Skeleton& s) {
        return fmt::format("<posemap.Skeleton: {} joints, {} channels>", s.joints.size(), s.channel_count);
      });
}

}  // namespace

void bind_clip(py::module_& m) {
  bind_skeleton(m);
  py::class_<Clip, std::shared_ptr<Clip>>(m, "Clip",
                                         "A motion clip: a skeleton and a frame matrix whose columns are the BVH "
                                         "channels in file order (positions in file units, rotations in degrees).")
      .def_readwrite("name", &Clip::name, "Name (usually the file stem).")
      .def_readonly("source_path", &Clip::source_path, "The file it was read from ('' if none).")
      .def_property_readonly("skeleton", [](const Clip& c) -> const Skeleton& { return c.skeleton; },
                             py::return_value_policy::reference_internal, "The clip's Skeleton.")
      .def_readwrite("frame_time", &Clip::frame_time, "Seconds per frame.")
      .def_property("frames", &frames_view, &set_frames,
                    "The frames (frames x channels, float64): a writable view of the clip's own data; assigning "
                    "an array of the same shape copies it in.")
      .def_property_readonly("frame_count", &Clip::frame_count)
      .def("positions", &positions,
           "World joint positions by forward kinematics: frames x joints x 3 (End Sites included, file units).")
      .def("with_frames", &with_frames, py::arg("frames"),
           "A new clip on this skeleton and frame time with these frames (any number x channels).")
      .def("__len__", &Clip::frame_count)
      .def("__repr__", [](const Clip& c) {
        return fmt::format("<posemap.Clip '{}': {} frames x {} channels, {} joints, {:.4g} s/frame>", c.name,
                           c.frames.rows(), c.frames.cols(), c.skeleton.joints.size(), c.frame_time);
      });

  m.def("read_bvh", [](const std::string& path) {
    py::gil_scoped_release release;
    return std::make_shared<Clip>(motion::read_bvh(path));
  }, py::arg("path"), "Read a BVH file; raises posemap.Error naming the file and line on malformed input.");
  m.def("parse_bvh", [](const std::string& text, const std::string& name) {
    return std::make_shared<Clip>(motion::parse_bvh(text, name));
  }, py::arg("text"), py::arg("name") = "<string>", "Parse BVH text; `name` is what error messages call it.");
  m.def("write_bvh", [](const Clip& clip, const std::string& path) {
    py::gil_scoped_release release;
    motion::write_bvh(path, clip);
  }, py::arg("clip"), py::arg("path"), "Write a clip as BVH (atomically), values as the shortest exact text.");
  m.def("format_bvh", &motion::format_bvh, py::arg("clip"), "The clip as BVH text.");
  m.def("sample_clips", [] {
    std::vector<std::shared_ptr<Clip>> out;
    for (Clip& c : motion::sample_clips()) out.push_back(std::make_shared<Clip>(std::move(c)));
    return out;
  }, "The built-in procedural samples (walk, jump_down, climb_ladder), as `posemap samples` writes them.");
}

}  // namespace posemap::python
