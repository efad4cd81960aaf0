#include "motion/bvh.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <unordered_map>
#include <vector>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/utf8.h"
#include "motion/fk.h"

namespace posemap::motion {
namespace {

// Deeper than any real rig (they stay below ~60); the parser is iterative, so
// this only keeps later tree walks and messages sane.
constexpr int kMaxDepth = 1000;
// Joint names are quoted in messages and the model file; no rig needs more.
constexpr std::size_t kMaxNameLength = 200;
// Channel values beyond this magnitude (degrees or length units) are no
// motion capture; 1e308 would overflow the squares of the training objective.
constexpr double kMaxChannelValue = 1e7;

inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f'; }
inline bool is_newline(char c) { return c == '\n' || c == '\r'; }

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    char x = a[i], y = b[i];
    if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
    if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
    if (x != y) return false;
  }
  return true;
}

// Quoted as UTF-8 text (a non-UTF-8 byte or a NUL as \xHH: the message may go into JSON).
std::string shown(std::string_view token) {
  std::string s = escape_non_utf8(token.substr(0, 40));
  for (std::size_t at = s.find('\0'); at != std::string::npos; at = s.find('\0', at)) s.replace(at, 1, "\\x00");
  return "'" + s + (token.size() > 40 ? "...'" : "'");
}

// Parses a whole token as a finite double (accepts "+1", ".5", "1e-3", "-0.0").
// Returns 0 on success, 1 if not a number, 2 if NaN or infinite.
int parse_number(std::string_view token, double& out) {
  const char* b = token.data();
  const char* e = b + token.size();
  if (b != e && *b == '+') ++b;
  if (b == e) return 1;
  auto [ptr, ec] = std::from_chars(b, e, out, std::chars_format::general);
  if (ec == std::errc::result_out_of_range && ptr == e) {
    // Overflow is an error; underflow (1e-400) is just zero or a denormal.
    out = std::strtod(std::string(b, e).c_str(), nullptr);
    return std::isfinite(out) ? 0 : 2;
  }
  if (ec != std::errc() || ptr != e) return 1;
  if (!std::isfinite(out)) return 2;
  return 0;
}

// A cursor over the text that counts lines; "\r\n", "\n" and "\r" each end one.
class Lexer {
 public:
  Lexer(std::string_view text, const std::string& name) : text_(text), name_(name) {
    if (text_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = 3;  // UTF-8 byte order mark
  }

  struct Token {
    std::string_view text;
    int line = 0;
  };

  // Next whitespace-separated token, across lines; empty at end of file.
  Token next() {
    skip_space(true);
    size_t start = pos_;
    while (pos_ < text_.size() && !is_blank(text_[pos_]) && !is_newline(text_[pos_])) ++pos_;
    return {text_.substr(start, pos_ - start), line_};
  }

  // The rest of the current line, trimmed; leaves the cursor at the line end.
  std::string_view rest_of_line() {
    skip_space(false);
    size_t start = pos_;
    while (pos_ < text_.size() && !is_newline(text_[pos_])) ++pos_;
    size_t end = pos_;
    while (end > start && is_blank(text_[end - 1])) --end;
    return text_.substr(start, end - start);
  }

  // Moves to the start of the next line (if not already at a line start).
  void end_line() {
    while (pos_ < text_.size() && !is_newline(text_[pos_])) ++pos_;
    eat_newline();
  }

  // The next non-blank line (trimmed), consuming it; false at end of file.
  bool next_line(std::string_view& line, int& number) {
    for (;;) {
      if (pos_ >= text_.size()) return false;
      std::string_view l = rest_of_line();
      number = line_;
      eat_newline();
      if (!l.empty()) {
        line = l;
        return true;
      }
    }
  }

  bool at_end() const { return pos_ >= text_.size(); }
  size_t remaining() const { return text_.size() - pos_; }
  int line() const { return line_; }

  [[noreturn]] void error(int line, const std::string& what) const {
    throw Error(fmt::format("{}:{}: {}", name_, line, what));
  }

 private:
  void eat_newline() {
    if (pos_ >= text_.size()) return;
    if (text_[pos_] == '\r') {
      ++pos_;
      if (pos_ < text_.size() && text_[pos_] == '\n') ++pos_;
      ++line_;
    } else if (text_[pos_] == '\n') {
      ++pos_;
      ++line_;
    }
  }
  void skip_space(bool newlines) {
    while (pos_ < text_.size()) {
      char c = text_[pos_];
      if (is_blank(c)) {
        ++pos_;
      } else if (newlines && is_newline(c)) {
        eat_newline();
      } else {
        break;
      }
    }
  }

  std::string_view text_;
  const std::string& name_;
  size_t pos_ = 0;
  int line_ = 1;
};

// Splits a line into blank-separated tokens.
void split(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_blank(line[i])) ++i;
    size_t s = i;
    while (i < line.size() && !is_blank(line[i])) ++i;
    if (i > s) out.push_back(line.substr(s, i - s));
  }
}

