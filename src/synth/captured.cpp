// Synthesis from captured frames (method.md §6.8).
//
// The GP mean along a path is an average of poses: it loses contacts,
// timing and root travel.  Here the path only chooses which captured frames
// play.  Every training row is a node of a graph; a clip's next frame is an
// edge, and so is a jump to any of the captured frames nearest (in latent
// space) to that next frame whose pose, joint velocities and foot contacts
// are close to it.  Each segment is the cheapest route from one key's frame
// to the next key's, where an edge costs its time, more where its frame is
// far from the latent path (the guide), and a jump costs a fixed price plus
// its mismatch (eq. (C1)).  Playing a clip is therefore free of everything
// but its time, so a route stays on a clip as long as the clip keeps near
// the path, and jumps where it leaves.  Jumps are hidden by inertialization
// (Bollo, GDC 2016): at the jump the output's offset from the new frames
// (position and velocity, from the frames before) decays to zero by a
// quintic over the blend time (eq. (C2)), shortened so that it has decayed
// at the next key.  All of it happens on the continuous encoding's features
// of the captured frames (root height, planar velocity and yaw rate in the
// heading frame, exp maps), so the root travels by the frames' own
// velocities: walks travel and turn as captured, and feet plant where they
// planted.
#include "synth/captured.h"
#include "synth/captured_library.h"
#include "synth/references.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <queue>

#include "base/error.h"
#include "maps/parts.h"
#include "model/pose_source.h"
#include "motion/fk.h"
#include "motion/fk_runtime.h"
#include "motion/leg_ik.h"
#include "motion/metrics.h"

namespace posemap::synth::detail {
namespace {

// The offset's decay (eq. (C2)): x(u) = x0 p0(u) + v0 n p1(u), u = s / n,
// with p0(0) = 1, p1'(0) = 1 and value, slope and curvature 0 at u = 1.
double p0(double u) { return 1.0 - u * u * u * (10.0 - 15.0 * u + 6.0 * u * u); }
double p1(double u) { return u - u * u * u * (6.0 - 8.0 * u + 3.0 * u * u); }

// How a key is met: the captured row it lands on, and (unless that row is
// the key's own pose) the pose to blend in there, as enc features.
struct Anchor {
  int row = 0;
  bool exact = true;
  Eigen::RowVectorXd target;  // enc features (exact: the row's own)
  motion::FrameMatrix target_channels;
  std::string reached;
  bool approximate = false;
};

int nearest_row(const Library& lib, const Eigen::Vector2d& x) {
  auto v = lib.index->nearest(x, 1, [](int) { return true; });
  return v.empty() ? 0 : v.front().second;
}

Anchor anchor_of(const Library& lib, const ResolvedKey& k, double corridor) {
  Anchor a;
  const model::PoseModel& model = lib.model;
  auto blended = [&](const motion::FrameMatrix& channels, const std::string& what) {
    a.row = nearest_row(lib, k.x);
    a.exact = false;
    a.target_channels = channels;
    a.target = lib.features_of(channels).row(0);
    a.reached = fmt::format("nearest captured frame ({}) with {} blended in and out", lib.name(a.row), what);
  };
  switch (k.spec.kind) {
    case KeySpec::Kind::Frame:
      a.row = maps::training_row(model, k.spec.clip, k.spec.index);
      a.reached = "captured frame";
      break;
    case KeySpec::Kind::Query: {
      const bool nearest = k.answer && k.answer->empty();
      a.approximate = nearest;
      if (k.answer && !k.answer->captured.empty()) {
        a.approximate = false;  // a captured frame has the asked levels, even where no cell does
        // The captured frame with the asked levels nearest the answer.
        double best = kInf;
        for (const auto& c : k.answer->captured)
          if ((c.x - k.x).norm() < best) {
            best = (c.x - k.x).norm();
            a.row = c.row;
          }
        a.reached = "captured frame with the asked levels";
      } else {
        Eigen::MatrixXd X(1, 2);
        X.row(0) = k.x.transpose();
        blended(model.pose_channels(X), nearest ? "the nearest match's model pose" : "the answer's model pose");
      }
      break;
    }
    case KeySpec::Kind::Pose: {
      model::PoseFromFile pose = model::read_pose_frame(model, k.spec.file, k.spec.index);
      motion::FrameMatrix ch(1, model.skeleton().channel_count);
      ch.row(0) = model.encoding().decode_pose(pose.features.row(0));
      blended(ch, "the file's pose");
      break;
    }
    case KeySpec::Kind::Latent: {
      // A click near the captures means the captured frame there.
      const int row = nearest_row(lib, k.x);
      if ((lib.x(row) - k.x).norm() <= 0.5 * corridor) {
        a.row = row;
        a.reached = fmt::format("captured frame nearest the point ({})", lib.name(row));
      } else {
        Eigen::MatrixXd X(1, 2);
        X.row(0) = k.x.transpose();
        blended(model.pose_channels(X), "the model's pose at the point");
      }
      break;
    }
  }
  if (a.exact) {
    a.target = lib.C.row(a.row);
    a.target_channels = lib.cap.frames.row(a.row);
  }
  return a;
}

// One stream of output rows at the rows' frame time, before blending.
struct Stream {
  std::vector<int> row;             // captured row, or −1 for a GP pose
  std::vector<Eigen::RowVectorXd> f;  // enc features
  std::vector<Eigen::Vector2d> x;   // latent point
  void push_row(const Library& lib, int r) {
    row.push_back(r);
    f.push_back(lib.C.row(r));
    x.push_back(lib.x(r));
  }
  size_t size() const { return row.size(); }
  bool continues(const Library& lib, size_t t) const {
    return t > 0 && row[t] >= 0 && row[t - 1] >= 0 && row[t] == row[t - 1] + 1 &&
           lib.seg[static_cast<size_t>(row[t])] == lib.seg[static_cast<size_t>(row[t - 1])];
  }
};
class CapturedSynthesis {
 public:
  CapturedSynthesis(const model::PoseModel& model, const SynthOptions& o) : lib(model), o(o) {
    out_dt = o.frame_time > 0 ? o.frame_time : source_frame_time(model);
    blend_rows = std::max(1, static_cast<int>(std::lround(o.blend_seconds / lib.dt)));
    if (TempoField::possible(model)) tempo.emplace(model);
    // The corridor: the kernel's length scale γ^(−1/2).
    corridor = 1.0 / std::sqrt(std::max(model.gp().gamma(), 1e-12));
  }

