// astrometry/catalog_csv.hpp: a user's own star list (e.g. a Gaia DR3 extract) as a Catalog.
//
// Reads a comma-separated file once into memory through the table reader (catalog_table.hpp) with
// one name per column and no epoch propagation: the first non-comment line is a header; columns
// are found by name (case-insensitive): ra, dec (ICRS degrees at epoch J2000), mag (any band;
// CsvCatalogOptions names the column), and optional pmra, pmdec (mas/yr, pmra = mu_alpha cos Dec)
// and source_id. Lines starting with '#' and blank lines are skipped; empty pm fields read as 0;
// rows with an empty RA, Dec or mag are skipped. For a Gaia export at its own epoch use
// TableCatalog. Immutable after open(); cone() is const and thread-safe.
// Failures (missing file, missing column, a field that is not a number, RA/Dec out of range) are
// core::Error values naming the file, the line and the column.
#pragma once

#include <memory>
#include <string>

#include "astrometry/catalog.hpp"
#include "astrometry/catalog_table.hpp"

namespace lvmagp::astrometry {

struct CsvCatalogOptions {
  std::string ra_column = "ra";        // degrees, [0, 360)
  std::string dec_column = "dec";      // degrees, [-90, 90]
  std::string mag_column = "mag";      // e.g. "phot_g_mean_mag" for a Gaia extract
  std::string pmra_column = "pmra";    // optional; mas/yr
  std::string pmdec_column = "pmdec";  // optional; mas/yr
  // Optional; when absent the id is the data row (0-based). Kept in the low 56 bits.
  std::string id_column = "source_id";
};

class CsvCatalog final : public Catalog {
 public:
  static core::Result<std::shared_ptr<CsvCatalog>> open(const std::string& path,
                                                        const CsvCatalogOptions& options = {});

  core::Result<std::vector<CatalogStar>> cone(const ConeQuery& query) const override;
  std::string name() const override { return "csv"; }
  std::size_t size() const { return table_->size(); }

 private:
  explicit CsvCatalog(std::shared_ptr<const TableCatalog> table) : table_(std::move(table)) {}
  std::shared_ptr<const TableCatalog> table_;
};

}  // namespace lvmagp::astrometry
