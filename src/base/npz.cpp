#include "base/npz.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>

#include "base/atomic_file.h"
#include "base/error.h"

namespace posemap::npz {
namespace {

thread_local Writer* t_writer = nullptr;
thread_local const Archive* t_archive = nullptr;

constexpr std::uint32_t kLocalSig = 0x04034b50, kCentralSig = 0x02014b50, kEndSig = 0x06054b50;
constexpr std::uint32_t kEnd64Sig = 0x06064b50, kLocator64Sig = 0x07064b50;
constexpr std::uint16_t kVersion = 45;  // ZIP64
constexpr std::size_t kAlign = 64;

// CRC-32 (IEEE 802.3, as ZIP and zlib), a byte at a time from one table:
// `c` is the running value (start from 0).
std::uint32_t crc32(std::uint32_t c, const unsigned char* p, std::size_t n) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t v = i;
      for (int k = 0; k < 8; ++k) v = (v & 1) ? 0xEDB88320u ^ (v >> 1) : v >> 1;
      t[i] = v;
    }
    return t;
  }();
  c ^= 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) c = table[(c ^ p[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void put16(std::string& s, std::uint16_t v) {
  for (int k = 0; k < 2; ++k) s += static_cast<char>((v >> (8 * k)) & 0xFF);
}
void put32(std::string& s, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) s += static_cast<char>((v >> (8 * k)) & 0xFF);
}
void put64(std::string& s, std::uint64_t v) {
  for (int k = 0; k < 8; ++k) s += static_cast<char>((v >> (8 * k)) & 0xFF);
}
std::uint64_t get(const unsigned char* p, int bytes) {
  std::uint64_t v = 0;
  for (int k = bytes - 1; k >= 0; --k) v = (v << 8) | p[k];
  return v;
}

// The .npy v1.0 header of a rows × cols float64 column-major array, padded
// so that header + the 10-byte preamble is a multiple of 64.
std::string npy_header(Eigen::Index rows, Eigen::Index cols) {
  std::string dict = fmt::format("{{'descr': '<f8', 'fortran_order': True, 'shape': ({}, {}), }}", rows, cols);
  const std::size_t total = 10 + dict.size() + 1;
  dict.append((kAlign - total % kAlign) % kAlign, ' ');
  dict += '\n';
  std::string h = "\x93NUMPY";
  h += '\x01';
  h += '\x00';
  put16(h, static_cast<std::uint16_t>(dict.size()));
  return h + dict;
}

struct Written {
  std::string name;
  std::uint64_t offset = 0, size = 0;
  std::uint32_t crc = 0;
};

// One stored entry: its local header (ZIP64 sizes, padded so the data
// starts on a 64-byte boundary) and the bytes.
void append_entry(std::string& out, std::vector<Written>& index, const std::string& name, const std::string& head,
                  const unsigned char* body, std::size_t body_size) {
  Written w{name, out.size(), head.size() + body_size, 0};
  w.crc = crc32(crc32(0, reinterpret_cast<const unsigned char*>(head.data()), head.size()), body, body_size);
  const std::size_t fixed = 30 + name.size() + 20;  // + the ZIP64 extra field
  const std::size_t pad = (kAlign - (out.size() + fixed + 4) % kAlign) % kAlign;
  put32(out, kLocalSig);
  put16(out, kVersion);
  put16(out, 0);  // flags
  put16(out, 0);  // stored
  put16(out, 0);  // time
  put16(out, 0x21);  // date: 1980-01-01
  put32(out, w.crc);
  put32(out, 0xFFFFFFFFu);
  put32(out, 0xFFFFFFFFu);
  put16(out, static_cast<std::uint16_t>(name.size()));
  put16(out, static_cast<std::uint16_t>(20 + 4 + pad));
  out += name;
  put16(out, 0x0001);  // ZIP64: uncompressed and compressed sizes
  put16(out, 16);
  put64(out, w.size);
  put64(out, w.size);
  put16(out, 0xD935);  // padding (the tag zipalign uses), ignored by readers
  put16(out, static_cast<std::uint16_t>(pad));
  out.append(pad, '\0');
  out += head;
  out.append(reinterpret_cast<const char*>(body), body_size);
  index.push_back(std::move(w));
}

}  // namespace

nlohmann::json Writer::add(const Eigen::MatrixXd& m) {
  const std::string name = fmt::format("a{}", arrays_.size());
  arrays_.emplace_back(name, m);
  return {{"npy", name}, {"shape", {m.rows(), m.cols()}}};
}

void Writer::write(const std::filesystem::path& path, const std::string& json_name,
                   const std::string& json_text) const {
  std::size_t bytes = json_text.size() + 4096;
  for (const auto& [name, m] : arrays_) bytes += static_cast<std::size_t>(m.size()) * 8 + 512;
  std::string out;
  out.reserve(bytes);
  std::vector<Written> index;
  append_entry(out, index, json_name, "", reinterpret_cast<const unsigned char*>(json_text.data()), json_text.size());
  static_assert(sizeof(double) == 8);
  for (const auto& [name, m] : arrays_)
    append_entry(out, index, name + ".npy", npy_header(m.rows(), m.cols()),
                 reinterpret_cast<const unsigned char*>(m.data()), static_cast<std::size_t>(m.size()) * 8);
  const std::uint64_t central = out.size();
  for (const Written& w : index) {
    put32(out, kCentralSig);
    put16(out, kVersion);
    put16(out, kVersion);
    put16(out, 0);
    put16(out, 0);
    put16(out, 0);
    put16(out, 0x21);
    put32(out, w.crc);
    put32(out, 0xFFFFFFFFu);
    put32(out, 0xFFFFFFFFu);
    put16(out, static_cast<std::uint16_t>(w.name.size()));
    put16(out, 28);  // the ZIP64 extra field
    put16(out, 0);   // comment
    put16(out, 0);   // disk
    put16(out, 0);   // internal attributes
    put32(out, 0);   // external attributes
    put32(out, 0xFFFFFFFFu);
    out += w.name;
    put16(out, 0x0001);
    put16(out, 24);
    put64(out, w.size);
    put64(out, w.size);
    put64(out, w.offset);
  }
  const std::uint64_t central_size = out.size() - central, end64 = out.size();
  put32(out, kEnd64Sig);
  put64(out, 44);
  put16(out, kVersion);
  put16(out, kVersion);
  put32(out, 0);
  put32(out, 0);
  put64(out, index.size());
  put64(out, index.size());
  put64(out, central_size);
  put64(out, central);
  put32(out, kLocator64Sig);
  put32(out, 0);
  put64(out, end64);
  put32(out, 1);
  put32(out, kEndSig);
  put16(out, 0);
  put16(out, 0);
  put16(out, 0xFFFF);
  put16(out, 0xFFFF);
  put32(out, 0xFFFFFFFFu);
  put32(out, 0xFFFFFFFFu);
  put16(out, 0);
  write_file_atomic(path, out);
}

bool Archive::looks_like_npz(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  unsigned char b[4] = {};
  const bool zip = ::read(fd, b, 4) == 4 && get(b, 4) == kLocalSig;
  ::close(fd);
  return zip;
}

Archive::Archive(const std::filesystem::path& path) : path_(path.string()) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail("{}: cannot open: {}", path_, std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    fail("{}: not a regular file", path_);
  }
  size_ = static_cast<std::uint64_t>(st.st_size);
  if (size_ < 22 + 20 + 56) {
    ::close(fd);
    fail("{}: too short for a posemap binary model ({} bytes)", path_, size_);
  }
  void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (p == MAP_FAILED) fail("{}: cannot map the file: {}", path_, std::strerror(errno));
  base_ = static_cast<const unsigned char*>(p);
  // posemap writes no archive comment: the end record is the last 22 bytes,
  // the ZIP64 locator the 20 before it.
  const unsigned char* end = base_ + size_ - 22;
  const unsigned char* loc = end - 20;
  if (get(end, 4) != kEndSig || get(loc, 4) != kLocator64Sig)
    fail("{}: not a posemap binary model (no ZIP64 end record; cut short, or written by another program)", path_);
  const std::uint64_t end64 = get(loc + 8, 8);
  if (end64 + 56 > size_ || get(base_ + end64, 4) != kEnd64Sig) fail("{}: damaged ZIP64 end record", path_);
  const std::uint64_t count = get(base_ + end64 + 32, 8), cd_size = get(base_ + end64 + 40, 8);
  std::uint64_t at = get(base_ + end64 + 48, 8);
  if (at + cd_size > end64 || count > 100000) fail("{}: damaged central directory", path_);
  for (std::uint64_t i = 0; i < count; ++i) {
    if (at + 46 > end64 || get(base_ + at, 4) != kCentralSig) fail("{}: damaged central directory entry {}", path_, i);
    const unsigned char* c = base_ + at;
    if (get(c + 10, 2) != 0) fail("{}: entry {} is compressed; posemap reads stored entries only", path_, i);
    const std::size_t name_len = get(c + 28, 2), extra_len = get(c + 30, 2), comment_len = get(c + 32, 2);
    if (at + 46 + name_len + extra_len > end64) fail("{}: damaged central directory entry {}", path_, i);
    const std::string name(reinterpret_cast<const char*>(c + 46), name_len);
    std::uint64_t size = get(c + 24, 4), offset = get(c + 42, 4);
    for (std::size_t e = 0; e + 4 <= extra_len;) {  // the ZIP64 field: sizes and offset
      const unsigned char* x = c + 46 + name_len + e;
      const std::size_t tag = get(x, 2), len = get(x + 2, 2);
      if (len > extra_len - e - 4) fail("{}: damaged central directory entry {}", path_, i);  // past its extra field
      if (tag == 1) {
        std::size_t k = 4;
        if (size == 0xFFFFFFFFu && k + 8 <= 4 + len) size = get(x + k, 8), k += 8;
        if (get(c + 20, 4) == 0xFFFFFFFFu && k + 8 <= 4 + len) k += 8;  // compressed size: the same when stored
        if (offset == 0xFFFFFFFFu && k + 8 <= 4 + len) offset = get(x + k, 8);
      }
      e += 4 + len;
    }
    if (offset + 30 > size_ || get(base_ + offset, 4) != kLocalSig) fail("{}: entry '{}' has no local header", path_, name);
    const std::uint64_t data = offset + 30 + get(base_ + offset + 26, 2) + get(base_ + offset + 28, 2);
    if (data + size > size_) fail("{}: entry '{}' runs past the end of the file (cut short?)", path_, name);
    entries_[name] = Entry{data, size};
    at += 46 + name_len + extra_len + comment_len;
  }
}