  SynthResult run(const std::vector<ResolvedKey>& keys, const std::vector<Polyline>& guide) {
    r.source = Source::Captured;
    r.keys = keys;
    std::vector<Anchor> anchors;
    for (const auto& k : keys) anchors.push_back(anchor_of(lib, k, corridor));
    jumps = jump_lists(lib);
    std::vector<size_t> key_at{0};
    s.push_row(lib, anchors[0].row);
    const int lead = 2 * blend_rows;
    for (size_t k = 0; k + 1 < anchors.size(); ++k) {
      // Two frames of one clip in order: the path between them is the clip's own.
      const int a0 = anchors[k].row, b0 = anchors[k + 1].row;
      Polyline own;
      if (lib.seg[static_cast<size_t>(a0)] == lib.seg[static_cast<size_t>(b0)] && b0 > a0)
        for (int i = a0; i <= b0; ++i) own.push_back(lib.x(i));
      std::vector<double> d = guide_distance(lib, own.empty() ? guide[k] : own);
      std::vector<double> cost(static_cast<size_t>(lib.n));
      for (int i = 0; i < lib.n; ++i) {
        const double off = std::min(d[static_cast<size_t>(i)] / corridor, kGuideCap);
        cost[static_cast<size_t>(i)] = lib.dt * (kTimeWeight + kGuideWeight * off * off);
      }
      const int a = anchors[k].row, b = anchors[k + 1].row;
      std::vector<double> reached;
      std::vector<int> rt = a == b ? std::vector<int>{a} : route(lib, jumps, cost, a, b, lead, &reached);
      if (rt.empty()) {
        // No captured route: a span of GP poses between the two captured
        // frames nearest each other in latent space, one reached from a and
        // one that reaches b.
        std::vector<bool> to_b = reaching(lib, jumps, b);
        double best = kInf;
        int ba = a, bb = b;
        std::vector<int> cand;
        for (int i = 0; i < lib.n; ++i)
          if (to_b[static_cast<size_t>(i)]) cand.push_back(i);
        const size_t stride = std::max<size_t>(1, cand.size() / 2000);
        // The pair nearest in latent space and in pose (the span is f(x) on
        // the line between them: the shorter and the more alike, the better).
        for (size_t c = 0; c < cand.size(); c += stride) {
          auto v = lib.index->nearest(lib.x(cand[c]), 4, [&](int i) { return std::isfinite(reached[static_cast<size_t>(i)]); });
          for (const auto& [dist, i] : v) {
            const double price = dist / corridor + 4.0 * lib.pose_distance(i, cand[c]) / lib.leg;
            if (price < best) {
              best = price;
              ba = i;
              bb = cand[c];
            }
          }
        }
        std::vector<int> first = route(lib, jumps, cost, a, ba, lead), second = route(lib, jumps, cost, bb, b, lead);
        append_rows(first);
        append_bridge(ba, bb);
        s.push_row(lib, bb);
        append_rows(second);
      } else {
        append_rows(rt);
      }
      key_at.push_back(s.size() - 1);
    }
    finish(keys, anchors, key_at);
    return std::move(r);
  }

