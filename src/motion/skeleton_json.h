// A skeleton as JSON (the model file's "motion.skeleton"): joints in
// depth-first order with name, parent index, OFFSET, channels and End Site
// flag, and how position channels are read.  Full precision both ways.
#pragma once

#include <nlohmann/json.hpp>

#include "motion/skeleton.h"

namespace posemap::motion {

nlohmann::json skeleton_to_json(const Skeleton& s);
// Throws Error naming the joint and field ("skeleton.joints[3]: ...").
Skeleton skeleton_from_json(const nlohmann::json& j);

}  // namespace posemap::motion
