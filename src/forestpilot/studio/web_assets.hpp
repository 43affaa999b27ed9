// The studio's page (src/forestpilot/studio/web/), compiled into the binary by
// embed_web_assets.cmake: the server needs no files installed beside it.
#pragma once

#include <span>
#include <string_view>

namespace forestpilot::studio {

struct WebAsset {
  std::string_view path;          // "/index.html", "/studio.js", ...
  std::string_view content_type;  // "text/html; charset=utf-8", ...
  std::string_view body;
};

std::span<const WebAsset> web_assets();

}  // namespace forestpilot::studio
