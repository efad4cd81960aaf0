#include "maps/parts.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <set>
#include <string>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/json_fields.h"
#include "model/pose_model.h"
#include "motion/dataset.h"
#include "motion/encoding.h"
#include "motion/fk.h"
#include "motion/fk_runtime.h"

namespace posemap::maps {
namespace {

constexpr std::array<std::string_view, kPartCount> kKeys = {"right_leg", "left_leg", "right_arm",
                                                            "left_arm", "body"};
constexpr std::array<std::string_view, kPartCount> kTitles = {"Right leg", "Left leg", "Right arm",
                                                              "Left arm", "Body"};

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Splits a joint name into words: at non-alphanumerics, at camelCase
// boundaries ("LeftUpLeg" -> Left Up Leg, "LHipJoint" -> L Hip Joint) and
// between letters and digits ("Index1" -> Index 1).  Lower-cased.
std::vector<std::string> words(std::string_view name) {
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    if (!cur.empty()) out.push_back(lower(cur));
    cur.clear();
  };
  auto up = [](char c) { return std::isupper(static_cast<unsigned char>(c)) != 0; };
  auto lo = [](char c) { return std::islower(static_cast<unsigned char>(c)) != 0; };
  auto dig = [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; };
  for (size_t i = 0; i < name.size(); ++i) {
    char c = name[i];
    if (!std::isalnum(static_cast<unsigned char>(c))) {
      flush();
      continue;
    }
    if (!cur.empty()) {
      char p = cur.back();
      bool next_lower = i + 1 < name.size() && lo(name[i + 1]);
      if ((up(c) && (lo(p) || dig(p))) || (up(c) && up(p) && next_lower) || (dig(c) != dig(p)))
        flush();
    }
    cur.push_back(c);
  }
  flush();
  return out;
}

const std::set<std::string, std::less<>>& leg_words() {
  static const std::set<std::string, std::less<>> w = {
      "leg",   "legs",     "upleg",  "lowleg", "upperleg", "lowerleg", "thigh", "knee",
      "shin",  "calf",     "foot",   "feet",   "toe",      "toes",     "toebase", "ankle",
      "hip",   "buttock",  "heel",   "ball"};
  return w;
}
const std::set<std::string, std::less<>>& arm_words() {
  static const std::set<std::string, std::less<>> w = {
      "collar", "clavicle", "clav",   "shoulder", "shldr",  "arm",   "uparm", "lowarm",
      "upperarm", "lowerarm", "forearm", "elbow", "wrist",  "hand",  "palm",  "finger",
      "fingers", "thumb",   "index",  "middle",   "ring",   "pinky", "carpal", "metacarpal"};
  return w;
}

enum class Side { None, Left, Right };
enum class Limb { None, Leg, Arm };

Limb limb_of_word(std::string_view w) {
  if (leg_words().count(w)) return Limb::Leg;
  if (arm_words().count(w)) return Limb::Arm;
  return Limb::None;
}

void classify(std::string_view name, Side& side, Limb& limb) {
  side = Side::None;
  limb = Limb::None;
  for (const std::string& w : words(name)) {
    if (w == "left" || w == "l" || w == "lft") {
      side = Side::Left;
      continue;
    }
    if (w == "right" || w == "r" || w == "rt" || w == "rgt") {
      side = Side::Right;
      continue;
    }
    Limb l = limb_of_word(w);
    // Glued lower-case forms: "lhand", "rfoot", "leftarm", "rightupleg".
    if (l == Limb::None) {
      for (auto [prefix, s] : {std::pair<std::string_view, Side>{"left", Side::Left},
                               {"right", Side::Right}, {"l", Side::Left}, {"r", Side::Right}}) {
        if (w.size() > prefix.size() && w.starts_with(prefix)) {
          Limb g = limb_of_word(std::string_view(w).substr(prefix.size()));
          if (g != Limb::None) {
            l = g;
            if (side == Side::None) side = s;
            break;
          }
        }
      }
    }
    if (l != Limb::None && limb == Limb::None) limb = l;
  }
}

int part_for(Side side, Limb limb) {
  if (limb == Limb::Leg) return side == Side::Right ? kRightLeg : kLeftLeg;
  return side == Side::Right ? kRightArm : kLeftArm;
}

bool is_limb(int part) { return part != kBody; }

// Why each joint carries no pose ("" where it does), from the evidence.
std::vector<std::string> exclusions(const motion::Skeleton& s, const PartsEvidence& ev) {
  std::vector<std::string> why(s.joints.size());
  const int root = ev.motion_root;
  if (root < 0 || root >= static_cast<int>(s.joints.size())) return why;
  // Above the root: its ancestors and their other descendants (not below it).
  std::vector<char> below(s.joints.size(), 0);
  below[static_cast<size_t>(root)] = 1;
  for (size_t i = 0; i < s.joints.size(); ++i)  // parents come before children
    if (s.joints[i].parent >= 0 && below[static_cast<size_t>(s.joints[i].parent)]) below[i] = 1;
  for (size_t i = 0; i < s.joints.size(); ++i)
    if (!below[i])
      why[i] = fmt::format("not below the motion root '{}'", s.joints[static_cast<size_t>(root)].name);
  if (!ev.frames || ev.frames->rows() == 0 || ev.frames->cols() != s.channel_count) return why;
  // Position in the frame the maps compare poses in (the pelvis at the
  // origin, heading removed): a joint constant there adds nothing to any
  // distance of eq. (9).
  const Eigen::Index n = ev.frames->rows();
  const auto J = static_cast<Eigen::Index>(s.joints.size());
  motion::PositionRanges computed;
  const bool given = ev.positions && ev.positions->rows() == n && ev.positions->cols() == 3 * J;
  if (!(given && ev.ranges && static_cast<Eigen::Index>(ev.ranges->lo.size()) == J)) {
    if (given) {
      computed = motion::position_ranges(*ev.positions);
    } else {
      Eigen::MatrixXd pos(n, 3 * J);
      motion::CompiledSkeleton(s).normalized_rows(*ev.frames, 0, n, false, pos);
      computed = motion::position_ranges(pos);
    }
  }
  const motion::PositionRanges& range = computed.lo.empty() ? *ev.ranges : computed;
  double size = 0;
  for (size_t i = 0; i < s.joints.size(); ++i)
    if (below[i]) size = std::max(size, range.max_norm[i]);
  // "Never moves": a range below 1e-5 of the body's size (text round-off).
  const double tol = 1e-5 * std::max(size, 1e-12);
  for (size_t i = 0; i < s.joints.size(); ++i)
    if (below[i] && static_cast<int>(i) != root && (range.hi[i] - range.lo[i]).maxCoeff() <= tol)
      why[i] = fmt::format("never moves relative to the motion root '{}' (pelvis frame, heading removed)",
                           s.joints[static_cast<size_t>(root)].name);
  return why;
}

void apply_exclusions(Parts& parts, const motion::Skeleton& s, const PartsEvidence& ev) {
  std::vector<std::string> why = exclusions(s, ev);
  for (size_t i = 0; i < s.joints.size(); ++i)
    if (!why[i].empty()) parts.part_of_joint[i] = kNoPart;
  parts.exclusion_reasons = std::move(why);
}

void finish(Parts& parts, const motion::Skeleton& skeleton) {
  for (auto& j : parts.joints) j.clear();
  parts.excluded.clear();
  std::vector<std::string> reasons;
  if (parts.exclusion_reasons.size() != skeleton.joints.size()) parts.exclusion_reasons.assign(skeleton.joints.size(), "");
  for (size_t i = 0; i < skeleton.joints.size(); ++i) {
    int p = parts.part_of_joint[i];
    if (p == kNoPart) {
      parts.excluded.push_back(static_cast<int>(i));
      reasons.push_back(parts.exclusion_reasons[i].empty() ? "excluded" : parts.exclusion_reasons[i]);
    } else {
      parts.joints[static_cast<size_t>(p)].push_back(static_cast<int>(i));
    }
  }
  parts.exclusion_reasons = std::move(reasons);
  parts.warnings.clear();
  for (int p = 0; p < kPartCount; ++p)
    if (parts.joints[static_cast<size_t>(p)].empty())
      parts.warnings.push_back(fmt::format(
          "part '{}' has no joints: its map is uniform (give --parts FILE.json to assign one)",
          part_key(p)));
}

}  // namespace