bool parse_channel(std::string_view t, Channel& c) {
  static constexpr Channel kAll[] = {Channel::Xposition, Channel::Yposition, Channel::Zposition,
                                     Channel::Xrotation, Channel::Yrotation, Channel::Zrotation};
  for (Channel k : kAll)
    if (iequals(t, channel_name(k))) {
      c = k;
      return true;
    }
  return false;
}

struct OpenJoint {
  int joint;
  int line;
  bool has_offset = false;
  bool has_channels = false;
};

// The HIERARCHY section, one keyword at a time; each handler checks its
// keyword's place (inside a joint, not in an End Site, ...) and reports the
// line of what is wrong.
class HierarchyParser {
 public:
  HierarchyParser(Lexer& lex, Skeleton& sk, std::vector<int>& joint_lines)
      : lex(lex), sk(sk), joint_lines(joint_lines) {}

  void run() {
    Lexer::Token tok = lex.next();
    if (tok.text.empty()) lex.error(tok.line, "empty file: expected HIERARCHY");
    if (!iequals(tok.text, "HIERARCHY"))
      lex.error(tok.line, fmt::format("expected HIERARCHY, found {}", shown(tok.text)));
    for (;;) {
      tok = lex.next();
      if (!keyword(tok)) break;
    }
    sk.channel_count = channels;
  }

 private:
  // One keyword; false after MOTION (the hierarchy is complete).
  bool keyword(const Lexer::Token& tok) {
    const std::string_view t = tok.text;
    if (t.empty()) end_of_file(tok.line);
    if (iequals(t, "ROOT")) {
      if (!stack.empty())
        lex.error(tok.line, fmt::format("ROOT inside joint {} (missing '}}'?)", open_joint().name));
      open("ROOT", tok.line, false);
    } else if (iequals(t, "JOINT")) {
      if (stack.empty()) lex.error(tok.line, "JOINT outside any ROOT (unbalanced braces?)");
      if (open_joint().end_site) lex.error(tok.line, "JOINT inside an End Site");
      open("JOINT", tok.line, false);
    } else if (iequals(t, "End")) {
      if (stack.empty()) lex.error(tok.line, "End Site outside any joint (unbalanced braces?)");
      if (open_joint().end_site) lex.error(tok.line, "End Site inside an End Site");
      Lexer::Token site = lex.next();
      if (!iequals(site.text, "Site"))
        lex.error(site.line, fmt::format("expected 'Site' after 'End', found {}", shown(site.text)));
      open("End Site", tok.line, true);
    } else if (t == "}") {
      if (stack.empty()) lex.error(tok.line, "unbalanced braces: '}' with no open joint");
      if (!stack.back().has_offset)
        lex.error(tok.line, fmt::format("{} (opened at line {}) has no OFFSET", open_joint().name, stack.back().line));
      stack.pop_back();
    } else if (iequals(t, "OFFSET")) {
      if (stack.empty()) lex.error(tok.line, "OFFSET outside any joint");
      read_offset(tok.line);
    } else if (iequals(t, "CHANNELS")) {
      if (stack.empty()) lex.error(tok.line, "CHANNELS outside any joint");
      read_channels(tok.line);
    } else if (iequals(t, "MOTION")) {
      if (!stack.empty())
        lex.error(tok.line, fmt::format("unbalanced braces: expected '}}' closing {} (opened at line {}) "
                                        "before MOTION",
                                        open_joint().name, stack.back().line));
      if (sk.joints.empty()) lex.error(tok.line, "MOTION before any ROOT: the hierarchy is empty");
      lex.end_line();
      return false;
    } else if (t == "{") {
      lex.error(tok.line, "unexpected '{' (expected after a ROOT, JOINT or End Site line)");
    } else {
      lex.error(tok.line, fmt::format("expected ROOT, JOINT, End Site, OFFSET, CHANNELS, '}}' or MOTION, "
                                      "found {}",
                                      shown(t)));
    }
    return true;
  }

