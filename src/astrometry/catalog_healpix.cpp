#include "astrometry/catalog_healpix.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <list>
#include <map>
#include <mutex>
#include <system_error>
#include <unordered_map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "astrometry/catalog_table_detail.hpp"
#include "astrometry/healpix_cells.hpp"

namespace lvmagp::astrometry {
namespace {

using core::ErrorCode;
namespace fs = std::filesystem;

struct CellEntry {
  std::string file;  // absolute
  std::size_t n_stars = 0;
};

struct Index {
  long nside = 0;
  double max_mag = 0.0;
  std::size_t n_stars = 0;
  std::map<long, CellEntry> cells;
};

// One cached cell: its stars sorted by Dec, so a cone scans only its Dec band.
using CellStars = std::shared_ptr<const std::vector<CatalogStar>>;

core::Result<Index> parse_index(const std::string& dir, const nlohmann::json& j) {
  const std::string where = (fs::path(dir) / detail::kHealpixIndexFile).string();
  auto bad = [&where](const std::string& what) {
    return core::fail(ErrorCode::kParse, fmt::format("HEALPix catalog {}: {}", where, what));
  };
  if (!j.is_object() || j.value("format", "") != detail::kHealpixFormat) {
    return bad(fmt::format("'format' is not \"{}\"", detail::kHealpixFormat));
  }
  if (j.value("version", 0) != detail::kHealpixFormatVersion) {
    return bad(fmt::format("'version' {} is not {}", j.value("version", 0),
                           detail::kHealpixFormatVersion));
  }
  if (j.value("ordering", "") != "NESTED") return bad("'ordering' is not \"NESTED\"");
  Index index;
  index.nside = j.value("nside", 0L);
  if (!valid_healpix_nside(index.nside)) {
    return bad(fmt::format("'nside' {} is not a power of two in [1, 8192]", index.nside));
  }
  index.max_mag = j.value("max_mag", 0.0);
  if (!j.contains("cells") || !j["cells"].is_array()) return bad("no 'cells' array");
  const long n_cells = 12 * index.nside * index.nside;
  for (const auto& c : j["cells"]) {
    const long pixel = c.value("pixel", -1L);
    if (pixel < 0 || pixel >= n_cells) {
      return bad(fmt::format("a cell's 'pixel' {} is not in [0, {})", pixel, n_cells));
    }
    CellEntry entry;
    entry.file = (fs::path(dir) / c.value("file", "")).string();
    entry.n_stars = c.value("n_stars", std::size_t{0});
    if (c.value("file", "").empty()) return bad(fmt::format("cell {} has no 'file'", pixel));
    index.n_stars += entry.n_stars;
    index.cells[pixel] = std::move(entry);
  }
  return index;
}

core::Result<Index> read_index(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return core::fail(ErrorCode::kNotFound,
                      fmt::format("HEALPix catalog directory {} not found", dir));
  }
  const fs::path path = fs::path(dir) / detail::kHealpixIndexFile;
  std::ifstream in(path);
  if (!in) {
    return core::fail(ErrorCode::kNotFound,
                      fmt::format("HEALPix catalog directory {} has no {} (write one with "
                                  "`lvmagp catalog build`)",
                                  dir, detail::kHealpixIndexFile));
  }
  // nlohmann-json throws on malformed text: caught here, at the adapter.
  try {
    return parse_index(dir, nlohmann::json::parse(in));
  } catch (const nlohmann::json::exception& e) {
    return core::fail(ErrorCode::kParse,
                      fmt::format("HEALPix catalog {} is malformed: {}", path.string(), e.what()));
  }
}

core::Result<CellStars> load_cell(const CellEntry& entry) {
  std::error_code ec;
  if (!fs::is_regular_file(entry.file, ec)) {
    return core::fail(
        ErrorCode::kNotFound,
        fmt::format("HEALPix catalog cell file {} (listed in index.json) is missing", entry.file));
  }
  TableReadOptions options;
  options.format = TableFormat::kFits;
  options.ref_epoch_yr = kCatalogEpochYr;
  auto table = read_star_table(entry.file, options);
  if (!table) return tl::unexpected(table.error());
  std::sort(table->stars.begin(), table->stars.end(),
            [](const CatalogStar& a, const CatalogStar& b) { return a.dec_deg < b.dec_deg; });
  return std::make_shared<const std::vector<CatalogStar>>(std::move(table->stars));
}

}  // namespace