std::string_view part_key(int part) {
  if (part < 0 || part >= kPartCount) return "?";
  return kKeys[static_cast<size_t>(part)];
}
std::string_view part_title(int part) {
  if (part < 0 || part >= kPartCount) return "?";
  return kTitles[static_cast<size_t>(part)];
}

int parse_part(std::string_view name) {
  std::string n = lower(name);
  for (char& c : n)
    if (c == ' ' || c == '-') c = '_';
  for (int p = 0; p < kPartCount; ++p)
    if (n == kKeys[static_cast<size_t>(p)]) return p;
  static const std::array<std::string_view, kPartCount> kShort = {"rleg", "lleg", "rarm", "larm",
                                                                  "trunk"};
  for (int p = 0; p < kPartCount; ++p)
    if (n == kShort[static_cast<size_t>(p)]) return p;
  fail("unknown body part '{}' (expected right_leg, left_leg, right_arm, left_arm or body)", name);
}

Parts assign_parts(const motion::Skeleton& skeleton, const PartsEvidence& evidence) {
  Parts parts;
  parts.part_of_joint.assign(skeleton.joints.size(), kBody);
  for (size_t i = 0; i < skeleton.joints.size(); ++i) {
    const motion::Joint& joint = skeleton.joints[i];
    int parent_part =
        joint.parent >= 0 ? parts.part_of_joint[static_cast<size_t>(joint.parent)] : kBody;
    if (joint.end_site) {
      parts.part_of_joint[i] = parent_part;  // End Sites follow their joint
      continue;
    }
    Side side;
    Limb limb;
    classify(joint.name, side, limb);
    if (side != Side::None && limb != Limb::None)
      parts.part_of_joint[i] = part_for(side, limb);
    else if (is_limb(parent_part))
      parts.part_of_joint[i] = parent_part;  // fingers, "Hand" under a sided arm, ...
    else
      parts.part_of_joint[i] = kBody;
  }
  apply_exclusions(parts, skeleton, evidence);
  finish(parts, skeleton);
  return parts;
}

