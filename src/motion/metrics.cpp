#include "motion/metrics.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "base/error.h"
#include "motion/fk.h"

namespace posemap::motion {
namespace {

constexpr double kContactHeight = 0.1;  // × leg length
constexpr double kContactSpeed = 2.0;   // leg lengths per second
constexpr double kCmPerLegUnit = 170.0 * 0.491;
constexpr double kContactCm = 3.0;        // the "height" rules: lowest point under 3 cm
constexpr double kContactCmPerS = 50.0;   // "height+speed": and slower than 50 cm/s
constexpr double kFlightCm = 5.0;         // levitation: both feet over 5 cm
constexpr double kStraightKneeDeg = 178.0;

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  auto k = static_cast<size_t>(std::clamp(p * static_cast<double>(v.size() - 1), 0.0, static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}
double mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}
double share(int part, int whole) { return whole > 0 ? static_cast<double>(part) / whole : 0.0; }

Eigen::Vector3d ground(const Eigen::Vector3d& v, int up) {
  Eigen::Vector3d g = v;
  g[up] = 0;
  return g;
}

// Samples of the quality figures (metrics.h), pooled over tracks.
struct Quality {
  std::vector<double> fastest, slide_h, slide_hs;
  int frames = 0, straight = 0;
  double flight = 0, travel = 0, duration = 0;
};

void add_quality(const Track& t, const Figure& fig, double floor, Quality& q) {
  const int n = t.frames(), up = fig.up_axis;
  const double dt = t.frame_time;
  const auto fastest = fastest_joint_speeds(t);
  q.fastest.insert(q.fastest.end(), fastest.begin(), fastest.end());
  q.frames += n;
  const auto root = static_cast<size_t>(fig.root);
  for (int f = 0; f + 1 < n; ++f)
    q.travel += ground(t.position[static_cast<size_t>(f + 1)][root] - t.position[static_cast<size_t>(f)][root], up).norm();
  q.duration += std::max(n - 1, 0) * dt;
  if (fig.legs.empty()) return;
  const double cm = fig.cm_per_unit;  // file units to cm
  auto at = [&](int f, int j) -> const Eigen::Vector3d& { return t.position[static_cast<size_t>(f)][static_cast<size_t>(j)]; };
  std::vector<bool> airborne(static_cast<size_t>(n), true), straight(static_cast<size_t>(n), false);
  for (const LegChain& leg : fig.legs) {
    std::vector<int> low(static_cast<size_t>(n));
    std::vector<bool> in_h(static_cast<size_t>(n)), in_hs(static_cast<size_t>(n));
    for (int f = 0; f < n; ++f) {
      const auto fi = static_cast<size_t>(f);
      int j0 = leg.foot.front();
      for (int j : leg.foot)
        if (at(f, j)[up] < at(f, j0)[up]) j0 = j;
      low[fi] = j0;
      const double h = (at(f, j0)[up] - floor) * cm;
      const int a = std::max(f - 1, 0), b = std::min(f + 1, n - 1);
      const double v = b > a ? ground(at(b, j0) - at(a, j0), up).norm() * cm / ((b - a) * dt) : 0.0;
      in_h[fi] = h < kContactCm;
      in_hs[fi] = in_h[fi] && v < kContactCmPerS;
      if (!(h > kFlightCm)) airborne[fi] = false;
      const Eigen::Vector3d thigh = at(f, leg.hip) - at(f, leg.knee), shin = at(f, leg.ankle) - at(f, leg.knee);
      const double angle = std::atan2(thigh.cross(shin).norm(), thigh.dot(shin)) * 180.0 / M_PI;
      if (thigh.norm() > 0 && shin.norm() > 0 && angle >= kStraightKneeDeg) straight[fi] = true;
    }
    for (int f = 0; f + 1 < n; ++f) {
      const auto fi = static_cast<size_t>(f);
      const double slide = ground(at(f + 1, low[fi]) - at(f, low[fi]), up).norm() / dt;
      if (in_h[fi] && in_h[fi + 1]) q.slide_h.push_back(slide);
      if (in_hs[fi] && in_hs[fi + 1]) q.slide_hs.push_back(slide);
    }
  }
  int run = 0, longest = 0;
  for (int f = 0; f < n; ++f) longest = std::max(longest, run = airborne[static_cast<size_t>(f)] ? run + 1 : 0);
  q.flight = std::max(q.flight, longest * dt);
  q.straight += static_cast<int>(std::count(straight.begin(), straight.end(), true));
}

int count_over(const std::vector<double>& v, double at) {
  return static_cast<int>(std::count_if(v.begin(), v.end(), [&](double x) { return x > at; }));
}

void set_quality(const Quality& q, MotionMetrics& m) {
  m.fastest_speed_max = q.fastest.empty() ? 0.0 : *std::max_element(q.fastest.begin(), q.fastest.end());
  m.fastest_speed_p99 = percentile(q.fastest, 0.99);
  m.steps = static_cast<int>(q.fastest.size());
  m.pop_threshold = pop_threshold(q.fastest);
  m.pops = count_over(q.fastest, m.pop_threshold);
  m.pop_share = share(m.pops, m.steps);
  m.straight_knee_share = share(q.straight, q.frames);
  m.slide_height_mean = mean(q.slide_h), m.slide_height_p95 = percentile(q.slide_h, 0.95);
  m.slide_height_speed_mean = mean(q.slide_hs), m.slide_height_speed_p95 = percentile(q.slide_hs, 0.95);
  m.levitation_max = q.flight;
  m.root_travel = q.travel;
  m.root_travel_speed = q.duration > 0 ? q.travel / q.duration : 0.0;
}

}  // namespace

std::vector<double> fastest_joint_speeds(const Track& t) {
  std::vector<double> v;
  for (size_t f = 0; f + 1 < t.position.size(); ++f) {
    const auto &p = t.position[f], &q = t.position[f + 1];
    double best = 0;
    for (size_t j = 0; j < p.size(); ++j) best = std::max(best, (q[j] - p[j]).norm());
    v.push_back(best / t.frame_time);
  }
  return v;
}

double pop_threshold(const std::vector<double>& speeds) {
  if (speeds.empty()) return 0.0;
  // Nearest rank: the ceil(0.999 n)-th smallest, in integers.
  const size_t n = speeds.size(), rank = std::max<size_t>((999 * n + 999) / 1000, 1);
  std::vector<double> v = speeds;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(rank - 1), v.end());
  return v[rank - 1];
}