  SynthResult run_continuation(const ResolvedKey& key, double seconds) {
    r.source = Source::Captured;
    r.keys = {key};
    Anchor an = anchor_of(lib, key, corridor);
    jumps = jump_lists(lib);
    const int want = std::max(2, static_cast<int>(std::lround(seconds / lib.dt)) + 1);
    const int min_left = std::max(blend_rows * 2, static_cast<int>(std::lround(0.5 / lib.dt)));
    int u = an.row;
    s.push_row(lib, u);
    while (static_cast<int>(s.size()) < want) {
      const int left = lib.seg_end[static_cast<size_t>(u)] - u;
      if (left > blend_rows) {
        s.push_row(lib, ++u);
        continue;
      }
      // Near the clip's end: the best jump from here to a frame with at
      // least min_left frames after it (the same phase of another cycle, or
      // another clip); from the frames left, the cheapest.
      double best = kInf;
      int from = -1, to = -1;
      for (int v = u; v <= lib.seg_end[static_cast<size_t>(u)]; ++v)
        for (const Jump& j : jumps[static_cast<size_t>(v)])
          if (lib.seg_end[static_cast<size_t>(j.to)] - j.to >= min_left && j.price < best) {
            best = j.price;
            from = v;
            to = j.to;
          }
      if (to < 0) {
        // Nothing near enough in latent space: the most similar pose anywhere.
        const int due = u;
        double bd = kInf;
        for (int j = 0; j < lib.n; ++j) {
          if (lib.seg_end[static_cast<size_t>(j)] - j < min_left || (lib.seg[static_cast<size_t>(j)] == lib.seg[static_cast<size_t>(due)] && std::abs(j - due) < min_left)) continue;
          const double pd = lib.pose_distance(due, j);
          if (pd < bd) {
            bd = pd;
            to = j;
          }
        }
        from = u;
        if (to < 0) break;  // one short clip: nothing to continue with
      }
      while (u < from) s.push_row(lib, ++u);
      u = to;
      s.push_row(lib, u);
    }
    std::vector<Anchor> anchors{an};
    finish({key}, anchors, {0});
    return std::move(r);
  }

 private:
  Library lib;
  const SynthOptions& o;
  double out_dt = 0, corridor = 1;
  int blend_rows = 1;
  std::optional<TempoField> tempo;
  std::vector<std::vector<Jump>> jumps;
  Stream s;
  SynthResult r;

  void append_rows(const std::vector<int>& rows) {
    // rows.front() is the stream's last row already.
    for (size_t i = 1; i < rows.size(); ++i) s.push_row(lib, rows[i]);
  }

