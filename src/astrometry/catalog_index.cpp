#include "astrometry/catalog_index.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <numbers>
#include <system_error>

#include <fmt/format.h>

#include "astrometry/catalog_table_detail.hpp"
#include "astrometry/star_tree.hpp"

extern "C" {
#include <astrometry/healpix.h>
}

namespace lvmagp::astrometry {
namespace {

using core::ErrorCode;
namespace fs = std::filesystem;
constexpr double kDegToRad = std::numbers::pi / 180.0;

struct IndexFile {
  std::string path;
  int healpix = -1;  // astrometry.net's numbering; -1: the whole sky
  int hpnside = 0;
  std::unique_ptr<detail::StarTreeFile> tree;  // opened at the first cone that needs it
  bool covers_cell() const { return healpix >= 0 && hpnside >= 1; }
};

// The file's HEALPIX / HPNSIDE primary-header keys (absent: the whole sky).
core::Status read_sky_keys(IndexFile& file) {
  int status = 0;
  fitsfile* raw = nullptr;
  fits_open_file(&raw, file.path.c_str(), READONLY, &status);
  if (status) {
    return core::fail(ErrorCode::kIo, fmt::format("index {} is not a readable FITS file: {}",
                                                  file.path, detail::fits_error_text(status)));
  }
  detail::FitsFile f(raw);
  int healpix = -1, hpnside = 1, key_status = 0;
  fits_read_key(raw, TINT, "HEALPIX", &healpix, nullptr, &key_status);
  if (key_status == 0) {
    // astrometry.net's own default when HPNSIDE is absent (older 4100-series files).
    int side_status = 0;
    fits_read_key(raw, TINT, "HPNSIDE", &hpnside, nullptr, &side_status);
    if (side_status != 0) hpnside = 1;
    file.healpix = healpix;
    file.hpnside = hpnside;
  }
  fits_clear_errmsg();
  return core::ok();
}

core::Result<std::vector<std::string>> index_paths(const std::string& path) {
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) return std::vector<std::string>{path};
  if (!fs::is_directory(path, ec)) {
    return core::fail(ErrorCode::kNotFound, fmt::format("index {} not found", path));
  }
  std::vector<std::string> paths;
  for (fs::directory_iterator it(path, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code type_ec;
    if (it->is_regular_file(type_ec) && it->path().extension() == ".fits") {
      paths.push_back(it->path().string());
    }
  }
  if (ec) return core::fail(ErrorCode::kIo, fmt::format("index {}: {}", path, ec.message()));
  if (paths.empty()) {
    return core::fail(ErrorCode::kNotFound,
                      fmt::format("index directory {} holds no *.fits index files", path));
  }
  std::sort(paths.begin(), paths.end());
  return paths;
}

double squared_chord(const CatalogStar& a, const CatalogStar& b) {
  auto unit = [](const CatalogStar& s, double v[3]) {
    const double ra = s.ra_deg * kDegToRad, dec = s.dec_deg * kDegToRad;
    v[0] = std::cos(dec) * std::cos(ra);
    v[1] = std::cos(dec) * std::sin(ra);
    v[2] = std::sin(dec);
  };
  double u[3], v[3];
  unit(a, u);
  unit(b, v);
  return (u[0] - v[0]) * (u[0] - v[0]) + (u[1] - v[1]) * (u[1] - v[1]) +
         (u[2] - v[2]) * (u[2] - v[2]);
}

// Drops from `fresh` the stars within radius of a star of `kept` (Note 1 of the header).
void drop_duplicates(const std::vector<CatalogStar>& kept, double radius_deg,
                     std::vector<CatalogStar>& fresh) {
  if (kept.empty() || radius_deg <= 0.0) return;
  std::vector<CatalogStar> by_dec = kept;
  std::sort(by_dec.begin(), by_dec.end(),
            [](const CatalogStar& a, const CatalogStar& b) { return a.dec_deg < b.dec_deg; });
  const double half_chord = std::sin(0.5 * radius_deg * kDegToRad);
  const double chord2 = 4.0 * half_chord * half_chord;
  std::erase_if(fresh, [&](const CatalogStar& s) {
    auto it = std::lower_bound(by_dec.begin(), by_dec.end(), s.dec_deg - radius_deg,
                               [](const CatalogStar& k, double dec) { return k.dec_deg < dec; });
    for (; it != by_dec.end() && it->dec_deg <= s.dec_deg + radius_deg; ++it) {
      if (squared_chord(*it, s) <= chord2) return true;
    }
    return false;
  });
}

}  // namespace

core::Status IndexCatalogOptions::validate() const {
  if (mag_columns.empty()) {
    return core::fail(ErrorCode::kInvalidArgument, "index mag_columns needs at least one name");
  }
  if (!(duplicate_radius_arcsec >= 0.0 && duplicate_radius_arcsec <= 60.0)) {
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("index duplicate_radius_arcsec {} must be in [0, 60]",
                                  duplicate_radius_arcsec));
  }
  return core::ok();
}

