#include "astrometry/catalog_csv.hpp"

namespace lvmagp::astrometry {

core::Result<std::shared_ptr<CsvCatalog>> CsvCatalog::open(const std::string& path,
                                                           const CsvCatalogOptions& options) {
  TableReadOptions table;
  table.format = TableFormat::kCsv;
  table.source = CatalogSource::kCsv;
  table.ref_epoch_yr = kCatalogEpochYr;
  auto one = [](const std::string& name) {
    return name.empty() ? std::vector<std::string>{} : std::vector<std::string>{name};
  };
  table.columns.ra = one(options.ra_column);
  table.columns.dec = one(options.dec_column);
  table.columns.mag = one(options.mag_column);
  table.columns.pmra = one(options.pmra_column);
  table.columns.pmdec = one(options.pmdec_column);
  table.columns.id = one(options.id_column);
  table.columns.ref_epoch = {};  // positions are J2000 (the header comment)
  table.columns.parallax = {};
  auto catalog = TableCatalog::open(path, table);
  if (!catalog) return tl::unexpected(catalog.error());
  return std::shared_ptr<CsvCatalog>(new CsvCatalog(std::move(*catalog)));
}

core::Result<std::vector<CatalogStar>> CsvCatalog::cone(const ConeQuery& query) const {
  return table_->cone(query);
}

}  // namespace lvmagp::astrometry