  // GP poses along the straight latent line from row a to row b (neither included).
  void append_bridge(int a, int b) {
    const Eigen::Vector2d xa = lib.x(a), xb = lib.x(b);
    const double step = tempo ? tempo->at(0.5 * (xa + xb)) : std::max((xb - xa).norm() / 10.0, 1e-9);
    // One row per latent step of the clips there, and no faster than a blend
    // of the same pose distance would be.
    const int by_pose = static_cast<int>(std::ceil(lib.pose_distance(a, b) / lib.leg / kBlendSpeed / lib.dt));
    const int n = std::max({2, by_pose, static_cast<int>(std::ceil((xb - xa).norm() / std::max(step, 1e-12)))});
    Eigen::MatrixXd X(n - 1, 2);
    for (int i = 1; i < n; ++i) X.row(i - 1) = (xa + (xb - xa) * (static_cast<double>(i) / n)).transpose();
    Eigen::MatrixXd F;
    lib.model.predict(X, &F, nullptr);
    Eigen::MatrixXd G = lib.features_of(lib.model.encoding().decode(F));
    const int first = static_cast<int>(s.size());
    for (Eigen::Index i = 0; i < G.rows(); ++i) {
      s.row.push_back(-1);
      s.f.push_back(G.row(i));
      s.x.push_back(X.row(i).transpose());
    }
    r.model_spans.push_back({first, static_cast<int>(s.size()) - 1});  // stream rows; mapped to output frames later
  }

  // Members the stages of finish() hand on.
  std::vector<Eigen::RowVectorXd> O;  // the stream after blending
  std::vector<Transition> cuts;       // frame: stream row until output()
  std::vector<double> at;             // stream position of each output frame
  std::vector<double> speed;          // captured seconds per output second there
  std::vector<int> key_frames;
  std::vector<std::pair<double, double>> key_blends;  // stream rows where a key's pose is blended in

  void finish(const std::vector<ResolvedKey>& keys, const std::vector<Anchor>& anchors, const std::vector<size_t>& key_at) {
    inertialize(key_at);
    blend_keys(anchors, key_at);
    retime(key_at);
    output();
    feet_through_blends();
    report(keys, anchors);
  }

  // A blend moves planted feet with the rest of the pose.  While a jump is
  // blended, or a key's pose blended in, each foot the played frames have in
  // contact stays where its contact began (the foot lock of method.md §6.5,
  // its blends in and out); at a key the lock holds the foot where the key
  // has it and leaves the key's pose as it is (FootLockOptions::pinned).
  // Outside the blends the captured feet are left as they are.
  void feet_through_blends() {
    if (lib.figure.legs.empty() || !o.foot_lock) return;
    const int F = r.clip.frame_count();
    motion::FootLockOptions fo;
    // In the blends no foot goes below the floor (a blend can lower one:
    // bandai's walk → kick, 7 cm); played frames stay as captured.
    fo.clamp = true;
    fo.pinned = key_frames;
    std::vector<bool> on(static_cast<size_t>(F), false);
    auto mark = [&](int from, int to) {
      for (int f = std::max(0, from); f <= std::min(F - 1, to); ++f) on[static_cast<size_t>(f)] = true;
    };
    for (const Transition& t : r.transitions) mark(t.frame, t.frame + static_cast<int>(std::ceil(t.blend_seconds / out_dt)));
    for (int f = 0; f < F; ++f)
      for (const auto& [from, to] : key_blends)
        if (at[static_cast<size_t>(f)] >= from && at[static_cast<size_t>(f)] <= to) on[static_cast<size_t>(f)] = true;
    std::vector<std::vector<bool>> contact(lib.figure.legs.size(), std::vector<bool>(static_cast<size_t>(F), false));
    bool any = false;
    for (int f = 0; f < F; ++f) {
      if (!on[static_cast<size_t>(f)]) continue;
      const int row = s.row[std::min(static_cast<size_t>(std::lround(at[static_cast<size_t>(f)])), s.size() - 1)];
      if (row < 0) continue;
      for (size_t l = 0; l < contact.size(); ++l) {
        contact[l][static_cast<size_t>(f)] = lib.contact[l][static_cast<size_t>(row)];
        any = any || contact[l][static_cast<size_t>(f)];
      }
    }
    fo.clamp_frames = on;
    // GP poses (and the blends into and out of them) are left as f(x) has
    // them: clamped, their feet would touch the floor and slide there.
    for (const auto& [a, b] : r.model_spans)
      for (int f = std::max(0, a - blend_rows); f <= std::min(F - 1, b + blend_rows); ++f)
        fo.clamp_frames[static_cast<size_t>(f)] = false;
    // A blend between frames that stand on a lower floor than the library's
    // (the jump-down sample ends 23 cm below where it starts) is left there:
    // raising it would slide and pop the feet.
    auto lowest = [&](int f) {
      motion::WorldPose pose;
      motion::forward_kinematics(r.clip.skeleton, r.clip.frames.row(f).data(), pose);
      return motion::lowest_foot_point(pose.position, lib.figure);
    };
    const double tolerance = 1.0 / lib.figure.cm_per_unit;
    for (int f = 0; f < F;) {
      if (!on[static_cast<size_t>(f)]) {
        ++f;
        continue;
      }
      int e = f;
      while (e + 1 < F && on[static_cast<size_t>(e + 1)]) ++e;
      const bool lower = (f > 0 && lowest(f - 1) < lib.floor - tolerance) || (e + 1 < F && lowest(e + 1) < lib.floor - tolerance);
      if (lower)
        for (int g = f; g <= e; ++g) fo.clamp_frames[static_cast<size_t>(g)] = false;
      f = e + 1;
    }
    if (!any && std::find(on.begin(), on.end(), true) == on.end()) return;
    r.lock = motion::apply_foot_lock(r.clip, lib.figure, lib.floor, contact, fo);
    r.foot_lock = true;
  }