double root_heading(const Eigen::Matrix3d& r, int up) {
  const int a = (up + 1) % 3, b = (up + 2) % 3;
  const Eigen::Vector3d va = r.col(a), vb = r.col(b);
  if (std::hypot(va[a], va[b]) >= 1e-6) return std::atan2(va[b], va[a]);
  return std::atan2(vb[b], vb[a]) - M_PI / 2;
}

double key_pose_error(const Clip& ca, int fa, const Clip& cb, int fb, const Figure& fig) {
  if (ca.skeleton.joints.size() != cb.skeleton.joints.size() || ca.skeleton.channel_count != cb.skeleton.channel_count)
    fail("key pose error: '{}' and '{}' are not on one skeleton", ca.name, cb.name);
  if (fa < 0 || fa >= ca.frame_count() || fb < 0 || fb >= cb.frame_count())
    fail("key pose error: frame {} of '{}' or {} of '{}' is out of range", fa, ca.name, fb, cb.name);
  WorldPose pa, pb;
  forward_kinematics(ca.skeleton, ca.frames.row(fa).data(), pa);
  forward_kinematics(cb.skeleton, cb.frames.row(fb).data(), pb);
  const auto root = static_cast<size_t>(fig.root);
  const double turn = root_heading(pa.rotation[root], fig.up_axis) - root_heading(pb.rotation[root], fig.up_axis);
  const Eigen::Matrix3d r = Eigen::AngleAxisd(turn, Eigen::Vector3d::Unit(fig.up_axis)).toRotationMatrix();
  double worst = 0;
  for (auto k : ca.skeleton.subtree(fig.root))
    worst = std::max(worst, ((pa.position[static_cast<size_t>(k)] - pa.position[root]) -
                             r * (pb.position[static_cast<size_t>(k)] - pb.position[root]))
                                .norm());
  return worst;
}

