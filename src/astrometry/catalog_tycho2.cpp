#include "astrometry/catalog_tycho2.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <string>

#include <fmt/format.h>

#include "astrometry/star_tree.hpp"

namespace lvmagp::astrometry {

struct Tycho2Catalog::Impl {
  double faint_limit_mag = 0.0;
  std::unique_ptr<detail::StarTreeFile> file;
  // libastrometry is not thread-safe (star_tree.hpp): every call into it holds this mutex.
  mutable std::mutex mutex;
};

Tycho2Catalog::Tycho2Catalog(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Tycho2Catalog::~Tycho2Catalog() = default;

core::Result<std::shared_ptr<Tycho2Catalog>> Tycho2Catalog::open(const std::string& path,
                                                                 double faint_limit_mag) {
  if (std::isnan(faint_limit_mag)) {
    return core::fail(core::ErrorCode::kInvalidArgument, "Tycho-2 faint_limit_mag is NaN");
  }
  const std::string mag_column[] = {"MAG_VT"};
  auto file = detail::StarTreeFile::open(
      path, mag_column, "Tycho-2 index",
      " (install astrometry-data-tycho2-07-littleendian, scripts/setup.sh)");
  if (!file) return tl::unexpected(file.error());
  auto impl = std::make_unique<Impl>();
  impl->faint_limit_mag = faint_limit_mag;
  impl->file = std::move(*file);
  return std::shared_ptr<Tycho2Catalog>(new Tycho2Catalog(std::move(impl)));
}

std::size_t Tycho2Catalog::size() const {
  return impl_->file->size();
}

const std::string& Tycho2Catalog::path() const {
  return impl_->file->path();
}

core::Result<std::vector<CatalogStar>> Tycho2Catalog::cone(const ConeQuery& query) const {
  if (auto valid = validate(query); !valid) return tl::unexpected(valid.error());
  core::Result<std::vector<detail::TreeStar>> found;
  {
    std::lock_guard lock(impl_->mutex);
    found = impl_->file->cone(query);
  }
  if (!found) return tl::unexpected(found.error());
  std::vector<CatalogStar> stars;
  stars.reserve(found->size());
  for (const auto& t : *found) {
    if (!(t.mag < impl_->faint_limit_mag)) continue;
    CatalogStar star;
    star.id = make_star_id(CatalogSource::kTycho2, static_cast<std::uint64_t>(t.row));
    star.ra_deg = t.ra_deg;
    star.dec_deg = t.dec_deg;
    star.mag = t.mag;
    stars.push_back(star);
  }
  std::sort(stars.begin(), stars.end(),
            [](const CatalogStar& a, const CatalogStar& b) { return a.id < b.id; });
  return stars;
}

}  // namespace lvmagp::astrometry
