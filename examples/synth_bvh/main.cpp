// posemap's whole job through the installed library: reads BVH clips, trains
// the model as `posemap train` does (its plan and defaults), computes the five
// pose maps, asks the paper's first query, and writes a motion from the first
// clip's frame 10 through the query's answer to the last clip's frame 30.
// Usage: synth_bvh OUT.bvh CLIP.bvh... [--iterations N]
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include <posemap/base/error.h>
#include <posemap/maps/map_spec.h>
#include <posemap/maps/pose_maps.h>
#include <posemap/maps/query.h>
#include <posemap/model/train_plan.h>
#include <posemap/motion/bvh.h>
#include <posemap/motion/dataset.h>
#include <posemap/synth/synth.h>

using namespace posemap;

int main(int argc, char** argv) {
  std::vector<std::string> files;
  int iterations = model::kDefaultIterations;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--iterations" && i + 1 < argc) iterations = std::atoi(argv[++i]);
    else files.push_back(a);
  }
  if (argc < 3 || files.empty() || iterations < 1) {
    std::cerr << "usage: synth_bvh OUT.bvh CLIP.bvh... [--iterations N]\n";
    return 2;
  }
  try {
    // 1. Clips (one skeleton: posemap train retargets other performers; here they must match).
    std::vector<motion::Clip> clips;
    for (const auto& f : files) clips.push_back(motion::read_bvh(f));
    const motion::Dataset data = motion::build_dataset(clips, {});

    // 2. The model, dense or sparse as the training plan decides.
    model::TrainRequest req;
    req.rows = data.rows();
    req.features = data.skeleton.channel_count;
    req.iterations = iterations;
    const model::TrainPlan plan = model::plan_training(req, 0);
    gp::TrainOptions to;
    to.optimizer_options.max_iterations = iterations;
    to.back_constraints = model::kDefaultBackConstraints;
    model::TrainedPoseModel trained = model::train_pose_model(data, model::kDefaultEncoding, {}, to, plan.choice);
    const model::PoseModel& m = trained.model;
    std::cout << "trained " << data.rows() << " frames, objective " << trained.report.objective << "\n";

    // 3. Pose maps over the latent space, and the paper's first query on them.
    const maps::MapSpec spec;
    const maps::PoseMaps pm = maps::compute_maps(m, spec);
    maps::Query q;
    q.labels = maps::parse_labels("L1,L1,L1,L2,L2");
    q.levels = spec.levels;
    q.threshold = maps::parse_threshold(maps::kDefaultThreshold);
    const maps::QueryAnswer answer = maps::run_query(m, pm, q);
    std::cout << "query L1,L1,L1,L2,L2: " << answer.cells << " cells, " << answer.candidates.size()
              << " candidates, " << answer.nearest.size() << " nearest matches\n";

    // 4. A motion through the answer (its nearest match where there is no exact one).
    const std::vector<std::string> key_text = {"frame:" + clips.front().name + ":10", "query:L1,L1,L1,L2,L2",
                                               "frame:" + clips.back().name + ":30"};
    std::vector<synth::KeySpec> specs;
    for (const auto& k : key_text) specs.push_back(synth::parse_key_spec(k));
    synth::QueryContext ctx;
    ctx.maps = spec;
    ctx.threshold = q.threshold;
    ctx.nearest = true;
    const std::vector<synth::ResolvedKey> keys = synth::resolve_keys(m, specs, ctx);
    synth::SynthOptions o;
    o.frame_time = synth::source_frame_time(m);
    synth::SynthResult r = synth::synthesize(m, keys, o);
    motion::write_bvh(argv[1], r.clip);
    std::cout << "wrote " << argv[1] << ": " << r.clip.frame_count() << " frames\n";
  } catch (const Error& e) {
    std::cerr << "synth_bvh: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
