#include "lvmagp/sky_catalog.hpp"

#include <stdlib.h>

#include <filesystem>
#include <system_error>

#include "astrometry/catalog_spec.hpp"
#include "sim/sky_export.hpp"

namespace lvmagp::app {

core::Result<std::shared_ptr<const astrometry::Catalog>> exported_sky_catalog(
    const astrometry::Catalog& sky, const std::vector<astrometry::ConeQuery>& cones,
    std::uint64_t seed, const std::string& keep_dir) {
  sim::SkyExportOptions eo;
  eo.seed = seed;
  auto stars = sim::export_sky(sky, cones, eo);
  if (!stars) return tl::unexpected(stars.error());
  std::filesystem::path dir = keep_dir;
  std::string scratch;
  if (dir.empty()) {
    scratch = (std::filesystem::temp_directory_path() / "lvmagp-sky-XXXXXX").string();
    if (::mkdtemp(scratch.data()) == nullptr)
      return core::fail(core::ErrorCode::kIo, "cannot create a temporary directory " + scratch);
    dir = scratch;
  }
  // The scratch directory goes on every path out of here.
  const std::unique_ptr<const std::string, void (*)(const std::string*)> remove(
      &scratch, [](const std::string* d) {
        std::error_code ec;
        if (!d->empty()) std::filesystem::remove_all(*d, ec);
      });
  const std::string path = (dir / "sky_export.fits").string();
  if (auto w = astrometry::write_catalog_table(path, *stars); !w) return tl::unexpected(w.error());
  return astrometry::open_catalog(path);
}

core::Result<std::vector<std::shared_ptr<const astrometry::Catalog>>> guider_catalogs(
    const astrometry::Catalog& sky, const std::vector<astrometry::ConeQuery>& cones,
    std::uint64_t seed, const std::string& keep_dir, const core::ObservatoryConfig& config) {
  if (config.catalogs != core::ObservatoryConfig{}.catalogs)
    return astrometry::open_catalogs(config.catalogs);
  auto exported = exported_sky_catalog(sky, cones, seed, keep_dir);
  if (!exported) return tl::unexpected(exported.error());
  return std::vector<std::shared_ptr<const astrometry::Catalog>>{std::move(*exported)};
}

}  // namespace lvmagp::app
