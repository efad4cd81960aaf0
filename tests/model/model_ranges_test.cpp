// Issue 25 items 10 and 12: every field of a model file is range-checked on
// load, the kind agrees with the fields, and a claimed size is checked before
// anything of that size is allocated; each refusal names the field.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <functional>
#include <string>

#include "base/atomic_file.h"
#include "base/error.h"
#include "model/pose_model.h"
#include "test_support.h"

namespace posemap::model {
namespace {

using nlohmann::json;

json fixture(const std::string& name) {
  return json::parse(read_file(posemap::testing::source_dir() / "tests" / "model" / "data" / name));
}

// The message of loading `j` ("" when it loads).
std::string load_error(const json& j) {
  try {
    PoseModel::from_text(j.dump(), "bad.json");
  } catch (const Error& e) {
    return e.what();
  }
  return {};
}

struct Case {
  const char* what;
  const char* file;
  std::function<void(json&)> edit;
  const char* expected;  // a part of the message: the field named
};

TEST(ModelRanges, NonsenseFieldsAreRefusedNamingTheField) {
  const Case cases[] = {
      {"log_alpha 800", "model_v1.json", [](json& j) { j["gp"]["log_alpha"] = 800.0; }, "'log_alpha'"},
      {"log_beta -1e9", "model_v1.json", [](json& j) { j["gp"]["log_beta"] = -1e9; }, "'log_beta'"},
      {"centred_data 1e308", "model_v1.json", [](json& j) { j["gp"]["centred_data"][3][2] = 1e308; },
       "'centred_data'"},
      {"latent 1e300", "model_v1.json", [](json& j) { j["gp"]["latent"][0][1] = 1e300; }, "'latent'"},
      {"mean 1e30", "model_v1.json", [](json& j) { j["gp"]["mean"][0] = 1e30; }, "'mean'"},
      {"log_scales 700", "model_v1.json", [](json& j) { j["gp"]["log_scales"][0] = 700.0; }, "'log_scales'"},
      {"inducing_jitter -1", "model_v2.json", [](json& j) { j["gp"]["inducing_jitter"] = -1.0; },
       "'inducing_jitter'"},
      {"inducing 1e200", "model_v2.json", [](json& j) { j["gp"]["inducing"][0][0] = 1e200; }, "'inducing'"},
      // The motion half: skeleton, encoding and segments (issue 25 item 10).
      {"offset 1e300", "model_v1.json", [](json& j) { j["motion"]["skeleton"]["joints"][1]["offset"][1] = 1e300; },
       "skeleton.joints[1]: field 'offset'"},
      {"empty joint name", "model_v1.json", [](json& j) { j["motion"]["skeleton"]["joints"][2]["name"] = ""; },
       "skeleton.joints[2]: field 'name'"},
      {"a channel twice", "model_v1.json",
       [](json& j) { j["motion"]["skeleton"]["joints"][1]["channels"][1] = "Zrotation"; },
       "listed twice"},
      {"channel_mean 1e300", "model_v1.json", [](json& j) { j["motion"]["encoding"]["channel_mean"][4] = 1e300; },
       "'channel_mean[4]'"},
      {"segment rows 2^32 + 8", "model_v1.json", [](json& j) { j["segments"][0]["rows"] = 4294967304LL; },
       "segments[0]: field 'rows'"},
      {"segment step 0", "model_v1.json", [](json& j) { j["segments"][0]["step"] = 0; }, "segments[0]: field 'step'"},
      // The kind agrees with the fields.
      {"sparse without kind", "model_v2.json", [](json& j) { j["gp"].erase("kind"); }, "no 'kind'"},
      {"dense with sparse fields", "model_v2.json", [](json& j) { j["gp"]["kind"] = "dense"; },
       "belongs to the sparse model"},
      {"sparse with dynamics", "model_v2.json",
       [](json& j) { j["gp"]["dynamics"] = {{"order", 1}, {"balanced", false}, {"log_theta", {0, 0, 0, 0}},
                                            {"clip_rows", {8}}}; },
       "'dynamics' belongs to the dense model"},
      // Sizes checked before allocating.
      {"latent_dim 1e7", "model_v1.json", [](json& j) { j["gp"]["latent_dim"] = 10'000'000; }, "'latent_dim'"},
      {"dense N of 10^7", "model_v1.json",
       [](json& j) {
         j["gp"]["rows"] = 10'000'000;
         j["gp"]["features"] = 1;
       },
       "to load"},
  };
  for (const Case& c : cases) {
    json j = fixture(c.file);
    ASSERT_EQ(load_error(j), "") << c.file << " should load as it is";
    c.edit(j);
    const std::string e = load_error(j);
    EXPECT_NE(e.find(c.expected), std::string::npos) << c.what << ": " << (e.empty() ? "loaded" : e);
    EXPECT_NE(e.find("bad.json"), std::string::npos) << c.what << ": " << e;
  }
}

}  // namespace
}  // namespace posemap::model
