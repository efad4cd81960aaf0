// The encoding in the model file (docs/model-format.md): Encoding::to_json
// and from_json, which checks every field and names the bad one.
#include <nlohmann/json.hpp>

#include <cmath>

#include "base/error.h"
#include "motion/encoding.h"
#include "motion/encoding_state.h"

namespace posemap::motion {

// ---------------------------------------------------------------------------
// JSON

namespace {

const nlohmann::json& field(const nlohmann::json& j, const std::string& path, const char* key) {
  if (!j.is_object()) fail("encoding JSON: '{}' must be an object", path.empty() ? "(top level)" : path);
  auto it = j.find(key);
  if (it == j.end()) fail("encoding JSON: field '{}{}' is missing", path.empty() ? "" : path + ".", key);
  return *it;
}

double number(const nlohmann::json& j, const std::string& where) {
  if (!j.is_number()) fail("encoding JSON: field '{}' must be a number", where);
  double v = j.get<double>();
  if (!std::isfinite(v)) fail("encoding JSON: field '{}' is not finite", where);
  // Channel means and constants are degrees or length units: beyond this no
  // capture goes, and 1e300 would overflow decoding.
  if (std::abs(v) > 1e9) fail("encoding JSON: field '{}' = {:g} is beyond ±1e9", where, v);
  return v;
}

int integer(const nlohmann::json& j, const std::string& where, int lo, int hi) {
  if (!j.is_number_integer()) fail("encoding JSON: field '{}' must be an integer", where);
  auto v = j.get<long long>();
  if (v < lo || v > hi) fail("encoding JSON: field '{}' = {} is outside {}..{}", where, v, lo, hi);
  return static_cast<int>(v);
}

const nlohmann::json& array(const nlohmann::json& j, const std::string& where, size_t size = SIZE_MAX) {
  if (!j.is_array()) fail("encoding JSON: field '{}' must be an array", where);
  if (size != SIZE_MAX && j.size() != size)
    fail("encoding JSON: field '{}' has {} entries, expected {}", where, j.size(), size);
  return j;
}

Eigen::Vector3d vec3(const nlohmann::json& j, const std::string& where) {
  array(j, where, 3);
  return {number(j[0], where + "[0]"), number(j[1], where + "[1]"), number(j[2], where + "[2]")};
}

Channel parse_channel(const std::string& s, const std::string& where) {
  for (int c = 0; c < 6; ++c)
    if (channel_name(static_cast<Channel>(c)) == s) return static_cast<Channel>(c);
  fail("encoding JSON: field '{}' has unknown channel '{}'", where, s);
}

}  // namespace

nlohmann::json Encoding::to_json() const {
  const State& st = *state_;
  nlohmann::json j;
  j["format"] = "posemap-encoding";
  j["version"] = 1;
  j["kind"] = encoding_name(st.kind);
  nlohmann::json sk;
  sk["position_reading"] = st.skeleton.position_reading == PositionReading::Add ? "add" : "replace";
  sk["joints"] = nlohmann::json::array();
  for (const Joint& jt : st.skeleton.joints) {
    nlohmann::json o;
    o["name"] = jt.name;
    o["parent"] = jt.parent;
    o["offset"] = {jt.offset.x(), jt.offset.y(), jt.offset.z()};
    o["channels"] = nlohmann::json::array();
    for (Channel c : jt.channels) o["channels"].push_back(std::string(channel_name(c)));
    o["end_site"] = jt.end_site;
    sk["joints"].push_back(o);
  }
  j["skeleton"] = sk;
  j["frame_time"] = st.frame_time;
  j["channel_mean"] = st.channel_mean;
  j["motion_root"] = st.motion_root;
  j["up_axis"] = st.up_axis;
  j["heading_axis"] = st.heading_axis;
  nlohmann::json refs = nlohmann::json::array();
  for (const auto& v : st.exp_reference) refs.push_back({v.x(), v.y(), v.z()});
  j["exp_reference"] = refs;
  j["kept"] = st.kept;
  j["constant"] = st.constant;
  j["feature_names"] = feature_names();  // for readers; recomputed on load
  return j;
}

Encoding Encoding::from_json(const nlohmann::json& j) {
  auto st = std::make_shared<State>();
  const nlohmann::json& fmt_field = field(j, "", "format");
  if (!fmt_field.is_string() || fmt_field.get<std::string>() != "posemap-encoding")
    fail("encoding JSON: field 'format' must be \"posemap-encoding\"");
  if (integer(field(j, "", "version"), "version", 0, 1000000) != 1)
    fail("encoding JSON: field 'version' = {} is not supported (expected 1)", field(j, "", "version").dump());
  const nlohmann::json& kind = field(j, "", "kind");
  if (!kind.is_string()) fail("encoding JSON: field 'kind' must be a string");
  try {
    st->kind = parse_encoding_name(kind.get<std::string>());
  } catch (const Error& e) {
    fail("encoding JSON: field 'kind': {}", e.what());
  }
  const nlohmann::json& sk = field(j, "", "skeleton");
  const nlohmann::json& pr = field(sk, "skeleton", "position_reading");
  if (pr == "add")
    st->skeleton.position_reading = PositionReading::Add;
  else if (pr == "replace")
    st->skeleton.position_reading = PositionReading::Replace;
  else
    fail("encoding JSON: field 'skeleton.position_reading' must be \"add\" or \"replace\"");
  const nlohmann::json& joints = array(field(sk, "skeleton", "joints"), "skeleton.joints");
  if (joints.empty()) fail("encoding JSON: field 'skeleton.joints' is empty");
  int channel = 0;
  for (size_t i = 0; i < joints.size(); ++i) {
    std::string where = fmt::format("skeleton.joints[{}]", i);
    const nlohmann::json& o = joints[i];
    Joint jt;
    const nlohmann::json& name = field(o, where, "name");
    if (!name.is_string()) fail("encoding JSON: field '{}.name' must be a string", where);
    jt.name = name.get<std::string>();
    jt.parent = integer(field(o, where, "parent"), where + ".parent", -1, static_cast<int>(i) - 1);
    if (i > 0 && jt.parent < 0) fail("encoding JSON: field '{}.parent': only joint 0 may be a root", where);
    if (i == 0 && jt.parent != -1) fail("encoding JSON: field '{}.parent' must be -1", where);
    jt.offset = vec3(field(o, where, "offset"), where + ".offset");
    const nlohmann::json& chans = array(field(o, where, "channels"), where + ".channels");
    for (size_t c = 0; c < chans.size(); ++c) {
      std::string cw = fmt::format("{}.channels[{}]", where, c);
      if (!chans[c].is_string()) fail("encoding JSON: field '{}' must be a string", cw);
      jt.channels.push_back(parse_channel(chans[c].get<std::string>(), cw));
    }
    const nlohmann::json& es = field(o, where, "end_site");
    if (!es.is_boolean()) fail("encoding JSON: field '{}.end_site' must be true or false", where);
    jt.end_site = es.get<bool>();
    if (jt.end_site && !jt.channels.empty()) fail("encoding JSON: field '{}': an End Site has no channels", where);
    jt.first_channel = channel;
    channel += static_cast<int>(jt.channels.size());
    st->skeleton.joints.push_back(std::move(jt));
  }
  st->skeleton.channel_count = channel;
  st->frame_time = number(field(j, "", "frame_time"), "frame_time");
  if (!(st->frame_time > 0.0)) fail("encoding JSON: field 'frame_time' must be positive");
  const nlohmann::json& means = array(field(j, "", "channel_mean"), "channel_mean", static_cast<size_t>(channel));
  for (size_t c = 0; c < means.size(); ++c) st->channel_mean.push_back(number(means[c], fmt::format("channel_mean[{}]", c)));
  const int nj = static_cast<int>(st->skeleton.joints.size());
  st->motion_root = integer(field(j, "", "motion_root"), "motion_root", -1, nj - 1);
  st->up_axis = integer(field(j, "", "up_axis"), "up_axis", 0, 2);
  st->heading_axis = integer(field(j, "", "heading_axis"), "heading_axis", 0, 2);
  if (st->motion_root >= 0) {
    std::array<int, 3> axes{}, cols{};
    const Joint& mr = st->skeleton.joints[static_cast<size_t>(st->motion_root)];
    if (!has_full_position(mr) || !euler_axes(mr, axes, cols))
      fail("encoding JSON: field 'motion_root': joint '{}' lacks three position and three rotation channels", mr.name);
    if (st->kind == EncodingKind::Paper) fail("encoding JSON: field 'motion_root' must be -1 for the paper encoding");
  }
  const nlohmann::json& refs = array(field(j, "", "exp_reference"), "exp_reference", static_cast<size_t>(nj));
  for (size_t i = 0; i < refs.size(); ++i) st->exp_reference.push_back(vec3(refs[i], fmt::format("exp_reference[{}]", i)));
  st->build_layout();
  const int nraw = static_cast<int>(st->raw.size());
  const nlohmann::json& cons = array(field(j, "", "constant"), "constant", st->raw.size());
  for (size_t i = 0; i < cons.size(); ++i) st->constant.push_back(number(cons[i], fmt::format("constant[{}]", i)));
  const nlohmann::json& kept = array(field(j, "", "kept"), "kept");
  for (size_t i = 0; i < kept.size(); ++i) {
    int k = integer(kept[i], fmt::format("kept[{}]", i), 0, nraw - 1);
    if (!st->kept.empty() && k <= st->kept.back()) fail("encoding JSON: field 'kept[{}]' is not ascending", i);
    st->kept.push_back(k);
  }
  Encoding e;
  e.state_ = std::move(st);
  return e;
}

}  // namespace posemap::motion
