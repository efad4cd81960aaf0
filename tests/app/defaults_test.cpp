// One set of defaults: the CLI's options, the studio API's defaults (served
// to the page in /api/status, which the browser test compares with the
// page's forms), the server's training settings and the library's option
// structs all take the constants of the layer that owns each setting.
#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <string>

#include "app/commands.h"
#include "app/server_params.h"
#include "app/server_session.h"
#include "maps/query.h"
#include "model/train_plan.h"
#include "motion/encoding.h"
#include "synth/synth.h"

namespace posemap::app {
namespace {

std::string default_of(CLI::App& app, const char* command, const char* option) {
  return app.get_subcommand(command)->get_option(option)->get_default_str();
}

TEST(Defaults, TrainingDefaultsAgreeAcrossTheCliTheApiAndTheDemo) {
  CLI::App app;
  add_train_command(app);
  add_demo_command(app);
  const std::string encoding = motion::encoding_name(model::kDefaultEncoding);
  for (const char* command : {"train", "demo"}) {
    SCOPED_TRACE(command);
    EXPECT_EQ(default_of(app, command, "--iterations"), std::to_string(model::kDefaultIterations));
    EXPECT_EQ(default_of(app, command, "--encoding"), encoding);
  }
  const std::string bc = app.get_subcommand("train")->get_option("--back-constraints")->get_description();
  EXPECT_NE(bc.find(model::kDefaultBackConstraints ? "default: on" : "default: off"), std::string::npos) << bc;
  EXPECT_EQ(default_of(app, "train", "--latent-dim"), std::to_string(model::kDefaultLatentDim));

  const nlohmann::json api = studio::defaults_json()["train"];
  EXPECT_EQ(api["iterations"], model::kDefaultIterations);
  EXPECT_EQ(api["encoding"], encoding);
  EXPECT_EQ(api["back_constraints"], model::kDefaultBackConstraints);
  const studio::TrainSettings job;  // what POST /api/train starts from
  EXPECT_EQ(job.iterations, model::kDefaultIterations);
  EXPECT_EQ(job.encoding, model::kDefaultEncoding);
  EXPECT_EQ(job.back_constraints, model::kDefaultBackConstraints);
  const model::TrainRequest plan;
  EXPECT_EQ(plan.iterations, model::kDefaultIterations);
  EXPECT_EQ(plan.back_constraints, model::kDefaultBackConstraints);
}

TEST(Defaults, SynthesisDefaultsAgreeAcrossTheCliTheApiAndTheLibrary) {
  CLI::App app;
  add_synth_command(app);
  EXPECT_EQ(default_of(app, "synth", "--path"), synth::path_kind_name(synth::kDefaultPath));
  EXPECT_EQ(default_of(app, "synth", "--source"), synth::source_name(synth::kDefaultSource));
  EXPECT_EQ(std::stod(default_of(app, "synth", "--blend")), synth::kDefaultBlendSeconds);
  EXPECT_EQ(default_of(app, "synth", "--frames-per-segment"), std::to_string(synth::kDefaultFramesPerSegment));
  EXPECT_EQ(default_of(app, "synth", "--threshold"), std::string(maps::kDefaultThreshold));

  const nlohmann::json api = studio::defaults_json()["synth"];
  EXPECT_EQ(api["path"], synth::path_kind_name(synth::kDefaultPath));
  EXPECT_EQ(api["source"], synth::source_name(synth::kDefaultSource));
  EXPECT_EQ(api["tempo"], synth::kDefaultTempoData ? "data" : "fixed");
  EXPECT_EQ(api["frames_per_segment"], synth::kDefaultFramesPerSegment);
  EXPECT_EQ(api["blend"], synth::kDefaultBlendSeconds);
  EXPECT_EQ(api["continue_seconds"], synth::kDefaultContinueSeconds);

  const synth::SynthOptions o;  // the library's own: the same
  EXPECT_EQ(o.path, synth::kDefaultPath);
  EXPECT_EQ(o.source, synth::kDefaultSource);
  EXPECT_EQ(o.blend_seconds, synth::kDefaultBlendSeconds);
  EXPECT_EQ(synth::uses_data_tempo(o), synth::kDefaultTempoData);
  synth::SynthOptions fixed;
  fixed.frames_per_segment = 12;
  EXPECT_FALSE(synth::uses_data_tempo(fixed));
}

TEST(Defaults, QueryDefaultsAreTheMapsLayers) {
  const nlohmann::json api = studio::defaults_json();
  EXPECT_EQ(api["levels"], maps::kDefaultLevels);
  EXPECT_EQ(api["grid"], maps::kDefaultGrid);
  EXPECT_EQ(api["base"], std::string(maps::kDefaultBase));
  EXPECT_EQ(api["threshold"], std::string(maps::kDefaultThreshold));
  EXPECT_EQ(api["normalize"], std::string(maps::kDefaultNormalization));
}

}  // namespace
}  // namespace posemap::app
