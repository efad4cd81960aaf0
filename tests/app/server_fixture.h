// The studio server in-process on a free port, and clients to it, for the
// application layer's tests (server, guard, one schema).
#pragma once

// Eigen (via app/server.h) before httplib.h: glibc's <resolv.h>, which
// httplib includes, defines a macro _res that breaks Eigen's headers.
#include "app/server.h"

#include <httplib.h>

#include <cstddef>

namespace posemap::testing {

struct ServerFixture {
  app::StudioServer server;
  int port = 0;
  explicit ServerFixture(std::size_t max_body) : server(options(max_body)) { port = server.start(); }
  explicit ServerFixture(const app::ServerOptions& o) : server(o) { port = server.start(); }
  // A client that sends the server's access token (Authorization: Bearer).
  httplib::Client client(int timeout_s = 60) const {
    httplib::Client c = anonymous_client(timeout_s);
    if (!server.token().empty()) c.set_bearer_token_auth(server.token());
    return c;
  }
  // One without it: the API answers 401.
  httplib::Client anonymous_client(int timeout_s = 60) const {
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(timeout_s, 0);
    c.set_connection_timeout(timeout_s, 0);
    return c;
  }
  static app::ServerOptions options(std::size_t max_body) {
    app::ServerOptions o;
    o.port = 0;
    o.quiet = true;
    o.max_body = max_body;
    return o;
  }
};

}  // namespace posemap::testing