Figure analyse_figure(const std::vector<const Clip*>& clips) {
  if (clips.empty() || clips.front()->frame_count() == 0) fail("motion metrics need a clip with frames");
  const Skeleton& s = clips.front()->skeleton;
  Figure fig;
  // The root: the first joint whose channels move ...
  fig.root = 0;
  for (size_t j = 0; j < s.joints.size(); ++j) {
    const Joint& jt = s.joints[j];
    bool moves = false;
    for (const Clip* c : clips)
      for (size_t k = 0; k < jt.channels.size() && !moves; ++k) {
        auto col = c->frames.col(jt.first_channel + static_cast<int>(k));
        moves = col.maxCoeff() - col.minCoeff() > 1e-9;
      }
    if (moves) {
      fig.root = static_cast<int>(j);
      break;
    }
  }
  // Then down while the root has one child (besides End Sites) whose
  // position channels move too, as the encoding and retargeting pick the
  // joint that carries the travel: in Bandai's dash and run clips
  // joint_Root carries it and Hips sways below, in the others Hips carries
  // it all; stopping at joint_Root made Hips a "bone" 92 to 240 cm long and
  // the leg chains start above the hips.
  auto position_moves = [&](const Joint& jt) {
    for (const Clip* c : clips)
      for (size_t k = 0; k < jt.channels.size(); ++k) {
        if (!is_position(jt.channels[k])) continue;
        auto col = c->frames.col(jt.first_channel + static_cast<int>(k));
        if (col.maxCoeff() - col.minCoeff() > 1e-9) return true;
      }
    return false;
  };
  for (int only = s.only_child(fig.root); only >= 0 && position_moves(s.joints[static_cast<size_t>(only)]);
       only = s.only_child(fig.root))
    fig.root = only;
  // Up axis and mean joint heights.
  const std::vector<int> body = s.subtree(fig.root);
  Eigen::Vector3d extent = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> rel(s.joints.size(), Eigen::Vector3d::Zero());
  WorldPose pose;
  int n = 0;
  for (const Clip* c : clips) {
    int step = std::max(1, c->frame_count() / 200);
    for (int f = 0; f < c->frame_count(); f += step, ++n) {
      forward_kinematics(s, c->frames.row(f).data(), pose);
      Eigen::Vector3d lo = pose.position[static_cast<size_t>(fig.root)], hi = lo;
      for (int j : body) {
        lo = lo.cwiseMin(pose.position[static_cast<size_t>(j)]);
        hi = hi.cwiseMax(pose.position[static_cast<size_t>(j)]);
      }
      extent += hi - lo;
      for (size_t j = 0; j < s.joints.size(); ++j)
        rel[j] += pose.position[j] - pose.position[static_cast<size_t>(fig.root)];
    }
  }
  Eigen::Index up = 1;
  extent.maxCoeff(&up);
  fig.up_axis = static_cast<int>(up);
  // The two lowest End Sites on distinct chains below the root.
  std::vector<int> ends;
  for (int j : body)
    if (s.joints[static_cast<size_t>(j)].end_site) ends.push_back(j);
  std::sort(ends.begin(), ends.end(), [&](int a, int b) {
    return rel[static_cast<size_t>(a)][fig.up_axis] < rel[static_cast<size_t>(b)][fig.up_axis];
  });
  auto len = [&](int j) { return s.joints[static_cast<size_t>(j)].offset.norm(); };
  for (int e : ends) {
    if (fig.legs.size() == 2) break;
    // Up the chain: ankle = c[i], knee = its parent, hip = the knee's parent,
    // where offset(ankle) + offset(knee) is largest (the first 5 steps).
    std::vector<int> chain;
    for (int a = e; a >= 0 && a != fig.root && chain.size() < 7; a = s.joints[static_cast<size_t>(a)].parent)
      chain.push_back(a);
    LegChain best;
    double best_len = 0;
    for (size_t i = 1; i + 2 < chain.size() + 1 && i < 5; ++i) {
      int ankle = chain[i];
      int knee = s.joints[static_cast<size_t>(ankle)].parent;
      if (knee < 0 || knee == fig.root) continue;
      int hip = s.joints[static_cast<size_t>(knee)].parent;
      if (hip < 0) continue;
      double l = len(ankle) + len(knee);
      if (l > best_len && len(ankle) > 0 && len(knee) > 0) {
        best_len = l;
        best = {hip, knee, ankle, s.subtree(ankle)};
      }
    }
    if (best.ankle < 0) continue;
    bool shared = false;
    for (const auto& l : fig.legs) shared |= l.ankle == best.ankle || l.knee == best.knee || l.hip == best.hip;
    if (!shared) fig.legs.push_back(best);
  }
  if (fig.legs.size() != 2) fig.legs.clear();
  if (!fig.legs.empty()) {
    for (const auto& l : fig.legs) fig.leg_length += 0.5 * (len(l.ankle) + len(l.knee));
    fig.cm_per_unit = kCmPerLegUnit / fig.leg_length;
  } else {
    fig.leg_length = 0.5 * skeleton_size(s);
    fig.cm_per_unit = 1.0;
  }
  return fig;
}