Parts parts_from_json(const motion::Skeleton& skeleton, const nlohmann::json& root,
                      const std::string& source_name, const PartsEvidence& evidence) {
  const nlohmann::json* j = &root;
  // parts_to_json's output: the excluded joints sit beside "parts".
  nlohmann::json merged;
  if (j->is_object() && j->contains("parts")) {
    merged = (*j)["parts"];
    if (merged.is_object() && j->contains("excluded") && !merged.contains("excluded")) merged["excluded"] = (*j)["excluded"];
    j = &merged;
  }
  if (!j->is_object())
    fail("{}: expected an object with keys right_leg, left_leg, right_arm, left_arm, body, excluded",
         source_name);
  Parts parts = assign_parts(skeleton, evidence);
  parts.source = source_name;
  std::vector<std::string> reasons = exclusions(skeleton, evidence);
  constexpr int kUnlisted = -2;
  std::vector<int> listed(skeleton.joints.size(), kUnlisted);
  for (const auto& [key, value] : j->items()) {
    int part = kNoPart;
    if (key != "excluded") {
      try {
        part = parse_part(key);
      } catch (const Error&) {
        fail("{}: unknown key '{}' (expected right_leg, left_leg, right_arm, left_arm, body, excluded)",
             source_name, key);
      }
    }
    if (!value.is_array()) fail("{}: '{}' must be an array of joint names", source_name, key);
    for (size_t k = 0; k < value.size(); ++k) {
      if (!value[k].is_string())
        fail("{}: {}[{}] must be a joint name (a string)", source_name, key, k);
      std::string name = value[k].get<std::string>();
      int joint = skeleton.find(name);
      if (joint < 0) fail("{}: {}[{}]: the skeleton has no joint named '{}'", source_name, key, k, name);
      auto ju = static_cast<size_t>(joint);
      if (listed[ju] != kUnlisted)
        fail("{}: joint '{}' is assigned twice ({} and {})", source_name, name,
             listed[ju] == kNoPart ? std::string_view("excluded") : part_key(listed[ju]), key);
      listed[ju] = part;
    }
  }
  for (size_t i = 0; i < skeleton.joints.size(); ++i) {
    const motion::Joint& joint = skeleton.joints[i];
    if (listed[i] != kUnlisted) {
      parts.part_of_joint[i] = listed[i];
      reasons[i] = listed[i] == kNoPart ? fmt::format("excluded by {}", source_name) : "";
    } else if (joint.end_site && joint.parent >= 0 && listed[static_cast<size_t>(joint.parent)] != kUnlisted) {
      parts.part_of_joint[i] = parts.part_of_joint[static_cast<size_t>(joint.parent)];
      reasons[i] = reasons[static_cast<size_t>(joint.parent)];
    }
  }
  parts.exclusion_reasons = std::move(reasons);
  finish(parts, skeleton);
  return parts;
}