  const Joint& open_joint() const { return sk.joints[static_cast<size_t>(stack.back().joint)]; }

  [[noreturn]] void end_of_file(int line) {
    if (!stack.empty())
      lex.error(line, fmt::format("unexpected end of file (truncated?): expected '}}' closing {} "
                                  "opened at line {}",
                                  open_joint().name, stack.back().line));
    if (sk.joints.empty()) lex.error(line, "unexpected end of file: expected ROOT");
    lex.error(line, "unexpected end of file: missing MOTION section after the hierarchy");
  }

  // ROOT NAME / JOINT NAME / End Site, then '{' (on the same line or the next).
  void open(std::string_view keyword, int line, bool end_site) {
    std::string_view name = lex.rest_of_line();
    bool brace = false;
    if (!name.empty() && name.back() == '{') {  // "JOINT Hips {"
      brace = true;
      name.remove_suffix(1);
      while (!name.empty() && is_blank(name.back())) name.remove_suffix(1);
  }
    Joint j;
    j.parent = stack.empty() ? -1 : stack.back().joint;
    j.end_site = end_site;
    if (end_site) {
      // Named or not, an End Site is "<parent>_end" (the fk JSON relies on it).
      j.name = sk.joints[static_cast<size_t>(j.parent)].name + "_end";
    } else {
      if (name.empty()) lex.error(line, fmt::format("expected a joint name after {}", keyword));
      // UTF-8 only (the model is JSON): refused here, not after training.
      if (name.find('\0') != std::string_view::npos)
        lex.error(line, fmt::format("joint name {} contains a NUL byte", shown(name)));
      if (const std::size_t bad = utf8_invalid_at(name); bad != std::string_view::npos)
        lex.error(line, fmt::format("joint name {} is not UTF-8 text (byte 0x{:02X} at position {}); posemap reads "
                                    "names as UTF-8: convert the file (iconv -f latin1 -t utf-8) or rename the joint",
                                    shown(name), static_cast<unsigned char>(name[bad]), bad + 1));
      if (name.find_first_of("{}") != std::string_view::npos)
        lex.error(line, fmt::format("joint name {} contains a brace", shown(name)));
      if (name.size() > kMaxNameLength)
        lex.error(line, fmt::format("joint name {} is {} characters long (at most {})", shown(name), name.size(),
                                    kMaxNameLength));
      j.name = std::string(name);
      auto [it, fresh] = seen.emplace(j.name, line);
      if (!fresh)
        lex.error(line, fmt::format("duplicate joint name '{}' (first defined at line {})", j.name,
                                    it->second));
  }
    if (!brace) {
      Lexer::Token b = lex.next();
      if (b.text != "{")
        lex.error(b.line, fmt::format("expected '{{' after {} {}, found {}", keyword, j.name,
                                      b.text.empty() ? std::string("end of file") : shown(b.text)));
  }
    if (static_cast<int>(stack.size()) >= kMaxDepth)
      lex.error(line, fmt::format("hierarchy nested deeper than {} joints", kMaxDepth));
    sk.joints.push_back(std::move(j));
    joint_lines.push_back(line);
    stack.push_back({static_cast<int>(sk.joints.size()) - 1, line});
  }

  void read_offset(int line) {
    OpenJoint& o = stack.back();
    Joint& j = sk.joints[static_cast<size_t>(o.joint)];
    if (o.has_offset) lex.error(line, fmt::format("second OFFSET for {}", j.name));
    split(lex.rest_of_line(), parts);
    if (parts.size() != 3)
      lex.error(line, fmt::format("expected 3 numbers after OFFSET, found {} values", parts.size()));
    for (int k = 0; k < 3; ++k) {
      int r = parse_number(parts[static_cast<size_t>(k)], j.offset[k]);
      if (r == 1)
        lex.error(line, fmt::format("OFFSET of {}: expected a number, found {}", j.name,
                                    shown(parts[static_cast<size_t>(k)])));
      if (r == 2)
        lex.error(line, fmt::format("OFFSET of {}: {} is not a finite number", j.name,
                                    shown(parts[static_cast<size_t>(k)])));
    }
    o.has_offset = true;
  }