Track make_track(const Clip& clip, int root) {
  Track t;
  t.frame_time = clip.frame_time;
  t.position.resize(static_cast<size_t>(clip.frame_count()));
  t.root_rotation.resize(static_cast<size_t>(clip.frame_count()));
  WorldPose pose;
  for (int f = 0; f < clip.frame_count(); ++f) {
    forward_kinematics(clip.skeleton, clip.frames.row(f).data(), pose);
    t.position[static_cast<size_t>(f)] = pose.position;
    t.root_rotation[static_cast<size_t>(f)] = pose.rotation[static_cast<size_t>(root)];
  }
  return t;
}

Track resample_track(const Track& t, double frame_time) {
  if (!(frame_time > 0)) fail("resampling needs a positive frame time (got {})", frame_time);
  if (t.frames() < 2 || std::abs(frame_time - t.frame_time) < 1e-12 * t.frame_time) {
    Track c = t;
    c.frame_time = frame_time;
    return c;
  }
  Track r;
  r.frame_time = frame_time;
  double duration = (t.frames() - 1) * t.frame_time;
  int n = static_cast<int>(std::floor(duration / frame_time + 1e-9)) + 1;
  for (int i = 0; i < n; ++i) {
    double u = i * frame_time / t.frame_time;
    int a = std::min(static_cast<int>(std::floor(u)), t.frames() - 2);
    double w = std::clamp(u - a, 0.0, 1.0);
    const auto& pa = t.position[static_cast<size_t>(a)];
    const auto& pb = t.position[static_cast<size_t>(a + 1)];
    std::vector<Eigen::Vector3d> p(pa.size());
    for (size_t j = 0; j < pa.size(); ++j) p[j] = (1 - w) * pa[j] + w * pb[j];
    r.position.push_back(std::move(p));
    Eigen::Quaterniond qa(t.root_rotation[static_cast<size_t>(a)]), qb(t.root_rotation[static_cast<size_t>(a + 1)]);
    r.root_rotation.push_back(qa.slerp(w, qb).toRotationMatrix());
  }
  return r;
}

double lowest_foot_point(const Track& t, const Figure& fig) {
  double lo = std::numeric_limits<double>::infinity();
  for (const auto& p : t.position) lo = std::min(lo, lowest_foot_point(p, fig));
  return lo;
}

std::vector<std::vector<bool>> detect_contacts(const Track& t, const Figure& fig, double floor) {
  std::vector<std::vector<bool>> c(fig.legs.size(), std::vector<bool>(static_cast<size_t>(t.frames()), false));
  const double hmax = kContactHeight * fig.leg_length, vmax = kContactSpeed * fig.leg_length;
  for (size_t l = 0; l < fig.legs.size(); ++l)
    for (int f = 0; f < t.frames(); ++f) {
      int a = std::max(f - 1, 0), b = std::min(f + 1, t.frames() - 1);
      double low = std::numeric_limits<double>::infinity(), slow = low;
      for (int j : fig.legs[l].foot) {
        const auto& pf = t.position[static_cast<size_t>(f)][static_cast<size_t>(j)];
        low = std::min(low, pf[fig.up_axis] - floor);
        if (b > a) {
          Eigen::Vector3d d = t.position[static_cast<size_t>(b)][static_cast<size_t>(j)] -
                              t.position[static_cast<size_t>(a)][static_cast<size_t>(j)];
          slow = std::min(slow, ground(d, fig.up_axis).norm() / ((b - a) * t.frame_time));
        } else {
          slow = 0;
        }
      }
      c[l][static_cast<size_t>(f)] = low < hmax && slow < vmax;
    }
  return c;
}

