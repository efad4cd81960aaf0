// The binary model container: a NumPy .npz archive (an uncompressed ZIP64
// of .npy arrays) that numpy.load reads as it is, with the small metadata as
// a JSON text entry beside the arrays (docs/model-format.md, "Binary").
// Arrays are float64, little-endian and column-major (the .npy header says
// fortran_order), each starting on a 64-byte boundary of the file, so a
// reader maps the file and copies each array in one pass.
//
// A document's writer and reader reach the arrays through the archive in use
// on this thread (UseWriter / UseArchive): a JSON field that would hold a
// large matrix holds a reference {"npy": NAME, "shape": [rows, cols]} instead,
// and the GP's readers take the matrix from the archive.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace posemap::npz {

// Arrays collected while a document is built, then written with it.
class Writer {
 public:
  // Keeps a copy of `m` as entry NAME.npy; returns the reference to put in
  // the document in its place.
  nlohmann::json add(const Eigen::MatrixXd& m);
  // The archive: `json_name` holding `json_text`, then every array added;
  // written to a temporary file and renamed (base/atomic_file.h's rules).
  void write(const std::filesystem::path& path, const std::string& json_name, const std::string& json_text) const;

 private:
  std::vector<std::pair<std::string, Eigen::MatrixXd>> arrays_;
};

// A mapped archive, read-only.
class Archive {
 public:
  // True when the file starts as a ZIP archive does ("PK\3\4").
  static bool looks_like_npz(const std::filesystem::path& path);
  // Maps the file and reads its central directory; throws Error naming the
  // file when it is no archive posemap wrote (compressed entries, a cut
  // file, entries beyond its end).
  explicit Archive(const std::filesystem::path& path);
  ~Archive();
  Archive(const Archive&) = delete;
  Archive& operator=(const Archive&) = delete;

  // A text entry, whole.
  std::string text(const std::string& name) const;
  // The rows of a reference's shape, -1 when `ref` is no reference.
  static long long reference_rows(const nlohmann::json& ref);
  // The matrix a reference names, checked to be rows × cols float64 (the
  // field named in messages).
  Eigen::MatrixXd matrix(const nlohmann::json& ref, Eigen::Index rows, Eigen::Index cols, const char* field) const;

 private:
  struct Entry {
    std::uint64_t data = 0, size = 0;  // offset and length of the stored bytes
  };
  const Entry& entry(const std::string& name) const;
  std::string path_;
  const unsigned char* base_ = nullptr;
  std::uint64_t size_ = 0;
  std::map<std::string, Entry> entries_;
};

// The writer or archive in use on this thread (nullptr: none), set for the
// length of a scope.
Writer* current_writer();
const Archive* current_archive();
class UseWriter {
 public:
  explicit UseWriter(Writer& w);
  ~UseWriter();
  UseWriter(const UseWriter&) = delete;
  UseWriter& operator=(const UseWriter&) = delete;

 private:
  Writer* saved_;
};
class UseArchive {
 public:
  explicit UseArchive(const Archive& a);
  ~UseArchive();
  UseArchive(const UseArchive&) = delete;
  UseArchive& operator=(const UseArchive&) = delete;

 private:
  const Archive* saved_;
};

}  // namespace posemap::npz
