// Unknown API routes and the embedded front end (its page and assets).
#include "app/server_routes.h"

#include "app/web_assets.h"

namespace posemap::app::studio {

void add_static_routes(HttpServer& http) {
  auto unknown = guarded([](const httplib::Request& req, httplib::Response&) {
    http_fail(404, "no such API route: {} {} (see GET /api)", req.method, req.path);
  });
  http.Get(R"(/api/.*)", unknown);
  http.Post(R"(/api/.*)", unknown);
  http.Delete(R"(/api/.*)", unknown);
  http.Get(R"(/.*)", guarded([](const httplib::Request& req, httplib::Response& res) {
    const std::string& path = req.path;
    if (path.find("..") != std::string::npos || path.find('\\') != std::string::npos) {
      http_fail(400, "bad path '{}'", path.substr(0, 100));
    }
    if (web_assets().empty()) {
      res.status = 503;
      res.set_content(
          "<!doctype html><meta charset=utf-8><title>posemap studio: front end not built</title>"
          "<body style=\"font-family:system-ui;background:#15171a;color:#ddd;padding:40px\">"
          "<h1>The studio front end is not built into this posemap binary</h1>"
          "<p>The JSON API works (<a style=color:#7ab8ff href=/api>/api</a>). To get the page, build the front end "
          "and rebuild posemap:</p><pre style=\"background:#222;padding:12px\">cd web &amp;&amp; npm ci &amp;&amp; npm run build\n"
          "cd .. &amp;&amp; scripts/build.sh</pre></body>",
          "text/html; charset=utf-8");
      return;
    }
    const WebAsset* a = find_web_asset(path);
    if (!a) http_fail(404, "no such page or asset: {}", path.substr(0, 100));
    res.set_header("Cache-Control", "no-cache");
    res.set_content(std::string(a->data), std::string(a->mime).c_str());
  }));
}

}  // namespace posemap::app::studio
