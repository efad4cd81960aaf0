#include "app/server_limits.h"

#include <algorithm>
#include <vector>

#include "gp/train_estimate.h"

namespace posemap::app::studio {

namespace {

// Follows the keys down from the root; records gp's scalars and counts the
// rows (first-level elements) of gp's matrices.
class ShapeScanner : public nlohmann::json_sax<json> {
 public:
  ModelShape shape;

  explicit ShapeScanner(const char* under) : under_(under), off_(under ? 1 : 0) {}

  bool null() override { return scalar(); }
  bool boolean(bool) override { return scalar(); }
  bool number_integer(number_integer_t v) override { return number(static_cast<double>(v)); }
  bool number_unsigned(number_unsigned_t v) override { return number(static_cast<double>(v)); }
  bool number_float(number_float_t v, const string_t&) override { return number(v); }
  bool string(string_t& v) override {
    if (in_gp_field("kind")) shape.sparse = v == "sparse";
    return scalar();
  }
  bool binary(binary_t&) override { return scalar(); }
  bool start_object(std::size_t) override { return open(); }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(); }
  bool end_array() override { return close(); }
  bool key(string_t& k) override {
    if (!path_.empty()) path_.back() = k;
    return true;
  }
  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& e) override {
    http_fail(400, "uploaded model: not JSON near byte {} ({})", position, e.what());
  }

 private:
  // path_[d]: the key under which the value at depth d+1 sits.
  std::vector<std::string> path_;
  std::vector<long long*> counters_;  // per depth: the row count an element adds to

  const char* under_;
  std::size_t off_;  // depth of the model's root
  bool in_model(std::size_t depth) const {
    return path_.size() == depth + off_ && (!under_ || path_[0] == under_) && path_[off_] == "gp";
  }
  bool in_gp_field(const char* name) const { return in_model(2) && path_[off_ + 1] == name; }

  void count_element() {
    // An element directly inside gp.latent / gp.centred_data / gp.inducing.
    if (in_model(3)) {
      const std::string& f = path_[off_ + 1];
      if (f == "latent") ++latent_rows_;
      else if (f == "centred_data") ++data_rows_;
      else if (f == "inducing") ++shape.inducing;
      shape.rows = std::max({shape.rows, latent_rows_, data_rows_});
    }
  }
  bool scalar() {
    count_element();
    return true;
  }
  bool number(double v) {
    count_element();
    const auto clamp = [](double x) { return x > 0 && x < 1e15 ? static_cast<long long>(x) : 0LL; };
    if (in_gp_field("rows")) shape.rows = std::max(shape.rows, clamp(v));
    else if (in_gp_field("features")) shape.features = clamp(v);
    else if (in_gp_field("latent_dim")) shape.latent_dim = clamp(v);
    return true;
  }
  bool open() {
    count_element();
    path_.emplace_back();
    return true;
  }
  bool close() {
    if (!path_.empty()) path_.pop_back();
    return true;
  }
  long long latent_rows_ = 0, data_rows_ = 0;
};

std::string gib(double bytes) { return fmt::format("{:.1f} GiB", bytes / (1024.0 * 1024.0 * 1024.0)); }

}  // namespace

ModelShape scan_model_shape(const std::string& text, const char* under) {
  ShapeScanner scanner(under);
  json::sax_parse(text, &scanner);
  return scanner.shape;
}

double model_memory_estimate(const ModelShape& s, std::size_t text_bytes) {
  const double N = static_cast<double>(s.rows), D = static_cast<double>(s.features);
  const double q = static_cast<double>(std::max(1LL, s.latent_dim));
  const double M = static_cast<double>(std::min(s.inducing > 0 ? s.inducing : gp::kDefaultInducing, s.rows));
  const double common = 6.0 * static_cast<double>(text_bytes) + 8.0 * (3.0 * N * D + 3.0 * N * q) + 64e6;
  if (!s.sparse) return common + 8.0 * 5.0 * N * N;
  return common + 8.0 * (2048.0 * M + 8.0 * M * M + 4.0 * M * D);
}

void check_model_upload(const std::string& text, std::size_t budget, const char* under) {
  const ModelShape s = scan_model_shape(text, under);
  const double bytes = model_memory_estimate(s, text.size());
  const std::uint64_t free = gp::available_memory_bytes();
  const double limit = std::min(static_cast<double>(budget), free ? 0.9 * static_cast<double>(free) : 1e300);
  if (bytes <= limit) return;
  http_fail(413,
            "uploaded model: a {} model of {} rows x {} features needs about {} to load{}, more than the studio's "
            "limit of {} ({}); train a sparse model or subsample (posemap train --model sparse / --every K)",
            s.sparse ? "sparse" : "dense", s.rows, s.features, gib(bytes), s.sparse ? "" : " (five N x N matrices)",
            gib(limit),
            limit < static_cast<double>(budget) ? "the memory free on this machine" : "posemap serve --max-model-mb");
}

std::size_t clip_bytes(const motion::Clip& c) {
  return static_cast<std::size_t>(c.frames.rows()) * static_cast<std::size_t>(c.frames.cols()) * sizeof(double);
}

}  // namespace posemap::app::studio