  void inertialize(const std::vector<size_t>& key_at) {
    const size_t T = s.size();
    const Eigen::Index D = lib.C.cols();
    // 1. Inertialization (eq. (C2)) at every cut.
    O = s.f;
    Eigen::RowVectorXd x0 = Eigen::RowVectorXd::Zero(D), v0 = Eigen::RowVectorXd::Zero(D);
    size_t t0 = 0;
    int n = 0;
    for (size_t t = 1; t < T; ++t) {
      if (!s.continues(lib, t) && !(s.row[t] < 0 && s.row[t - 1] < 0)) {
        // The output as it was going: extrapolated from its last two rows.
        const Eigen::RowVectorXd last = O[t - 1], before = t >= 2 ? O[t - 2] : O[t - 1];
        const Eigen::RowVectorXd vel_src = t + 1 < T && (s.continues(lib, t + 1) || (s.row[t] < 0 && s.row[t + 1] < 0))
                                               ? Eigen::RowVectorXd(s.f[t + 1] - s.f[t])
                                               : Eigen::RowVectorXd::Zero(D);
        x0 = last + (last - before) - s.f[t];
        v0 = (last - before) - vel_src;
        size_t next_key = T;
        for (size_t k : key_at)
          if (k >= t) {
            next_key = k;
            break;
          }
        // The blend time, longer for a larger offset (its mean joint
        // distance at kBlendSpeed), never past the next key.
        const double pd = s.row[t - 1] >= 0 && s.row[t] >= 0
                              ? lib.pose_distance(s.row[t - 1] + (lib.has_next(s.row[t - 1]) ? 1 : 0), s.row[t])
                              : 0.0;
        const int want = std::max(blend_rows, static_cast<int>(std::ceil(pd / lib.leg / kBlendSpeed / lib.dt)));
        n = static_cast<int>(std::min<size_t>(static_cast<size_t>(want), next_key - t));
        // No overshoot beyond twice the offset itself.
        for (Eigen::Index c = 0; c < D; ++c) {
          const double lim = 2.0 * std::abs(x0[c]) / std::max(n, 1);
          v0[c] = std::clamp(v0[c], -lim, lim);
        }
        t0 = t;
        Transition tr;
        tr.frame = static_cast<int>(t);
        tr.from = s.row[t - 1] >= 0 ? lib.name(s.row[t - 1]) : "model";
        tr.to = s.row[t] >= 0 ? lib.name(s.row[t]) : "model";
        tr.pose_cm = pd * lib.figure.cm_per_unit;
        tr.blend_seconds = n * lib.dt;
        cuts.push_back(tr);
      }
      if (n > 0 && t - t0 < static_cast<size_t>(n)) {
        const double u = static_cast<double>(t - t0) / n;
        O[t] = s.f[t] + x0 * p0(u) + v0 * (n * p1(u));
      } else {
        O[t] = s.f[t];
      }
    }
  }

