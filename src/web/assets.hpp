// web/assets.hpp: the files of `lvmagp web`'s page (src/web/assets/: index.html, app.js,
// style.css, the vendored uPlot), compiled into the binary as bytes, so the page needs no files on
// disk and no network. cmake/embed_assets.cmake generates the definitions at build time.
// Paths: "/" is index.html; every other file is "/assets/<path under src/web/assets/>", e.g.
// "/assets/app.js", "/assets/vendor/uplot/uPlot.iife.min.js".
// Content types go by extension (html, js, css, json, svg, png, ico; md, txt and none as
// text/plain; text types with "; charset=utf-8"), ready for a Content-Type header.
// Lifetime: every view points into static storage and stays valid for the whole program.
// Threads: read-only data, safe from any thread. Failure: find_asset returns nullptr.
#pragma once

#include <span>
#include <string_view>

namespace lvmagp::web {

struct Asset {
  std::string_view path;          // the URL path: "/" or "/assets/<relative path>"
  std::string_view content_type;  // e.g. "text/javascript; charset=utf-8"
  std::string_view body;          // the file's bytes, unchanged
};

// The asset served at `path` (exact match, no query string), or nullptr when there is none.
const Asset* find_asset(std::string_view path);

// Every asset, sorted by file name under src/web/assets/.
std::span<const Asset> all_assets();

}  // namespace lvmagp::web