core::Status HealpixDirOptions::validate() const {
  if (max_cached_stars < 1) {
    return core::fail(ErrorCode::kInvalidArgument, "HEALPix catalog max_cached_stars must be >= 1");
  }
  return core::ok();
}

struct HealpixDirCatalog::Impl {
  std::string dir;
  HealpixDirOptions options;
  Index index;

  // Least recently used at the back.
  struct Cached {
    CellStars stars;
    std::list<long>::iterator position;
  };
  mutable std::mutex mutex;
  mutable std::list<long> recency;
  mutable std::unordered_map<long, Cached> cache;
  mutable HealpixCacheStats stats;

  // The cell's stars, from the cache or its file; caller holds the mutex.
  core::Result<CellStars> cell(long pixel, const CellEntry& entry) const {
    if (auto it = cache.find(pixel); it != cache.end()) {
      recency.splice(recency.begin(), recency, it->second.position);
      return it->second.stars;
    }
    auto stars = load_cell(entry);
    if (!stars) return stars;
    ++stats.cells_loaded;
    recency.push_front(pixel);
    cache[pixel] = Cached{*stars, recency.begin()};
    stats.cached_stars += (*stars)->size();
    // The caller holds its own reference, so a cell evicted at once still answers this cone.
    while (stats.cached_stars > options.max_cached_stars && !recency.empty()) {
      auto victim = cache.find(recency.back());
      stats.cached_stars -= victim->second.stars->size();
      cache.erase(victim);
      recency.pop_back();
    }
    stats.cells_cached = cache.size();
    return stars;
  }
};

HealpixDirCatalog::HealpixDirCatalog(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
HealpixDirCatalog::~HealpixDirCatalog() = default;

core::Result<std::shared_ptr<HealpixDirCatalog>> HealpixDirCatalog::open(
    const std::string& dir, const HealpixDirOptions& options) {
  if (auto valid = options.validate(); !valid) return tl::unexpected(valid.error());
  auto index = read_index(dir);
  if (!index) return tl::unexpected(index.error());
  auto impl = std::make_unique<Impl>();
  impl->dir = dir;
  impl->options = options;
  impl->index = std::move(*index);
  return std::shared_ptr<HealpixDirCatalog>(new HealpixDirCatalog(std::move(impl)));
}

core::Result<std::vector<CatalogStar>> HealpixDirCatalog::cone(const ConeQuery& query) const {
  if (auto valid = validate(query); !valid) return tl::unexpected(valid.error());
  const ConeTest test(query);
  std::vector<CatalogStar> out;
  std::lock_guard lock(impl_->mutex);
  for (long pixel : healpix_cells_in_cone(impl_->index.nside, query)) {
    auto entry = impl_->index.cells.find(pixel);
    if (entry == impl_->index.cells.end()) continue;  // an empty cell has no file
    auto stars = impl_->cell(pixel, entry->second);
    if (!stars) return tl::unexpected(stars.error());
    const auto& cell = **stars;
    auto it = std::lower_bound(cell.begin(), cell.end(), query.dec_deg - query.radius_deg,
                               [](const CatalogStar& s, double dec) { return s.dec_deg < dec; });
    for (; it != cell.end() && it->dec_deg <= query.dec_deg + query.radius_deg; ++it) {
      if (test.accepts(*it)) out.push_back(*it);
    }
  }
  std::sort(out.begin(), out.end(),
            [](const CatalogStar& a, const CatalogStar& b) { return a.id < b.id; });
  return out;
}

std::string HealpixDirCatalog::name() const {
  return fmt::format("healpix:{} (nside {})", impl_->dir, impl_->index.nside);
}

long HealpixDirCatalog::nside() const {
  return impl_->index.nside;
}
double HealpixDirCatalog::max_mag() const {
  return impl_->index.max_mag;
}
std::size_t HealpixDirCatalog::size() const {
  return impl_->index.n_stars;
}

HealpixCacheStats HealpixDirCatalog::stats() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->stats;
}

namespace detail {

std::string healpix_cell_file(long nside, long pixel) {
  return fmt::format("cells/n{}-{:06d}.fits", nside, pixel);
}

}  // namespace detail
}  // namespace lvmagp::astrometry
