#include "astrometry/catalog_tycho2.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <numbers>
#include <system_error>

#include <fmt/format.h>

extern "C" {
#include <astrometry/starkd.h>
}

namespace lvmagp::astrometry {
namespace {

constexpr char kMagColumn[] = "MAG_VT";
constexpr double kDegToRad = std::numbers::pi / 180.0;

// Owns a malloc'ed array returned by libastrometry.
template <class T>
struct CFree {
  T* ptr = nullptr;
  ~CFree() { std::free(ptr); }
};

bool has_column(startree_t* tree, const char* name) {
  if (!startree_has_tagalong(tree)) return false;
  const int n = startree_get_tagalong_N_columns(tree);
  for (int i = 0; i < n; ++i) {
    const char* column = startree_get_tagalong_column_name(tree, i);
    if (column != nullptr && std::strcmp(column, name) == 0) return true;
  }
  return false;
}

}  // namespace

struct Tycho2Catalog::Impl {
  std::string path;
  double faint_limit_mag = 0.0;
  anqfits_t* fits = nullptr;
  startree_t* tree = nullptr;
  // libastrometry's kd-tree search and tag-along reads share file buffers and a global error
  // stack; nothing documents them as thread-safe, so every call into it holds this mutex.
  mutable std::mutex mutex;

  // startree_open(path) leaks its anqfits_t (~100 kB per open, LeakSanitizer, libastrometry
  // 0.93): so the file is opened here and closed after the tree.
  ~Impl() {
    if (tree != nullptr) startree_close(tree);
    if (fits != nullptr) anqfits_close(fits);
  }
};

Tycho2Catalog::Tycho2Catalog(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Tycho2Catalog::~Tycho2Catalog() = default;

core::Result<std::shared_ptr<Tycho2Catalog>> Tycho2Catalog::open(const std::string& path,
                                                                 double faint_limit_mag) {
  using core::ErrorCode;
  if (std::isnan(faint_limit_mag)) {
    return core::fail(ErrorCode::kInvalidArgument, "Tycho-2 faint_limit_mag is NaN");
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return core::fail(ErrorCode::kNotFound,
                      fmt::format("Tycho-2 index {} not found (install "
                                  "astrometry-data-tycho2-07-littleendian, scripts/setup.sh)",
                                  path));
  }
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->faint_limit_mag = faint_limit_mag;
  impl->fits = anqfits_open(path.c_str());
  if (impl->fits != nullptr) impl->tree = startree_open_fits(impl->fits);
  if (impl->tree == nullptr || impl->tree->tree == nullptr || startree_N(impl->tree) <= 0 ||
      startree_D(impl->tree) != 3) {
    return core::fail(ErrorCode::kIo,
                      fmt::format("Tycho-2 index {} is not a readable astrometry.net star "
                                  "kd-tree (corrupt or truncated file?)",
                                  path));
  }
  if (!has_column(impl->tree, kMagColumn)) {
    return core::fail(ErrorCode::kParse,
                      fmt::format("Tycho-2 index {} has no {} tag-along column", path, kMagColumn));
  }
  return std::shared_ptr<Tycho2Catalog>(new Tycho2Catalog(std::move(impl)));
}

std::size_t Tycho2Catalog::size() const {
  return static_cast<std::size_t>(startree_N(impl_->tree));
}

const std::string& Tycho2Catalog::path() const {
  return impl_->path;
}

core::Result<std::vector<CatalogStar>> Tycho2Catalog::cone(const ConeQuery& query) const {
  if (auto valid = validate(query); !valid) return tl::unexpected(valid.error());

  const double ra = query.ra_deg * kDegToRad;
  const double dec = query.dec_deg * kDegToRad;
  const double centre[3] = {std::cos(dec) * std::cos(ra), std::cos(dec) * std::sin(ra),
                            std::sin(dec)};
  // Squared chord length of the radius: exact at all radii, unlike 1 - cos(r) near 0.
  const double half_chord = std::sin(0.5 * query.radius_deg * kDegToRad);
  const double chord2 = 4.0 * half_chord * half_chord;

  CFree<double> xyz;
  CFree<int> indices;
  double* mags = nullptr;
  int n = 0;
  {
    std::lock_guard lock(impl_->mutex);
    startree_search_for(impl_->tree, centre, chord2, &xyz.ptr, nullptr, &indices.ptr, &n);
    if (n > 0) mags = startree_get_data_column(impl_->tree, kMagColumn, indices.ptr, n);
  }
  if (n > 0 && mags == nullptr) {
    return core::fail(core::ErrorCode::kIo,
                      fmt::format("Tycho-2 index {}: reading {} failed", impl_->path, kMagColumn));
  }

  std::vector<CatalogStar> stars;
  stars.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double mag = mags[i];
    if (!(mag <= query.mag_limit) || !(mag < impl_->faint_limit_mag)) continue;
    const double* v = xyz.ptr + 3 * i;
    double ra_deg = std::atan2(v[1], v[0]) / kDegToRad;
    if (ra_deg < 0.0) ra_deg += 360.0;
    if (ra_deg >= 360.0) ra_deg -= 360.0;
    CatalogStar star;
    star.id = make_star_id(CatalogSource::kTycho2, static_cast<std::uint64_t>(indices.ptr[i]));
    star.ra_deg = ra_deg;
    star.dec_deg = std::atan2(v[2], std::hypot(v[0], v[1])) / kDegToRad;
    star.mag = mag;
    stars.push_back(star);
  }
  if (mags != nullptr) {
    std::lock_guard lock(impl_->mutex);
    startree_free_data_column(impl_->tree, mags);
  }
  std::sort(stars.begin(), stars.end(),
            [](const CatalogStar& a, const CatalogStar& b) { return a.id < b.id; });
  return stars;
}

}  // namespace lvmagp::astrometry
