// The studio's front end (web/dist), embedded in the binary at build time by
// src/app/web_assets.cmake so `posemap serve` needs no files or internet.
#pragma once

#include <span>
#include <string_view>

namespace posemap::app {

struct WebAsset {
  std::string_view path;  // URL path below the root: "index.html", "app.js"
  std::string_view mime;  // Content-Type
  std::string_view data;  // the file's bytes
};

// Every embedded file; empty when web/dist was not built (npm not run).
std::span<const WebAsset> web_assets();

// The asset at a URL path ("/" means index.html); nullptr when absent.
const WebAsset* find_web_asset(std::string_view url_path);

}  // namespace posemap::app
