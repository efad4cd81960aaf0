// Body parts (method.md §4 step 5): every joint of a skeleton belongs to one of
// five parts, in the fixed order the query labels use:
//   0 right leg, 1 left leg, 2 right arm, 3 left arm, 4 body (trunk, neck, head).
//
// The automatic assignment reads joint names: a side (Left/Right, L/R, _L/_R,
// l/r prefixes, ...) plus a leg word (UpLeg, Thigh, Knee, Shin, Foot, Toe,
// Ankle, Hip joint, LowLeg, ...) or an arm word (Collar, Clavicle, Shoulder,
// Arm, Elbow, ForeArm, Wrist, Hand, Finger, Thumb, ...).  A joint without its
// own words below a limb joint (fingers, "lhand", End Sites) follows its
// parent; everything else is body.  A JSON file can override it.
//
// Joints that carry no pose belong to no part (part kNoPart): with the
// motion's evidence (PartsEvidence), the joints above the motion root (a
// Bandai joint_Root fixed at the world origin would make Body measure where
// the actor stands) and the joints whose position in the maps' comparison
// frame (normalized_positions: pelvis at the origin, heading removed) never
// changes over the frames (zero-length bones at the root): they add nothing
// to any distance.  The motion root itself stays in Body: it is the frame's origin.  A
// parts file can exclude joints by name under the key "excluded".
#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "motion/fk_runtime.h"
#include "motion/skeleton.h"

namespace posemap::model {
class PoseModel;
}

namespace posemap::maps {

inline constexpr int kPartCount = 5;
enum Part : int { kRightLeg = 0, kLeftLeg = 1, kRightArm = 2, kLeftArm = 3, kBody = 4 };
inline constexpr int kNoPart = -1;  // an excluded joint

// "right_leg", "left_leg", "right_arm", "left_arm", "body" (the JSON keys).
std::string_view part_key(int part);
// "Right leg", ..., "Body" (picture titles).
std::string_view part_title(int part);
// Accepts the key, the title, or short forms "rleg", "lleg", "rarm", "larm"; throws Error.
int parse_part(std::string_view name);

struct Parts {
  std::vector<int> part_of_joint;                       // one per skeleton joint (End Sites too); kNoPart: excluded
  std::array<std::vector<int>, kPartCount> joints;      // joint indices of each part, ascending
  std::vector<int> excluded;                            // joints in no part, ascending
  std::vector<std::string> exclusion_reasons;           // one per excluded joint (not End Sites' own)
  std::vector<std::string> warnings;                    // e.g. "part 'left arm' is empty"
  std::string source = "automatic";                     // "automatic" or the JSON file's name
};

// What the motion says about the joints: the motion root (Encoding::
// motion_root(), -1: unknown) and frames on the skeleton (BVH channel rows,
// e.g. a clip's frames or a model's reconstructed training poses; null: none).
struct PartsEvidence {
  int motion_root = -1;
  const motion::FrameMatrix* frames = nullptr;
  // The frames' normalised joint positions (heading removed; N × 3J, joint
  // k at columns 3k..3k+2; PoseModel::training_positions), when known:
  // saves the FK of every frame.
  const Eigen::MatrixXf* positions = nullptr;
  // position_ranges(*positions), when known (a model keeps it).
  const motion::PositionRanges* ranges = nullptr;
};

// Automatic assignment from the joint names, then the exclusions the
// evidence supports (never throws; an empty part gives a warning).
Parts assign_parts(const motion::Skeleton& skeleton, const PartsEvidence& evidence = {});

// Override: a JSON object whose keys are part keys (any subset) and whose
// values are arrays of joint names, e.g. {"left_arm": ["LeftShoulder", ...]}.
// Listed joints take the listed part; their End Sites follow them unless
// listed themselves; joints not listed keep the automatic part (with the
// evidence's exclusions).  "excluded": [names] (in the object or beside it)
// puts joints in no part.  The output of parts_to_json is accepted too (the
// object under its "parts" key is read).  A joint listed twice, a name the
// skeleton lacks or an unknown key throws Error naming `source_name` and the
// field.
Parts parts_from_json(const motion::Skeleton& skeleton, const nlohmann::json& j,
                      const std::string& source_name, const PartsEvidence& evidence = {});
Parts load_parts(const motion::Skeleton& skeleton, const std::filesystem::path& path,
                 const PartsEvidence& evidence = {});

// A model's parts (its motion root and reconstructed training poses as the
// evidence), from `parts_file` when not empty.
Parts model_parts(const model::PoseModel& model, const std::string& parts_file = {});

// {"source": ..., "parts": {"right_leg": [names...], ...}, "excluded": [names],
//  "excluded_why": {name: reason}, "warnings": [...]};
// End Sites are left out (they follow their joint), so the file can be edited
// and fed back with --parts.
nlohmann::json parts_to_json(const Parts& parts, const motion::Skeleton& skeleton);

}  // namespace posemap::maps