  void blend_keys(const std::vector<Anchor>& anchors, const std::vector<size_t>& key_at) {
    const size_t T = s.size();
    const Eigen::Index D = lib.C.cols();
    // 2. Keys whose pose is not a captured frame: blended in and out.
    for (size_t k = 0; k < anchors.size(); ++k) {
      if (anchors[k].exact) continue;
      const size_t tk = key_at[k];
      // The pose only: not the root's velocities, nor its height (the model's
      // f(x) stands on the unlevelled floor of its clips, §6.8 "One floor").
      Eigen::RowVectorXd delta = anchors[k].target - O[tk];
      for (Eigen::Index c = 0; c < D; ++c)
        if (lib.velocity[static_cast<size_t>(c)] || c == lib.height_col) delta[c] = 0;
      size_t room = static_cast<size_t>(2 * blend_rows);
      if (k > 0) room = std::min(room, tk - key_at[k - 1]);
      if (k + 1 < key_at.size()) room = std::min(room, key_at[k + 1] - tk);
      const int w = std::max<int>(1, static_cast<int>(room));
      key_blends.push_back({static_cast<double>(tk) - w, static_cast<double>(tk) + w});
      for (int d = -w + 1; d < w; ++d) {
        const long t = static_cast<long>(tk) + d;
        if (t < 0 || t >= static_cast<long>(T)) continue;
        O[static_cast<size_t>(t)] += delta * p0(std::abs(static_cast<double>(d)) / w);
      }
    }
  }

  void retime(const std::vector<size_t>& key_at) {
    const size_t T = s.size();
    // 3. Timing: each segment as captured, or warped evenly to the time asked;
    // then resampled at the output frame time.
    std::vector<double> seg_rows, seg_out;
    for (size_t k = 0; k + 1 < key_at.size(); ++k) {
      const double captured = static_cast<double>(key_at[k + 1] - key_at[k]) * lib.dt;
      double asked = captured;
      if (!uses_data_tempo(o)) {
        if (!o.segment_seconds.empty()) asked = o.segment_seconds[o.segment_seconds.size() == 1 ? 0 : k];
        else if (o.duration > 0) {
          const double total = static_cast<double>(key_at.back() - key_at.front()) * lib.dt;
          asked = total > 0 ? o.duration * captured / total : o.duration / static_cast<double>(key_at.size() - 1);
        } else asked = o.frames_per_segment * out_dt;
      }
      const double frames = std::max(1.0, std::round(asked / out_dt));
      if (frames > 100000) fail("{:.4g} s at {:.4g} s per frame is too many frames", asked, out_dt);
      seg_rows.push_back(static_cast<double>(key_at[k + 1] - key_at[k]));
      seg_out.push_back(frames);
    }
    if (key_at.size() == 1) {  // a continuation: as captured
      seg_rows.push_back(static_cast<double>(T - 1));
      seg_out.push_back(std::max(1.0, std::round(static_cast<double>(T - 1) * lib.dt / out_dt)));
    }
    key_frames = {0};
    at.push_back(static_cast<double>(key_at.front()));
    speed.push_back(seg_out.empty() ? 1.0 : seg_rows[0] * lib.dt / (seg_out[0] * out_dt));
    double base = static_cast<double>(key_at.front());
    for (size_t k = 0; k < seg_out.size(); ++k) {
      const double sp = seg_rows[k] * lib.dt / (seg_out[k] * out_dt);
      for (int f = 1; f <= static_cast<int>(seg_out[k]); ++f) {
        at.push_back(base + seg_rows[k] * f / seg_out[k]);
        speed.push_back(sp);
      }
      base += seg_rows[k];
      key_frames.push_back(static_cast<int>(at.size()) - 1);
      r.segment_seconds.push_back(seg_out[k] * out_dt);
      r.segment_asked_seconds.push_back(seg_out[k] * out_dt);
      r.segment_need_seconds.push_back(seg_rows[k] * lib.dt);
      r.slowed.push_back(false);
    }
    if (key_at.size() == 1) key_frames.resize(1);
  }

