#include "astrometry/catalog_spec.hpp"

#include <filesystem>
#include <limits>
#include <system_error>

#include <fmt/format.h>

#include "astrometry/catalog_table_detail.hpp"
#include "astrometry/catalog_tycho2.hpp"

namespace lvmagp::astrometry {
namespace {

namespace fs = std::filesystem;
using core::ErrorCode;

template <class T>
core::Result<std::shared_ptr<const Catalog>> as_catalog(core::Result<std::shared_ptr<T>> r) {
  if (!r) return tl::unexpected(r.error());
  return std::shared_ptr<const Catalog>(std::move(*r));
}

bool starts_with(std::string_view s, std::string_view prefix) {
  return s.substr(0, prefix.size()) == prefix;
}

}  // namespace

core::Result<std::shared_ptr<const Catalog>> open_catalog(std::string_view spec,
                                                          const CatalogSpecOptions& options) {
  if (spec.empty()) return core::fail(ErrorCode::kInvalidArgument, "catalog spec is empty");
  constexpr double kAll = std::numeric_limits<double>::infinity();
  if (spec == "tycho2") return as_catalog(Tycho2Catalog::open(options.tycho2_path, kAll));
  if (starts_with(spec, "tycho2:")) {
    return as_catalog(Tycho2Catalog::open(std::string(spec.substr(7)), kAll));
  }
  if (starts_with(spec, "index:")) {
    return as_catalog(IndexCatalog::open(std::string(spec.substr(6)), options.index));
  }
  const std::string path(spec);
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    if (!fs::exists(fs::path(path) / detail::kHealpixIndexFile, ec)) {
      return core::fail(ErrorCode::kNotFound,
                        fmt::format("catalog {} is a directory without {}: not a HEALPix catalog "
                                    "(`lvmagp catalog build` writes one; for astrometry.net index "
                                    "files say index:{})",
                                    path, detail::kHealpixIndexFile, path));
    }
    return as_catalog(HealpixDirCatalog::open(path, options.healpix));
  }
  if (!fs::exists(path, ec)) {
    return core::fail(ErrorCode::kNotFound,
                      fmt::format("catalog {} not found (a spec is tycho2, tycho2:PATH, "
                                  "index:PATH, a HEALPix directory or a table file)",
                                  path));
  }
  return as_catalog(TableCatalog::open(path, options.table));
}

core::Result<std::vector<std::shared_ptr<const Catalog>>> open_catalogs(
    std::span<const std::string> specs, const CatalogSpecOptions& options) {
  std::vector<std::shared_ptr<const Catalog>> out;
  for (const std::string& spec : specs) {
    auto catalog = open_catalog(spec, options);
    if (!catalog) return core::fail(catalog.error().code, spec + ": " + catalog.error().message);
    out.push_back(std::move(*catalog));
  }
  return out;
}

}  // namespace lvmagp::astrometry
