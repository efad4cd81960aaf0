// The studio's caps on what an upload may make it hold,
// checked before the upload is parsed into anything large: a 1.3 MB dense
// model claiming N = 12,000 rows once took 121 s and 4.55 GB before its 400.
#pragma once

#include "app/server_params.h"  // first: Eigen before httplib

#include <cstddef>
#include <string>

namespace posemap::app::studio {

// What a model file claims about its size, read by a streaming (SAX) pass
// that builds no JSON tree.
struct ModelShape {
  bool sparse = false;
  long long rows = 0;        // max of gp.rows and the rows of gp.latent / gp.centred_data
  long long features = 0;    // gp.features
  long long latent_dim = 0;  // gp.latent_dim
  long long inducing = 0;    // rows of gp.inducing (sparse)
};
// Throws HttpError 400 when `text` is not JSON (the parser's message).
// `under`: the model sits in that field of the document (a project file's
// "model"), not at its root.
ModelShape scan_model_shape(const std::string& text, const char* under = nullptr);

// Peak bytes of loading such a model: the JSON tree (about 6 x the text),
// the data, and the GP's five N x N matrices (dense) or its N x M and M x M
// ones (sparse).
double model_memory_estimate(const ModelShape& shape, std::size_t text_bytes);

// Throws HttpError 413 naming the figures when the estimate is over `budget`
// bytes (serve --max-model-mb) or over the memory this machine has free.
void check_model_upload(const std::string& text, std::size_t budget, const char* under = nullptr);

// 8 bytes per value of every clip's frames.
std::size_t clip_bytes(const motion::Clip& c);

}  // namespace posemap::app::studio