  void read_channels(int line) {
    OpenJoint& o = stack.back();
    Joint& j = sk.joints[static_cast<size_t>(o.joint)];
    if (j.end_site) lex.error(line, "an End Site cannot have CHANNELS");
    if (o.has_channels) lex.error(line, fmt::format("second CHANNELS line for {}", j.name));
    split(lex.rest_of_line(), parts);
    int n = -1;
    if (!parts.empty()) {
      auto [p, ec] = std::from_chars(parts[0].data(), parts[0].data() + parts[0].size(), n);
      if (ec != std::errc() || p != parts[0].data() + parts[0].size()) n = -1;
    }
    if (n < 0 || n > 6)
      lex.error(line, fmt::format("expected a channel count from 0 to 6 after CHANNELS, found {}",
                                      parts.empty() ? std::string("nothing") : shown(parts[0])));
    if (static_cast<int>(parts.size()) - 1 != n)
      lex.error(line, fmt::format("CHANNELS declares {} channels but lists {}", n, parts.size() - 1));
    for (int k = 1; k <= n; ++k) {
      Channel c{};
      if (!parse_channel(parts[static_cast<size_t>(k)], c))
        lex.error(line, fmt::format("unknown channel {} (expected Xposition, Yposition, Zposition, "
                                    "Xrotation, Yrotation or Zrotation)",
                                    shown(parts[static_cast<size_t>(k)])));
      if (std::find(j.channels.begin(), j.channels.end(), c) != j.channels.end())
        lex.error(line, fmt::format("channel {} listed twice for {}", channel_name(c), j.name));
      j.channels.push_back(c);
    }
    j.first_channel = channels;
    channels += n;
    o.has_channels = true;
  }

  Lexer& lex;
  Skeleton& sk;
  std::vector<int>& joint_lines;
  std::vector<OpenJoint> stack;
  std::unordered_map<std::string, int> seen;  // joint name -> line, ROOT/JOINT only
  std::vector<std::string_view> parts;
  int channels = 0;
};

void parse_hierarchy(Lexer& lex, Skeleton& sk, std::vector<int>& joint_lines) {
  HierarchyParser(lex, sk, joint_lines).run();
}

// "Frames: 344" / "Frame Time:\t.0083333": returns the text after the label.
std::string_view after_label(Lexer& lex, std::string_view label, const char* expected, int& number) {
  std::string_view line;
  if (!lex.next_line(line, number))
    lex.error(lex.line(), fmt::format("unexpected end of file (truncated?): expected '{}'", expected));
  // Compare ignoring case and runs of blanks ("Frame  Time:").
  size_t i = 0, k = 0;
  while (k < label.size()) {
    if (label[k] == ' ') {
      if (i >= line.size() || !is_blank(line[i])) break;
      while (i < line.size() && is_blank(line[i])) ++i;
      ++k;
      continue;
    }
    if (i >= line.size() || !iequals(line.substr(i, 1), label.substr(k, 1))) break;
    ++i;
    ++k;
  }
  if (k < label.size())
    lex.error(number, fmt::format("expected '{}', found {}", expected, shown(line)));
  std::string_view rest = line.substr(i);
  while (!rest.empty() && is_blank(rest.front())) rest.remove_prefix(1);
  if (rest.empty()) lex.error(number, fmt::format("expected a value after '{}'", label));
  return rest;
}

// "Hips Xrotation" for column k of a frame row.
std::string column_name(const Skeleton& sk, std::size_t k) {
  for (const auto& j : sk.joints) {
    const auto first = static_cast<std::size_t>(j.first_channel);
    if (k >= first && k < first + j.channels.size())
      return fmt::format("{} {}", j.name, channel_name(j.channels[k - first]));
  }
  return fmt::format("column {}", k + 1);
}