std::vector<double> bone_lengths(const std::vector<Track>& tracks, int joints, const Skeleton& s) {
  std::vector<double> out(static_cast<size_t>(joints), 0.0);
  for (int j = 0; j < joints; ++j) {
    int p = s.joints[static_cast<size_t>(j)].parent;
    if (p < 0) continue;
    std::vector<double> v;
    for (const auto& t : tracks)
      for (int f = 0; f < t.frames(); f += std::max(1, t.frames() / 100))
        v.push_back((t.position[static_cast<size_t>(f)][static_cast<size_t>(j)] -
                     t.position[static_cast<size_t>(f)][static_cast<size_t>(p)])
                        .norm());
    out[static_cast<size_t>(j)] = percentile(v, 0.5);
  }
  return out;
}

MotionMetrics measure_tracks(const std::vector<Track>& tracks, const Skeleton& s, const Figure& fig, double floor,
                             const std::vector<double>& rest) {
  return measure_tracks(tracks, s, fig, std::vector<double>(tracks.size(), floor), rest);
}

MotionMetrics measure_tracks(const std::vector<Track>& tracks, const Skeleton& s, const Figure& fig,
                             const std::vector<double>& floors, const std::vector<double>& rest) {
  if (floors.size() != tracks.size()) fail("internal: {} floors for {} tracks", floors.size(), tracks.size());
  MotionMetrics m;
  Quality quality;
  std::vector<double> speed, jerk, slide;
  std::vector<double> contact(fig.legs.size(), 0.0);
  int frames = 0;
  const size_t nj = s.joints.size();
  // Bones below the root only: the root's own translation is motion (Bandai:
  // joint_Root stays at the origin while Hips travels).
  std::vector<bool> bone(nj, false);
  for (int j : s.subtree(fig.root))
    if (j != fig.root) bone[static_cast<size_t>(j)] = true;
  for (size_t ti = 0; ti < tracks.size(); ++ti) {
    const Track& t = tracks[ti];
    const double floor = floors[ti];
    const double dt = t.frame_time;
    m.frame_time = dt;
    frames += t.frames();
    for (int f = 0; f < t.frames(); ++f) {
      const auto& p = t.position[static_cast<size_t>(f)];
      for (size_t j = 0; j < nj; ++j) {
        int par = s.joints[j].parent;
        if (par >= 0 && bone[j] && j < rest.size())
          m.bone_drift_max = std::max(m.bone_drift_max, std::abs((p[j] - p[static_cast<size_t>(par)]).norm() - rest[j]));
      }
      for (const auto& l : fig.legs)
        for (int j : l.foot) m.penetration_max = std::max(m.penetration_max, floor - p[static_cast<size_t>(j)][fig.up_axis]);
      if (f + 1 < t.frames()) {
        const auto& q = t.position[static_cast<size_t>(f + 1)];
        for (size_t j = 0; j < nj; ++j) speed.push_back((q[j] - p[j]).norm() / dt);
        Eigen::AngleAxisd turn(t.root_rotation[static_cast<size_t>(f)].transpose() * t.root_rotation[static_cast<size_t>(f + 1)]);
        m.root_turn_max = std::max(m.root_turn_max, std::abs(turn.angle()) * 180.0 / M_PI);
      }
      if (f + 3 < t.frames()) {
        const auto& q1 = t.position[static_cast<size_t>(f + 1)];
        const auto& q2 = t.position[static_cast<size_t>(f + 2)];
        const auto& q3 = t.position[static_cast<size_t>(f + 3)];
        for (size_t j = 0; j < nj; ++j) jerk.push_back((q3[j] - 3 * q2[j] + 3 * q1[j] - p[j]).norm() / (dt * dt * dt));
      }
    }
    auto c = detect_contacts(t, fig, floor);
    std::vector<bool> any(static_cast<size_t>(t.frames()), false);
    for (size_t l = 0; l < c.size(); ++l)
      for (int f = 0; f < t.frames(); ++f) {
        if (!c[l][static_cast<size_t>(f)]) continue;
        contact[l] += 1;
        any[static_cast<size_t>(f)] = true;
        if (f + 1 < t.frames() && c[l][static_cast<size_t>(f + 1)]) {
          double v = std::numeric_limits<double>::infinity();
          for (int j : fig.legs[l].foot)
            v = std::min(v, ground(t.position[static_cast<size_t>(f + 1)][static_cast<size_t>(j)] -
                                       t.position[static_cast<size_t>(f)][static_cast<size_t>(j)],
                                   fig.up_axis)
                                    .norm() /
                                dt);
          slide.push_back(v);
        }
      }
    m.contact_frames += static_cast<int>(std::count(any.begin(), any.end(), true));
    add_quality(t, fig, floor, quality);
  }
  set_quality(quality, m);
  m.frames = frames;
  m.joint_speed_max = speed.empty() ? 0.0 : *std::max_element(speed.begin(), speed.end());
  m.joint_speed_p99 = percentile(speed, 0.99);
  m.root_turn_rate_max = m.frame_time > 0 ? m.root_turn_max / m.frame_time : 0.0;
  for (double& c : contact) c = frames > 0 ? c / frames : 0.0;
  m.contact_fraction = contact;
  m.slide_mean = mean(slide);
  m.slide_p95 = percentile(slide, 0.95);
  m.jerk_mean = mean(jerk);
  m.jerk_p99 = percentile(jerk, 0.99);
  return m;
}

