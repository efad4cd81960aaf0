#include "motion/skeleton_json.h"

#include <fmt/format.h>

#include <algorithm>

#include "base/error.h"
#include "base/json_fields.h"

namespace posemap::motion {

using nlohmann::json;
using namespace json_fields;

namespace {
// As the BVH reader: no rig names a joint longer, and no capture has a bone
// (in any unit) beyond this; 1e308 would overflow forward kinematics.
constexpr std::size_t kMaxJsonNameLength = 200;
constexpr double kMaxOffset = 1e7;
}  // namespace

json skeleton_to_json(const Skeleton& s) {
  json joints = json::array();
  for (const Joint& j : s.joints) {
    json channels = json::array();
    for (Channel c : j.channels) channels.push_back(std::string(channel_name(c)));
    joints.push_back({{"name", j.name},
                      {"parent", j.parent},
                      {"offset", {j.offset.x(), j.offset.y(), j.offset.z()}},
                      {"channels", channels},
                      {"end_site", j.end_site}});
  }
  return {{"joints", joints},
          {"position_reading", s.position_reading == PositionReading::Add ? "add" : "replace"}};
}

Skeleton skeleton_from_json(const json& j) {
  Skeleton s;
  const json& joints = need(j, "joints", "skeleton");
  if (!joints.is_array() || joints.empty()) fail("skeleton: field 'joints' must be a non-empty array");
  int column = 0;
  for (std::size_t i = 0; i < joints.size(); ++i) {
    std::string where = fmt::format("skeleton.joints[{}]", i);
    const json& e = joints[i];
    Joint joint;
    joint.name = need_string(e, "name", where);
    // The BVH reader's rules for names (every field checked on load).
    if (joint.name.empty() || joint.name.size() > kMaxJsonNameLength || joint.name.find('\0') != std::string::npos)
      fail("{}: field 'name' must be 1 to {} characters without NUL", where, kMaxJsonNameLength);
    long long parent = need_int(e, "parent", where);
    if (parent < -1 || parent >= static_cast<long long>(i) || (i > 0 && parent < 0) || (i == 0 && parent != -1))
      fail("{}: parent {} must name an earlier joint", where, parent);
    joint.parent = static_cast<int>(parent);
    const json& off = need(e, "offset", where);
    if (!off.is_array() || off.size() != 3 || !off[0].is_number() || !off[1].is_number() || !off[2].is_number())
      fail("{}: field 'offset' must be 3 numbers", where);
    joint.offset = Eigen::Vector3d(off[0].get<double>(), off[1].get<double>(), off[2].get<double>());
    if (!joint.offset.allFinite() || joint.offset.cwiseAbs().maxCoeff() > kMaxOffset)
      fail("{}: field 'offset' must be finite and within ±{:g} length units", where, kMaxOffset);
    const json& ch = need(e, "channels", where);
    if (!ch.is_array()) fail("{}: field 'channels' must be an array", where);
    for (const json& c : ch) {
      bool found = false;
      for (int k = 0; k < 6 && c.is_string(); ++k) {
        auto channel = static_cast<Channel>(k);
        if (c.get<std::string>() == channel_name(channel)) {
          joint.channels.push_back(channel);
          found = true;
        }
      }
      if (!found) fail("{}: unknown channel {}", where, c.dump());
      if (std::count(joint.channels.begin(), joint.channels.end(), joint.channels.back()) > 1)
        fail("{}: channel {} is listed twice", where, c.dump());
    }
    joint.end_site = need_bool(e, "end_site", where);
    if (joint.end_site && !joint.channels.empty()) fail("{}: an End Site has no channels", where);
    joint.first_channel = column;
    column += static_cast<int>(joint.channels.size());
    s.joints.push_back(std::move(joint));
  }
  s.channel_count = column;
  std::string reading = need_string(j, "position_reading", "skeleton");
  if (reading == "add") {
    s.position_reading = PositionReading::Add;
  } else if (reading == "replace") {
    s.position_reading = PositionReading::Replace;
  } else {
    fail("skeleton: field 'position_reading' must be \"add\" or \"replace\"");
  }
  return s;
}

}  // namespace posemap::motion