Parts load_parts(const motion::Skeleton& skeleton, const std::filesystem::path& path,
                 const PartsEvidence& evidence) {
  const nlohmann::json j = json_fields::read_json_file(path);
  return parts_from_json(skeleton, j, path.string(), evidence);
}

Parts model_parts(const model::PoseModel& model, const std::string& parts_file) {
  model.require_motion("a body-part assignment");
  const motion::FrameMatrix& rows = model.training_reconstruction();
  int root = model.encoding().motion_root();
  if (root < 0 && rows.rows() > 1) {
    // The paper encoding keeps no motion root: find it as the continuous
    // encoding would, on the reconstructed poses (they keep the root's path).
    motion::Dataset d;
    d.skeleton = model.skeleton();
    d.frame_time = model.frame_time();
    d.frames = rows;
    d.segments.push_back(motion::Segment{"model", 0, static_cast<int>(rows.rows()), 0, 1});
    try {
      root = motion::Encoding::fit(motion::EncodingKind::Continuous, d).motion_root();
    } catch (const Error&) {
      root = -1;  // no usable root: names alone decide
    }
  }
  PartsEvidence ev{root, &rows, &model.training_positions(false), &model.training_position_ranges()};
  return parts_file.empty() ? assign_parts(model.skeleton(), ev) : load_parts(model.skeleton(), parts_file, ev);
}

nlohmann::json parts_to_json(const Parts& parts, const motion::Skeleton& skeleton) {
  nlohmann::json p = nlohmann::json::object();
  for (int k = 0; k < kPartCount; ++k) {
    nlohmann::json names = nlohmann::json::array();
    for (int joint : parts.joints[static_cast<size_t>(k)])
      if (!skeleton.joints[static_cast<size_t>(joint)].end_site)
        names.push_back(skeleton.joints[static_cast<size_t>(joint)].name);
    p[std::string(part_key(k))] = names;
  }
  nlohmann::json excluded = nlohmann::json::array(), why = nlohmann::json::object();
  for (size_t k = 0; k < parts.excluded.size(); ++k) {
    const motion::Joint& joint = skeleton.joints[static_cast<size_t>(parts.excluded[k])];
    if (joint.end_site) continue;
    excluded.push_back(joint.name);
    if (k < parts.exclusion_reasons.size()) why[joint.name] = parts.exclusion_reasons[k];
  }
  return {{"source", parts.source}, {"parts", p}, {"excluded", excluded}, {"excluded_why", why},
          {"warnings", parts.warnings}};
}

}  // namespace posemap::maps