MetricsReport compare_motion(const Clip& clip, const std::vector<Clip>& refs, const MetricsOptions& o) {
  for (const Clip& r : refs)
    if (r.skeleton.joints.size() != clip.skeleton.joints.size() || r.skeleton.channel_count != clip.skeleton.channel_count)
      fail("reference '{}' is not on the clip's skeleton ({} joints / {} channels against {} / {})", r.source_path.empty() ? r.name : r.source_path,
           r.skeleton.joints.size(), r.skeleton.channel_count, clip.skeleton.joints.size(), clip.skeleton.channel_count);
  if (clip.frame_count() == 0) fail("clip '{}' has no frames", clip.name);
  MetricsReport rep;
  std::vector<const Clip*> basis;
  for (const Clip& r : refs) basis.push_back(&r);
  if (basis.empty()) basis.push_back(&clip);
  rep.figure = analyse_figure(basis);
  std::vector<Track> ref_tracks, ref_native;
  for (const Clip& r : refs) {
    ref_native.push_back(make_track(r, rep.figure.root));
    ref_tracks.push_back(resample_track(ref_native.back(), clip.frame_time));
  }
  Track t = make_track(clip, rep.figure.root);
  // Each reference stands on its own floor: clips of a library can be
  // captured over floors centimetres apart (CMU 01_14's is 7 cm below 02_01's),
  // and one floor for all would lose the contacts of every clip above the
  // lowest.  The clip's floor is its own lowest foot point, but never below
  // the lowest reference floor (so what sinks below every capture shows as
  // penetration).
  auto finite_or_zero = [](double v) { return std::isfinite(v) ? v : 0.0; };
  for (const Track& r : ref_native)
    rep.reference_floors.push_back(o.floor ? *o.floor : finite_or_zero(lowest_foot_point(r, rep.figure)));
  if (o.floor) {
    rep.floor = *o.floor;
  } else {
    rep.floor = finite_or_zero(lowest_foot_point(t, rep.figure));
    if (!rep.reference_floors.empty())
      rep.floor = std::max(rep.floor, *std::min_element(rep.reference_floors.begin(), rep.reference_floors.end()));
  }
  std::vector<double> rest = bone_lengths(ref_native.empty() ? std::vector<Track>{t} : ref_native,
                                          static_cast<int>(clip.skeleton.joints.size()), clip.skeleton);
  rep.clip = measure_tracks({t}, clip.skeleton, rep.figure, rep.floor, rest);
  if (!ref_tracks.empty()) {
    rep.reference = measure_tracks(ref_tracks, clip.skeleton, rep.figure, rep.reference_floors, rest);
    // Pops: the clip's steps over the references' threshold.
    rep.clip.pop_threshold = rep.reference->pop_threshold;
    rep.clip.pops = count_over(fastest_joint_speeds(t), rep.clip.pop_threshold);
    rep.clip.pop_share = share(rep.clip.pops, rep.clip.steps);
  }
  return rep;
}