void parse_motion(Lexer& lex, const Skeleton& sk, Clip& clip, int& frames_line) {
  std::string_view value = after_label(lex, "Frames:", "Frames: <count>", frames_line);
  std::uint64_t declared = 0;
  {
    auto [p, ec] = std::from_chars(value.data(), value.data() + value.size(), declared);
    if (ec == std::errc::result_out_of_range ||
        (ec == std::errc() && p == value.data() + value.size() &&
         declared > static_cast<std::uint64_t>(std::numeric_limits<int>::max())))
      lex.error(frames_line, fmt::format("Frames: {} is an absurd frame count (at most {} supported)",
                                         value, std::numeric_limits<int>::max()));
    if (ec != std::errc() || p != value.data() + value.size())
      lex.error(frames_line, fmt::format("Frames: expected a non-negative whole number, found {}", shown(value)));
  }
  int time_line = 0;
  value = after_label(lex, "Frame Time:", "Frame Time: <seconds>", time_line);
  double frame_time = 0;
  int r = parse_number(value, frame_time);
  if (r == 1) lex.error(time_line, fmt::format("Frame Time: expected a number of seconds, found {}", shown(value)));
  if (r == 2 || frame_time <= 0)
    lex.error(time_line, fmt::format("Frame Time: expected a positive finite number of seconds, found {}",
                                     shown(value)));
  clip.frame_time = frame_time;

  const int channels = sk.channel_count;
  const auto cols = static_cast<size_t>(channels);
  std::vector<double> values;
  // Never trust the declared count for allocation: a frame needs at least two
  // bytes per value, so the rest of the file bounds what can really follow.
  if (cols > 0) {
    std::uint64_t possible = lex.remaining() / (2 * cols) + 1;
    values.reserve(static_cast<size_t>(std::min(declared, possible)) * cols);
  }
  std::uint64_t frames = 0;
  std::string_view line;
  int number = 0;
  std::vector<std::string_view> parts;
  while (lex.next_line(line, number)) {
    if (frames == declared)
      lex.error(number, fmt::format("Frames: declares {} frames (line {}) but more motion lines follow",
                                    declared, frames_line));
    split(line, parts);
    if (parts.size() != cols)
      lex.error(number, fmt::format("frame {}: expected {} values (the hierarchy's channels), found {}",
                                    frames, channels, parts.size()));
    for (size_t k = 0; k < parts.size(); ++k) {
      double v = 0;
      int rr = parse_number(parts[k], v);
      if (rr == 1)
        lex.error(number, fmt::format("frame {}, value {}: expected a number, found {}", frames, k + 1,
                                      shown(parts[k])));
      if (rr == 2)
        lex.error(number, fmt::format("frame {}, value {}: {} is not a finite number", frames, k + 1,
                                      shown(parts[k])));
      if (std::abs(v) > kMaxChannelValue)
        lex.error(number, fmt::format("frame {}, value {} ({}): {} is out of range (at most {:g} in magnitude)",
                                      frames, k + 1, column_name(sk, k), shown(parts[k]), kMaxChannelValue));
      values.push_back(v);
    }
    ++frames;
  }
  if (frames < declared)
    lex.error(lex.line(), fmt::format("file ends after {} of the {} frames declared at line {} (truncated?)",
                                      frames, declared, frames_line));
  clip.frames.resize(static_cast<Eigen::Index>(frames), channels);
  if (!values.empty()) std::copy(values.begin(), values.end(), clip.frames.data());
}

struct Detection {
  PositionReading reading = PositionReading::Add;
  std::string reason;
};