Archive::~Archive() {
  if (base_) ::munmap(const_cast<unsigned char*>(base_), size_);
}

const Archive::Entry& Archive::entry(const std::string& name) const {
  const auto it = entries_.find(name);
  if (it == entries_.end()) fail("{}: no entry '{}'", path_, name);
  return it->second;
}

std::string Archive::text(const std::string& name) const {
  const Entry& e = entry(name);
  return std::string(reinterpret_cast<const char*>(base_ + e.data), e.size);
}

long long Archive::reference_rows(const nlohmann::json& ref) {
  if (!ref.is_object() || !ref.contains("shape") || !ref["shape"].is_array() || ref["shape"].size() != 2 ||
      !ref["shape"][0].is_number_integer())
    return -1;
  return ref["shape"][0].get<long long>();
}

Eigen::MatrixXd Archive::matrix(const nlohmann::json& ref, Eigen::Index rows, Eigen::Index cols,
                                const char* field) const {
  if (!ref.is_object() || !ref.contains("npy") || !ref["npy"].is_string())
    fail("{}: field '{}' must be an array reference {{\"npy\": NAME, \"shape\": [rows, cols]}}", path_, field);
  const Entry& e = entry(ref["npy"].get<std::string>() + ".npy");
  const unsigned char* p = base_ + e.data;
  if (e.size < 10 || std::memcmp(p, "\x93NUMPY\x01\x00", 8) != 0) fail("{}: field '{}' is not a .npy v1 array", path_, field);
  const std::size_t head = 10 + get(p + 8, 2);
  const std::string want = npy_header(rows, cols);
  if (head > e.size || std::string(reinterpret_cast<const char*>(p), head) != want)
    fail("{}: field '{}' must be a {} × {} float64 column-major array", path_, field, rows, cols);
  const std::uint64_t bytes = static_cast<std::uint64_t>(rows) * static_cast<std::uint64_t>(cols) * 8;
  if (head + bytes != e.size) fail("{}: field '{}' holds {} bytes, not {}", path_, field, e.size - head, bytes);
  Eigen::MatrixXd m(rows, cols);
  std::memcpy(m.data(), p + head, bytes);
  return m;
}

Writer* current_writer() { return t_writer; }
const Archive* current_archive() { return t_archive; }
UseWriter::UseWriter(Writer& w) : saved_(t_writer) { t_writer = &w; }
UseWriter::~UseWriter() { t_writer = saved_; }
UseArchive::UseArchive(const Archive& a) : saved_(t_archive) { t_archive = &a; }
UseArchive::~UseArchive() { t_archive = saved_; }

}  // namespace posemap::npz