namespace {

struct Row {
  const char* key;
  const char* label;
  double MotionMetrics::*field;
  bool length;  // in file units (gets a cm column)
  const char* unit;
};
const Row kRows[] = {
    {"joint_speed_max", "joint speed, max", &MotionMetrics::joint_speed_max, true, "/s"},
    {"joint_speed_p99", "joint speed, p99", &MotionMetrics::joint_speed_p99, true, "/s"},
    {"fastest_speed_max", "fastest joint per step, max", &MotionMetrics::fastest_speed_max, true, "/s"},
    {"fastest_speed_p99", "fastest joint per step, p99", &MotionMetrics::fastest_speed_p99, true, "/s"},
    {"pop_share", "pops, share of steps", &MotionMetrics::pop_share, false, ""},
    {"root_turn_max", "root turn per frame, max", &MotionMetrics::root_turn_max, false, "deg"},
    {"root_turn_rate_max", "root turn rate, max", &MotionMetrics::root_turn_rate_max, false, "deg/s"},
    {"slide_mean", "foot slide in contact, mean", &MotionMetrics::slide_mean, true, "/s"},
    {"slide_p95", "foot slide in contact, p95", &MotionMetrics::slide_p95, true, "/s"},
    {"slide_height_mean", "foot slide, < 3 cm, mean", &MotionMetrics::slide_height_mean, true, "/s"},
    {"slide_height_p95", "foot slide, < 3 cm, p95", &MotionMetrics::slide_height_p95, true, "/s"},
    {"slide_height_speed_mean", "foot slide, < 3 cm & 50 cm/s, mean", &MotionMetrics::slide_height_speed_mean, true, "/s"},
    {"slide_height_speed_p95", "foot slide, < 3 cm & 50 cm/s, p95", &MotionMetrics::slide_height_speed_p95, true, "/s"},
    {"levitation_max", "both feet > 5 cm up, longest", &MotionMetrics::levitation_max, false, "s"},
    {"straight_knee_share", "a knee >= 178 deg, share", &MotionMetrics::straight_knee_share, false, ""},
    {"penetration_max", "deepest foot below the floor", &MotionMetrics::penetration_max, true, ""},
    {"bone_drift_max", "bone-length drift, max", &MotionMetrics::bone_drift_max, true, ""},
    {"jerk_mean", "jerk, mean", &MotionMetrics::jerk_mean, true, "/s^3"},
    {"jerk_p99", "jerk, p99", &MotionMetrics::jerk_p99, true, "/s^3"},
    {"root_travel", "root travel, horizontal", &MotionMetrics::root_travel, true, ""},
    {"root_travel_speed", "root travel speed", &MotionMetrics::root_travel_speed, true, "/s"},
};
constexpr int kLabelWidth = 40;

double contact_share(const MotionMetrics& m) { return m.frames > 0 ? static_cast<double>(m.contact_frames) / m.frames : 0; }

}  // namespace

