// The skeleton and clip types every layer shares.
//
// A skeleton is a flat array of joints in depth-first order (a parent always
// comes before its children), End Sites included, as in ozz-animation.  A clip
// is a skeleton plus a frame matrix whose columns are the BVH channels in file
// order, values exactly as the file gives them (positions in file units,
// rotations in degrees).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace posemap::motion {

enum class Channel : std::uint8_t { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

std::string_view channel_name(Channel c);
inline bool is_rotation(Channel c) { return c >= Channel::Xrotation; }
inline bool is_position(Channel c) { return c <= Channel::Zposition; }
// 0, 1, 2 for X, Y, Z.
inline int channel_axis(Channel c) { return static_cast<int>(c) % 3; }

struct Joint {
  std::string name;  // End Sites are named "<parent>_end"
  int parent = -1;   // index into Skeleton::joints; -1 for a root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<Channel> channels;  // in file order
  int first_channel = 0;          // column of channels[0] in a frame row
  bool end_site = false;
};

// How position channels on a joint combine with its OFFSET (see the mocap
// README: Bandai files repeat the OFFSET in every joint's position channels).
enum class PositionReading : std::uint8_t {
  Add,      // translation = OFFSET + channel values (three.js, most files)
  Replace,  // translation = channel values (Blender)
};

struct Skeleton {
  std::vector<Joint> joints;  // depth-first, parents before children
  int channel_count = 0;
  PositionReading position_reading = PositionReading::Add;

  int find(std::string_view name) const;  // -1 if absent
  // The one child of joint j that is not an End Site; -1 when it has none
  // or several (the chain the travel and the pelvis are looked for along).
  int only_child(int j) const;
  // Joint j and every joint below it (End Sites included), j first, then
  // breadth first.
  std::vector<int> subtree(int j) const;
  int root() const { return 0; }
};

// Frames are rows; row-major so one frame's channels are contiguous.
using FrameMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Clip {
  std::string name;         // usually the file stem
  std::string source_path;  // where it was read from, for messages
  Skeleton skeleton;
  double frame_time = 1.0 / 30.0;  // seconds
  FrameMatrix frames;              // frames × skeleton.channel_count

  int frame_count() const { return static_cast<int>(frames.rows()); }
};

// The rotation of one joint from its rotation channels, composed in the listed
// order: channels Z, Y, X give R = Rz · Ry · Rx (the BVH convention).
Eigen::Matrix3d joint_rotation(const Joint& joint, const double* frame);

}  // namespace posemap::motion
