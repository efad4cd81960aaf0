// Which GP: the exact (dense) Scaled GPLVM or the sparse one (docs/method.md
// §3.2); Auto lets the training plan choose (model/train_plan.h).
#pragma once

#include <string>

namespace posemap::gp {

enum class ModelKind { Auto, Dense, Sparse };
ModelKind parse_model_kind(const std::string& name);  // "auto", "dense", "sparse"; throws Error
const char* model_kind_name(ModelKind kind);           // the model file's gp.kind

}  // namespace posemap::gp