  void output() {
    const size_t T = s.size();
    const Eigen::Index D = lib.C.cols();
    const Eigen::Index F = static_cast<Eigen::Index>(at.size());
    Eigen::MatrixXd out(F, D), path(F, 2);
    for (Eigen::Index f = 0; f < F; ++f) {
      const double p = at[static_cast<size_t>(f)];
      const size_t i = std::min(static_cast<size_t>(std::floor(p)), T - 1), j = std::min(i + 1, T - 1);
      const double w = p - static_cast<double>(i);
      out.row(f) = (1 - w) * O[i] + w * O[j];
      path.row(f) = ((1 - w) * s.x[i] + w * s.x[j]).transpose();
      for (Eigen::Index c = 0; c < D; ++c)
        if (lib.velocity[static_cast<size_t>(c)]) out(f, c) *= speed[static_cast<size_t>(f)] * out_dt / lib.dt;
    }
    auto frame_of = [&](size_t stream) {
      auto it = std::lower_bound(at.begin(), at.end(), static_cast<double>(stream) - 1e-9);
      return static_cast<int>(std::min<size_t>(static_cast<size_t>(it - at.begin()), at.size() - 1));
    };
    for (Transition tr : cuts) {
      tr.frame = frame_of(static_cast<size_t>(tr.frame));
      r.transitions.push_back(tr);
    }
    for (auto& span : r.model_spans) span = {frame_of(static_cast<size_t>(span.first)), frame_of(static_cast<size_t>(span.second))};
    r.clip.name = "synth";
    r.clip.skeleton = lib.model.skeleton();
    r.clip.frame_time = out_dt;
    r.clip.frames = lib.enc.decode(out, o.start);
    r.path = path;
    r.height = lib.model.height(path);
    r.mean_height = r.height.mean();
    r.straight_mean_height = r.mean_height;
    r.key_frames = key_frames;
    r.latent_length = 0;
    for (Eigen::Index f = 1; f < F; ++f) r.latent_length += (path.row(f) - path.row(f - 1)).norm();
    r.tempo = F > 1 ? r.latent_length / static_cast<double>(F - 1) : 0.0;
  }

  void report(const std::vector<ResolvedKey>& keys, const std::vector<Anchor>& anchors) {
    r.key_change.assign(keys.size(), 0.0);
    r.key_locked.assign(keys.size(), false);
    const int J = lib.fk.joint_count();
    for (size_t k = 0; k < keys.size(); ++k) {
      Eigen::MatrixX3d got = motion::normalized_positions(lib.cap.skeleton, r.clip.frames.row(key_frames[k]).data(), false);
      Eigen::MatrixX3d want = motion::normalized_positions(lib.cap.skeleton, anchors[k].target_channels.row(0).data(), false);
      double e = 0;
      for (int j = 0; j < J; ++j) e = std::max(e, (got.row(j) - want.row(j)).norm());
      r.key_error_cm.push_back(e * lib.figure.cm_per_unit);
      r.key_reached.push_back(anchors[k].reached);
      r.key_approximate.push_back(anchors[k].approximate || !anchors[k].exact);
    }
    for (size_t k = 0; k + 1 < keys.size(); ++k) {
      const int a = anchors[k].row, b = anchors[k + 1].row;
      const bool same = anchors[k].exact && anchors[k + 1].exact && lib.seg[static_cast<size_t>(a)] == lib.seg[static_cast<size_t>(b)] && b > a;
      r.segment_captured_seconds.push_back(same ? (b - a) * lib.dt : std::numeric_limits<double>::quiet_NaN());
    }
    const std::vector<int> along = clips_along(lib.model, r.path);
    r.metrics = motion::compare_motion(r.clip, pick_clips(lib.clips, along));
    for (int c : along) r.reference_clips.push_back(lib.model.segments()[static_cast<size_t>(c)].name);
  }
};

}  // namespace

SynthResult synthesize_captured(const model::PoseModel& model, const std::vector<ResolvedKey>& keys,
                                const SynthOptions& options, const std::vector<Polyline>& guide) {
  return CapturedSynthesis(model, options).run(keys, guide);
}

SynthResult continue_captured(const model::PoseModel& model, const ResolvedKey& key, double seconds,
                              const SynthOptions& options) {
  if (!(seconds > 0) || !std::isfinite(seconds)) fail("the continuation needs a positive number of seconds (got {})", seconds);
  if (seconds / model.frame_time() > 1e6) fail("{:.4g} s is too long to continue (at most a million frames)", seconds);
  return CapturedSynthesis(model, options).run_continuation(key, seconds);
}

}  // namespace posemap::synth::detail
