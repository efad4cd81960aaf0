// Reading fields of a JSON document with messages that name the field and
// where it sits ("skeleton.joints[3]: field 'offset' must be 3 numbers"):
// the one set of readers the model, GP and encoding files share.
#pragma once

#include <nlohmann/json.hpp>

#include <string>

#include "base/error.h"

namespace posemap::json_fields {

using nlohmann::json;

// The field `name` of object `j`; throws Error when `j` is not an object or
// has no such field.
inline const json& need(const json& j, const char* name, const std::string& where) {
  if (!j.is_object()) fail("{}: expected an object", where);
  auto it = j.find(name);
  if (it == j.end()) fail("{}: missing field '{}'", where, name);
  return *it;
}

inline std::string need_string(const json& j, const char* name, const std::string& where) {
  const json& v = need(j, name, where);
  if (!v.is_string()) fail("{}: field '{}' must be a string", where, name);
  return v.get<std::string>();
}

inline long long need_int(const json& j, const char* name, const std::string& where) {
  const json& v = need(j, name, where);
  if (!v.is_number_integer()) fail("{}: field '{}' must be an integer", where, name);
  return v.get<long long>();
}

inline double need_number(const json& j, const char* name, const std::string& where) {
  const json& v = need(j, name, where);
  if (!v.is_number()) fail("{}: field '{}' must be a number", where, name);
  return v.get<double>();
}

inline bool need_bool(const json& j, const char* name, const std::string& where) {
  const json& v = need(j, name, where);
  if (!v.is_boolean()) fail("{}: field '{}' must be true or false", where, name);
  return v.get<bool>();
}

}  // namespace posemap::json_fields
