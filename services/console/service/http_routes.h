#pragma once
// The console's HTTP side (GET only, on the WebSocket's port):
//   /, /index.html, /console.js, /console.css   the page (embedded at build time)
//   /api/reports                                 run reports as JSON (token or view mode)
//   /reports/<run>/<file>                        a report's files (token or view mode)
// Paths are confined to reports_dir (no "..", no symlink escape).
#include <string>
#include <string_view>

#include "service/gateway.h"

namespace semvs::console {

HttpReply ServeHttp(const std::string& target, bool authorized, const std::string& reports_dir);

// The embedded page files (generated from web/ by cmake/embed_web.cmake).
struct WebAsset {
  const char* path;
  const char* content_type;
  const unsigned char* data;
  size_t size;
};
const WebAsset* FindWebAsset(std::string_view path);

}  // namespace semvs::console
