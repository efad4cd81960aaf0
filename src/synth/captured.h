// Synthesis from captured frames (method.md §6.8): the training clips' own
// frames played along the latent path, jumps hidden by inertialization.
// Internal to src/synth: synthesize() and synthesize_continuation() call it
// for SynthOptions::source == Source::Captured.
#pragma once

#include <vector>

#include "model/pose_model.h"
#include "synth/path_tools.h"
#include "synth/synth.h"

namespace posemap::synth::detail {

// The keys joined through captured frames, each segment guided by `guide`
// (the latent path of the options' kind, one polyline per segment).
SynthResult synthesize_captured(const model::PoseModel& model, const std::vector<ResolvedKey>& keys,
                                const SynthOptions& options, const std::vector<Polyline>& guide);

// From one key, captured frames for `seconds`: each clip played on, and where
// it ends, a jump to the captured frame most like the one it would have
// played next (the same phase of another cycle, or another clip).
SynthResult continue_captured(const model::PoseModel& model, const ResolvedKey& key, double seconds,
                              const SynthOptions& options);

}  // namespace posemap::synth::detail
