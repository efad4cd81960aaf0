// Binary glTF 2.0 of a clip (gltf_export.h).
#include "app/gltf_export.h"

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <cctype>
#include <cstdint>
#include <cstring>
#include <vector>

#include "base/error.h"
#include "motion/fk.h"

namespace posemap::app {

namespace {

using nlohmann::json;

constexpr int kFloat = 5126, kUnsignedShort = 5123, kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

// The binary chunk and the views and accessors into it.
struct GlbBuilder {
  std::vector<std::uint8_t> bin;
  json views = json::array(), accessors = json::array();

  template <typename T>
  int view(const std::vector<T>& data, int target = 0) {
    while (bin.size() % 4) bin.push_back(0);
    const std::size_t at = bin.size(), bytes = data.size() * sizeof(T);
    bin.resize(at + bytes);
    if (bytes) std::memcpy(bin.data() + at, data.data(), bytes);
    json v = {{"buffer", 0}, {"byteOffset", at}, {"byteLength", bytes}};
    if (target) v["target"] = target;
    views.push_back(v);
    return static_cast<int>(views.size()) - 1;
  }
  int accessor(int view_index, int component, std::size_t count, const char* type, json extra = json::object()) {
    json a = {{"bufferView", view_index}, {"componentType", component}, {"count", count}, {"type", type}};
    a.update(extra);
    accessors.push_back(a);
    return static_cast<int>(accessors.size()) - 1;
  }
  int floats(const std::vector<float>& data, std::size_t count, const char* type, json extra = json::object()) {
    return accessor(view(data), kFloat, count, type, std::move(extra));
  }
};

// Per frame and joint, the local rotation and translation that reproduce
// posemap's FK (world made local to the parent).
struct LocalTrack {
  std::vector<std::vector<Eigen::Quaterniond>> rotation;  // [joint][frame]
  std::vector<std::vector<Eigen::Vector3d>> translation;
};

LocalTrack local_track(const motion::Clip& clip) {
  const auto& sk = clip.skeleton;
  const std::size_t J = sk.joints.size();
  LocalTrack t;
  t.rotation.assign(J, {});
  t.translation.assign(J, {});
  motion::WorldPose wp;
  for (int f = 0; f < clip.frame_count(); ++f) {
    motion::forward_kinematics(sk, clip.frames.row(f).data(), wp);
    for (std::size_t j = 0; j < J; ++j) {
      const int p = sk.joints[j].parent;
      const Eigen::Matrix3d R = p < 0 ? wp.rotation[j] : Eigen::Matrix3d(wp.rotation[p].transpose() * wp.rotation[j]);
      const Eigen::Vector3d T = p < 0 ? wp.position[j] : Eigen::Vector3d(wp.rotation[p].transpose() * (wp.position[j] - wp.position[p]));
      Eigen::Quaterniond q(R);
      q.normalize();
      // The shorter way from the previous frame: viewers interpolate linearly.
      if (!t.rotation[j].empty() && t.rotation[j].back().dot(q) < 0) q.coeffs() = -q.coeffs();
      t.rotation[j].push_back(q);
      t.translation[j].push_back(T);
    }
  }
  return t;
}

// Bone shapes in the rest pose: an octahedron from each joint with a parent
// to it, its widest a fifth of the way along, rigid on the parent joint.
void bone_mesh(const motion::Skeleton& sk, const motion::WorldPose& rest, GlbBuilder& b, json& primitive) {
  std::vector<float> pos;
  std::vector<std::uint16_t> joints;
  std::vector<float> weights;
  std::vector<std::uint32_t> index;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  for (std::size_t j = 0; j < sk.joints.size(); ++j) {
    const int p = sk.joints[j].parent;
    if (p < 0) continue;
    const Eigen::Vector3d a = rest.position[static_cast<std::size_t>(p)], e = rest.position[j];
    const Eigen::Vector3d d = e - a;
    const double len = d.norm();
    if (len < 1e-9) continue;
    const Eigen::Vector3d u = d / len;
    const Eigen::Vector3d any = std::abs(u.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    const Eigen::Vector3d s = u.cross(any).normalized() * (0.1 * len), t = u.cross(s);
    const Eigen::Vector3d mid = a + 0.2 * d;
    const Eigen::Vector3d v[6] = {a, mid + s, mid + t, mid - s, mid - t, e};
    const auto first = static_cast<std::uint32_t>(pos.size() / 3);
    for (const auto& x : v) {
      for (int c = 0; c < 3; ++c) pos.push_back(static_cast<float>(x[c]));
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
      joints.insert(joints.end(), {static_cast<std::uint16_t>(p), 0, 0, 0});
      weights.insert(weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
    }
    for (std::uint32_t k = 0; k < 4; ++k) {
      const std::uint32_t r0 = first + 1 + k, r1 = first + 1 + (k + 1) % 4;
      index.insert(index.end(), {first, r1, r0, r0, r1, first + 5});
    }
  }
  if (index.empty()) fail("the skeleton has no bone of non-zero length to draw");
  const auto V = pos.size() / 3;
  primitive = {{"attributes",
                {{"POSITION", b.accessor(b.view(pos, kArrayBuffer), kFloat, V, "VEC3",
                                         {{"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}})},
                 {"JOINTS_0", b.accessor(b.view(joints, kArrayBuffer), kUnsignedShort, V, "VEC4")},
                 {"WEIGHTS_0", b.accessor(b.view(weights, kArrayBuffer), kFloat, V, "VEC4")}}},
               {"indices", b.accessor(b.view(index, kElementArrayBuffer), kUnsignedInt, index.size(), "SCALAR")},
               {"material", 0}};
}

// The animation: one sampler per channel over the frames' times.
json animation(const motion::Clip& clip, const LocalTrack& t, const std::vector<Eigen::Vector3d>& rest_translation,
               GlbBuilder& b) {
  const int F = clip.frame_count();
  std::vector<float> times(static_cast<std::size_t>(F));
  for (int f = 0; f < F; ++f) times[static_cast<std::size_t>(f)] = static_cast<float>(f * clip.frame_time);
  const int input = b.floats(times, times.size(), "SCALAR", {{"min", {0.0}}, {"max", {times.back()}}});
  json samplers = json::array(), channels = json::array();
  auto add = [&](int node, const char* path, const std::vector<float>& values, const char* type) {
    samplers.push_back({{"input", input}, {"output", b.floats(values, times.size(), type)}, {"interpolation", "LINEAR"}});
    channels.push_back({{"sampler", samplers.size() - 1}, {"target", {{"node", node}, {"path", path}}}});
  };
  for (std::size_t j = 0; j < clip.skeleton.joints.size(); ++j) {
    const int node = static_cast<int>(j);
    if (!clip.skeleton.joints[j].end_site) {
      std::vector<float> q;
      for (const auto& r : t.rotation[j]) q.insert(q.end(), {float(r.x()), float(r.y()), float(r.z()), float(r.w())});
      add(node, "rotation", q, "VEC4");
    }
    bool moves = false;
    for (const auto& v : t.translation[j]) moves = moves || (v - rest_translation[j]).norm() > 1e-9;
    if (!moves) continue;
    std::vector<float> tr;
    for (const auto& v : t.translation[j]) tr.insert(tr.end(), {float(v.x()), float(v.y()), float(v.z())});
    add(node, "translation", tr, "VEC3");
  }
  return {{"name", clip.name.empty() ? "motion" : clip.name}, {"samplers", samplers}, {"channels", channels}};
}

void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}

}  // namespace

bool is_glb_path(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".glb";
}

std::string clip_to_glb(const motion::Clip& clip) {
  const auto& sk = clip.skeleton;
  if (clip.frame_count() < 1) fail("a glTF animation needs at least one frame");
  if (sk.joints.size() > 65535) fail("glTF skins take at most 65535 joints; this skeleton has {}", sk.joints.size());
  // The rest pose (all channels zero) is the bind pose.
  std::vector<double> zeros(static_cast<std::size_t>(sk.channel_count), 0.0);
  motion::WorldPose rest;
  motion::forward_kinematics(sk, zeros.data(), rest);
  GlbBuilder b;
  json nodes = json::array(), roots = json::array(), skin_joints = json::array();
  std::vector<Eigen::Vector3d> rest_translation(sk.joints.size());
  std::vector<float> ibm;
  for (std::size_t j = 0; j < sk.joints.size(); ++j) {
    const int p = sk.joints[j].parent;
    const Eigen::Vector3d T = p < 0 ? rest.position[j] : Eigen::Vector3d(rest.rotation[p].transpose() * (rest.position[j] - rest.position[p]));
    const Eigen::Matrix3d R = p < 0 ? rest.rotation[j] : Eigen::Matrix3d(rest.rotation[p].transpose() * rest.rotation[j]);
    const Eigen::Quaterniond q(R);
    rest_translation[j] = T;
    nodes.push_back({{"name", sk.joints[j].name}, {"translation", {T.x(), T.y(), T.z()}},
                     {"rotation", {q.x(), q.y(), q.z(), q.w()}}});
    if (p < 0) roots.push_back(j);
    else nodes[static_cast<std::size_t>(p)]["children"].push_back(j);
    skin_joints.push_back(j);
    Eigen::Matrix4d world = Eigen::Matrix4d::Identity();
    world.topLeftCorner<3, 3>() = rest.rotation[j];
    world.topRightCorner<3, 1>() = rest.position[j];
    const Eigen::Matrix4d inv = world.inverse();
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) ibm.push_back(static_cast<float>(inv(r, c)));  // column-major
  }
  json primitive;
  bone_mesh(sk, rest, b, primitive);
  const int mesh_node = static_cast<int>(nodes.size());
  nodes.push_back({{"name", "bones"}, {"mesh", 0}, {"skin", 0}});
  roots.push_back(mesh_node);
  const json anim = animation(clip, local_track(clip), rest_translation, b);
  const int ibm_accessor = b.floats(ibm, sk.joints.size(), "MAT4");
  json doc = {
      {"asset", {{"version", "2.0"}, {"generator", "posemap " POSEMAP_VERSION}}},
      {"scene", 0},
      {"scenes", {{{"name", clip.name}, {"nodes", roots}}}},
      {"nodes", nodes},
      {"skins", {{{"joints", skin_joints}, {"inverseBindMatrices", ibm_accessor}, {"skeleton", roots[0]}}}},
      {"meshes", {{{"name", "bones"}, {"primitives", {primitive}}}}},
      {"materials", {{{"name", "bone"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.75, 0.78, 0.85, 1.0}},
                                                                  {"metallicFactor", 0.0}, {"roughnessFactor", 0.7}}}}}},
      {"animations", {anim}},
      {"bufferViews", b.views},
      {"accessors", b.accessors},
  };
  while (b.bin.size() % 4) b.bin.push_back(0);
  doc["buffers"] = {{{"byteLength", b.bin.size()}}};
  std::string text = doc.dump();
  while (text.size() % 4) text.push_back(' ');
  if (12.0 + 16.0 + static_cast<double>(text.size()) + static_cast<double>(b.bin.size()) > 4294967295.0)
    fail("the motion is too large for one .glb (over 4 GiB); export fewer frames");
  std::string out;
  put_u32(out, 0x46546C67);  // "glTF"
  put_u32(out, 2);
  put_u32(out, static_cast<std::uint32_t>(12 + 8 + text.size() + 8 + b.bin.size()));
  put_u32(out, static_cast<std::uint32_t>(text.size()));
  put_u32(out, 0x4E4F534A);  // "JSON"
  out += text;
  put_u32(out, static_cast<std::uint32_t>(b.bin.size()));
  put_u32(out, 0x004E4942);  // "BIN\0"
  out.append(reinterpret_cast<const char*>(b.bin.data()), b.bin.size());
  return out;
}

}  // namespace posemap::app