struct IndexCatalog::Impl {
  std::string path;
  IndexCatalogOptions options;
  // libastrometry is not thread-safe (star_tree.hpp); the mutex also guards the lazy opens.
  mutable std::mutex mutex;
  mutable std::vector<IndexFile> files;

  // The stars of one file inside the cone, with their ids; opens the file when needed.
  core::Result<std::vector<CatalogStar>> file_cone(std::size_t k, const ConeQuery& query) const {
    IndexFile& file = files[k];
    if (file.covers_cell() &&
        healpix_distance_to_radec(file.healpix, file.hpnside, query.ra_deg, query.dec_deg,
                                  nullptr) > query.radius_deg) {
      return std::vector<CatalogStar>{};
    }
    if (!file.tree) {
      auto tree = detail::StarTreeFile::open(file.path, options.mag_columns, "index");
      if (!tree) return tl::unexpected(tree.error());
      file.tree = std::move(*tree);
    }
    auto found = file.tree->cone(query);
    if (!found) return tl::unexpected(found.error());
    std::vector<CatalogStar> stars;
    for (const auto& t : *found) {
      if (file.covers_cell() &&
          radecdegtohealpix(t.ra_deg, t.dec_deg, file.hpnside) != file.healpix) {
        continue;  // a margin star: its own cell's file lists it
      }
      CatalogStar star;
      star.id = make_star_id(CatalogSource::kIndex, (static_cast<std::uint64_t>(k) << 32) |
                                                        static_cast<std::uint64_t>(t.row));
      star.ra_deg = t.ra_deg;
      star.dec_deg = t.dec_deg;
      star.mag = t.mag;
      stars.push_back(star);
    }
    return stars;
  }
};

IndexCatalog::IndexCatalog(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
IndexCatalog::~IndexCatalog() = default;

core::Result<std::shared_ptr<IndexCatalog>> IndexCatalog::open(const std::string& path,
                                                               const IndexCatalogOptions& options) {
  if (auto valid = options.validate(); !valid) return tl::unexpected(valid.error());
  auto paths = index_paths(path);
  if (!paths) return tl::unexpected(paths.error());
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->options = options;
  for (auto& p : *paths) {
    IndexFile file;
    file.path = std::move(p);
    if (auto s = read_sky_keys(file); !s) return tl::unexpected(s.error());
    impl->files.push_back(std::move(file));
  }
  return std::shared_ptr<IndexCatalog>(new IndexCatalog(std::move(impl)));
}

core::Result<std::vector<CatalogStar>> IndexCatalog::cone(const ConeQuery& query) const {
  if (auto valid = validate(query); !valid) return tl::unexpected(valid.error());
  std::lock_guard lock(impl_->mutex);
  std::vector<CatalogStar> stars;
  for (std::size_t k = 0; k < impl_->files.size(); ++k) {
    auto part = impl_->file_cone(k, query);
    if (!part) return tl::unexpected(part.error());
    drop_duplicates(stars, impl_->options.duplicate_radius_arcsec / 3600.0, *part);
    stars.insert(stars.end(), part->begin(), part->end());
  }
  std::sort(stars.begin(), stars.end(),
            [](const CatalogStar& a, const CatalogStar& b) { return a.id < b.id; });
  return stars;
}

std::string IndexCatalog::name() const {
  return "index:" + impl_->path;
}

std::size_t IndexCatalog::file_count() const {
  return impl_->files.size();
}

std::size_t IndexCatalog::files_open() const {
  std::lock_guard lock(impl_->mutex);
  return static_cast<std::size_t>(
      std::count_if(impl_->files.begin(), impl_->files.end(),
                    [](const IndexFile& f) { return f.tree != nullptr; }));
}

}  // namespace lvmagp::astrometry