nlohmann::json metrics_to_json(const MetricsReport& r) {
  nlohmann::json j;
  j["frames"] = r.clip.frames;
  j["frame_time"] = r.clip.frame_time;
  j["units"] = {{"cm_per_unit", r.figure.cm_per_unit},
                {"assumption", r.figure.legs.empty()
                                   ? "no legs found: cm figures are file units"
                                   : "a 170 cm figure whose thigh + shin is 0.491 of its height"}};
  j["floor"] = r.floor;
  if (r.reference) j["reference_floors"] = r.reference_floors;
  j["up_axis"] = std::string(1, "XYZ"[r.figure.up_axis]);
  j["leg_length"] = r.figure.leg_length;
  nlohmann::json figs;
  for (const Row& row : kRows) {
    nlohmann::json f;
    f["value"] = r.clip.*row.field;
    if (row.length) f["cm"] = r.clip.*row.field * r.figure.cm_per_unit;
    if (r.reference) {
      double ref = (*r.reference).*row.field;
      f["reference"] = ref;
      if (row.length) f["reference_cm"] = ref * r.figure.cm_per_unit;
      f["ratio"] = ref != 0 ? nlohmann::json(r.clip.*row.field / ref) : nlohmann::json(nullptr);
    }
    figs[row.key] = f;
  }
  nlohmann::json contact{{"value", contact_share(r.clip)}, {"per_leg", r.clip.contact_fraction}};
  if (r.reference) {
    contact["reference"] = contact_share(*r.reference);
    contact["reference_per_leg"] = r.reference->contact_fraction;
  }
  figs["contact_fraction"] = contact;
  const double cm = r.figure.cm_per_unit;
  nlohmann::json pops{{"value", r.clip.pops}, {"steps", r.clip.steps}, {"threshold", r.clip.pop_threshold},
                      {"threshold_cm", r.clip.pop_threshold * cm}};
  if (r.reference) {
    pops["reference"] = r.reference->pops;
    pops["reference_steps"] = r.reference->steps;
    pops["ratio"] = r.reference->pops != 0 ? nlohmann::json(static_cast<double>(r.clip.pops) / r.reference->pops)
                                           : nlohmann::json(nullptr);
  }
  figs["pops"] = pops;
  j["figures"] = figs;
  if (r.reference) j["reference_frames"] = r.reference->frames;
  return j;
}

std::string metrics_table(const MetricsReport& r) {
  std::string s = fmt::format("{} frames at {:.4g} s; up axis {}, floor at {:.4g}; cm = file units x {:.4g} ({})\n",
                              r.clip.frames, r.clip.frame_time, "XYZ"[r.figure.up_axis], r.floor, r.figure.cm_per_unit,
                              r.figure.legs.empty() ? "no legs found" : "assuming a 170 cm figure");
  if (r.reference && r.reference_floors.size() > 1) {
    const auto [lo, hi] = std::minmax_element(r.reference_floors.begin(), r.reference_floors.end());
    s += fmt::format("each reference on its own floor: {:.4g} to {:.4g}\n", *lo, *hi);
  }
  s += fmt::format("{:<{}} {:>12} {:>10}", "figure", kLabelWidth, "value", "cm");
  if (r.reference) s += fmt::format(" {:>12} {:>10} {:>7}", "reference", "ref cm", "ratio");
  s += "\n";
  for (const Row& row : kRows) {
    double v = r.clip.*row.field;
    std::string label = fmt::format("{}{}", row.label, row.unit[0] ? fmt::format(" ({})", row.unit) : "");
    s += fmt::format("{:<{}} {:>12.4g} {:>10}", label, kLabelWidth, v,
                     row.length ? fmt::format("{:.4g}", v * r.figure.cm_per_unit) : "");
    if (r.reference) {
      double ref = (*r.reference).*row.field;
      s += fmt::format(" {:>12.4g} {:>10} {:>7}", ref, row.length ? fmt::format("{:.4g}", ref * r.figure.cm_per_unit) : "",
                       ref != 0 ? fmt::format("{:.3g}", v / ref) : "-");
    }
    s += "\n";
  }
  s += fmt::format("{:<{}} {:>12.3g}", "frames with a foot down", kLabelWidth, contact_share(r.clip));
  if (r.reference) s += fmt::format(" {:>10} {:>12.3g}", "", contact_share(*r.reference));
  s += "\n";
  s += fmt::format("{:<{}} {:>12}", fmt::format("pops (steps of {})", r.clip.steps), kLabelWidth, r.clip.pops);
  if (r.reference)
    s += fmt::format(" {:>10} {:>12} {:>10} {:>7}", "", r.reference->pops, fmt::format("of {}", r.reference->steps),
                     r.reference->pops != 0 ? fmt::format("{:.3g}", static_cast<double>(r.clip.pops) / r.reference->pops) : "-");
  s += fmt::format("\npops: a step whose fastest joint moves over {:.4g}/s ({:.4g} cm/s), the {} 99.9th percentile\n",
                   r.clip.pop_threshold, r.clip.pop_threshold * r.figure.cm_per_unit, r.reference ? "references'" : "clip's own");
  return s;
}

}  // namespace posemap::motion