// Bandai files give every joint 6 channels whose positions just repeat the
// OFFSET (only Hips moves); read additively, every bone would be twice as
// long.  A joint is evidence only if its OFFSET is non-zero on an axis that has
// a channel: otherwise both readings give the same translation.
Detection detect_reading(const Skeleton& sk, const FrameMatrix& frames) {
  Detection d;
  const double tol = 1e-4 * skeleton_size(sk);
  int with_positions = 0, informative = 0, repeating = 0;
  for (const Joint& j : sk.joints) {
    bool has = false, nonzero = false;
    for (Channel c : j.channels)
      if (is_position(c)) {
        has = true;
        if (std::abs(j.offset[channel_axis(c)]) > tol) nonzero = true;
      }
    if (!has) continue;
    ++with_positions;
    if (!nonzero) continue;
    ++informative;
    bool repeats = frames.rows() > 0;
    for (size_t c = 0; c < j.channels.size() && repeats; ++c) {
      if (!is_position(j.channels[c])) continue;
      auto col = static_cast<Eigen::Index>(j.first_channel) + static_cast<Eigen::Index>(c);
      double off = j.offset[channel_axis(j.channels[c])];
      if ((frames.col(col).array() - off).abs().maxCoeff() > tol) repeats = false;
    }
    if (repeats) ++repeating;
  }
  if (with_positions == 0) {
    d.reason = "no joint has position channels";
  } else if (informative == 0) {
    d.reason = fmt::format("{} joint(s) with position channels, all with a zero OFFSET on those axes: "
                           "adding and replacing give the same result",
                           with_positions);
  } else if (frames.rows() == 0) {
    d.reason = "no frames to tell from: position channels add to the OFFSET";
  } else if (repeating > 0 && 2 * repeating >= informative) {
    d.reading = PositionReading::Replace;
    d.reason = fmt::format("the position channels of {} of the {} joints with a non-zero OFFSET repeat "
                           "that OFFSET in every frame: they replace the OFFSET (as Blender reads them)",
                           repeating, informative);
  } else {
    d.reason = fmt::format("the position channels of {} of the {} joint(s) with a non-zero OFFSET "
                           "repeat that OFFSET: they add to the OFFSET (as three.js reads them)",
                           repeating, informative);
  }
  return d;
}

// The file's stem as UTF-8 text (it goes into JSON): "caf\xE9" for a Latin-1 café.bvh.
std::string stem_of(const std::string& name) {
  std::string s = std::filesystem::path(name).stem().string();
  return escape_non_utf8(s.empty() ? name : s);
}

}  // namespace

Clip parse_bvh(std::string_view text, const std::string& name, const BvhReadOptions& options,
               BvhReport* report) {
  Lexer lex(text, name);
  Clip clip;
  clip.name = stem_of(name);
  clip.source_path = name;
  std::vector<int> joint_lines;
  parse_hierarchy(lex, clip.skeleton, joint_lines);
  int frames_line = 0;
  parse_motion(lex, clip.skeleton, clip, frames_line);

  Detection d = detect_reading(clip.skeleton, clip.frames);
  BvhReport rep;
  if (options.position_reading) {
    clip.skeleton.position_reading = *options.position_reading;
    rep.position_reading_detected = false;
    rep.position_reading_reason =
        fmt::format("forced by the user (detection would say {}: {})",
                    d.reading == PositionReading::Replace ? "replace" : "add", d.reason);
  } else {
    clip.skeleton.position_reading = d.reading;
    rep.position_reading_reason = d.reason;
  }
  if (report) {
    if (clip.frame_count() == 0) rep.warnings.push_back("the clip has no frames");
    if (first_frame_is_tpose(clip))
      rep.warnings.push_back("frame 0 looks like a reference T-pose, not motion (consider skipping it)");
    double fps = 1.0 / clip.frame_time;
    if (clip.frame_time >= 1.0)
      rep.warnings.push_back(fmt::format("frame time {} s is a second or more: is it a frame rate "
                                         "written in place of seconds?",
                                         clip.frame_time));
    else if (fps < 10.0 || fps > 1000.0)
      rep.warnings.push_back(fmt::format("frame time {} s ({:.4g} frames/s) looks wrong for motion capture",
                                         clip.frame_time, fps));
    *report = std::move(rep);
  }
  return clip;
}

Clip read_bvh(const std::filesystem::path& path, const BvhReadOptions& options, BvhReport* report) {
  std::string text = read_file(path);
  return parse_bvh(text, path.string(), options, report);
}

std::string_view position_reading_name(PositionReading reading) {
  return reading == PositionReading::Replace ? "replace" : "add";
}

std::optional<PositionReading> position_reading_from_name(std::string_view name) {
  if (iequals(name, "add")) return PositionReading::Add;
  if (iequals(name, "replace")) return PositionReading::Replace;
  return std::nullopt;
}

}  // namespace posemap::motion
