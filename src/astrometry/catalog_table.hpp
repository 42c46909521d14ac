// astrometry/catalog_table.hpp: star tables as exported from the Gaia archive, as a Catalog.
//
// Reads a FITS binary table (cfitsio: the first BINTABLE HDU; .fits.gz and tile-compressed .fz
// too), CSV, ECSV (`# %ECSV 1.0`; its `delimiter:`, a space by default; the column names are the
// first data line) or a plain table (whitespace or comma separated, RA Dec mag [pmra pmdec] by
// position when there is no header line). Columns are found by name, case-insensitive
// (TableColumns). Positions are ICRS degrees at the row's ref_epoch (Gaia DR3: 2016.0) and are
// propagated to J2000.0 at load (propagate_star), so every CatalogStar is at epoch J2000 like the
// other catalogs. Null, empty or NaN proper motions (Gaia's two-parameter sources) read as 0; rows
// with a null magnitude or position are skipped and counted (skipped_rows()).
// A TableCatalog is immutable after open(); cone() is const and thread-safe; it buckets the stars
// by HEALPix cell (nside 64, ~0.9 deg) so a cone costs O(stars in the cone) on a 1e6-row file.
// Failures are core::Error naming the file: kNotFound (no file), kParse (no RA/Dec/mag column,
// naming the names looked for; a field that is not a number, naming the line and column; RA/Dec
// out of range; no table in a FITS file), kIo (cfitsio's message when a table cannot be read).
//
// Notes
// 1. Parallax is not used (text tables check that it is a number): annual parallax moves a guide
//    star by at most its parallax, below 0.01" for all but a few thousand stars of the sky
//    brighter than G 17, and applying it would need the frame's time and the Earth's position,
//    which a catalog's cone search does not know.
// 2. Ids: the id column's value (Gaia source_id) in the low 56 bits of CatalogStar::id with the
//    source in the high bits (make_star_id). A Gaia source_id keeps its low 56 bits: two sources
//    can share them only when they lie in different HEALPix cells of level ~2 (tens of degrees
//    apart), never within one guide field. Without an id column the id is the data row (0-based).
#pragma once

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "astrometry/catalog.hpp"

namespace lvmagp::astrometry {

// Gaia DR3's reference epoch (Julian year) of its positions.
inline constexpr double kGaiaDr3EpochYr = 2016.0;

// Column names tried in order (case-insensitive); the first present wins. An empty list means the
// table has no such column.
struct TableColumns {
  std::vector<std::string> ra = {"ra"};                       // deg, [0, 360); required
  std::vector<std::string> dec = {"dec"};                     // deg, [-90, 90]; required
  std::vector<std::string> mag = {"phot_g_mean_mag", "mag"};  // required
  std::vector<std::string> pmra = {"pmra"};                   // mas/yr, mu_alpha cos(Dec)
  std::vector<std::string> pmdec = {"pmdec"};                 // mas/yr
  std::vector<std::string> ref_epoch = {"ref_epoch"};         // Julian year
  std::vector<std::string> parallax = {"parallax"};           // mas; read, ignored (Note 1)
  std::vector<std::string> id = {"source_id"};                // unsigned integer (Note 2)
};

enum class TableFormat { kAuto, kFits, kCsv, kEcsv, kPlain };

// "fits", "csv", "ecsv", "plain" ("auto" for kAuto).
const char* to_string(TableFormat format);

// The format a path's extension names: .fits .fit .fts (optionally .gz) and .fz are FITS, .csv
// CSV, .ecsv ECSV, anything else a plain table.
TableFormat format_of_path(const std::string& path);

struct TableReadOptions {
  TableColumns columns;
  // kAuto: by the file's extension (format_of_path).
  TableFormat format = TableFormat::kAuto;
  // Epoch of the positions when the table has no ref_epoch column (or the row's is null).
  double ref_epoch_yr = kGaiaDr3EpochYr;
  // The high 8 bits of the stars' ids.
  CatalogSource source = CatalogSource::kTable;

  // Checks the fields: a message names the field, its value and the rule it breaks.
  core::Status validate() const;
};

// What read_star_table found in a file.
struct StarTable {
  std::vector<CatalogStar> stars;  // J2000 positions, in file order
  std::size_t rows = 0;            // data rows seen
  std::size_t skipped = 0;         // rows skipped for a null magnitude or position
  bool has_id_column = false;      // false: ids are data rows
  TableFormat format = TableFormat::kAuto;
};

// Reads every row of a table file. Errors as in the header comment.
core::Result<StarTable> read_star_table(const std::string& path,
                                        const TableReadOptions& options = {});

// Writes stars as a Gaia-style table, FITS binary table (.fits, .fit, .fts, .fits.gz) or CSV
// (.csv) by extension (anything else is kInvalidArgument), replacing the file. Columns:
// source_id (the id's low 56 bits), ra, dec (deg, at ref_epoch_yr: propagated from J2000 with
// propagate_star), pmra, pmdec (mas/yr), phot_g_mean_mag, ref_epoch. read_star_table reads it
// back to the same stars (to < 1 µas). Errors: kIo naming the file.
core::Status write_catalog_table(const std::string& path, std::span<const CatalogStar> stars,
                                 double ref_epoch_yr = kGaiaDr3EpochYr);

// Stars bucketed by HEALPix cell for cone searches: the index behind TableCatalog, also used
// for the cells of a HEALPix directory (catalog_healpix.hpp). Immutable; thread-safe.
class StarBuckets {
 public:
  static constexpr long kNside = 64;
  explicit StarBuckets(std::vector<CatalogStar> stars);
  // Stars inside the cone (query valid), sorted by id.
  std::vector<CatalogStar> cone(const ConeQuery& query) const;
  std::size_t size() const { return stars_.size(); }

 private:
  std::vector<CatalogStar> stars_;     // sorted by cell
  std::vector<std::uint32_t> offset_;  // stars of cell c: [offset_[c], offset_[c + 1])
};

class TableCatalog final : public Catalog {
 public:
  // Reads a table file (read_star_table). name() is "<file name> (<n> stars)".
  static core::Result<std::shared_ptr<TableCatalog>> open(const std::string& path,
                                                          const TableReadOptions& options = {});
  // Stars already at J2000 (e.g. a simulator's sky), under the given name; stars whose RA is
  // outside [0, 360) or Dec outside [-90, 90] (NaN included) are dropped.
  static std::shared_ptr<TableCatalog> from_stars(std::vector<CatalogStar> stars, std::string name);

  core::Result<std::vector<CatalogStar>> cone(const ConeQuery& query) const override;
  std::string name() const override { return name_; }

  std::size_t size() const { return buckets_.size(); }
  // Rows skipped for a null magnitude or position.
  std::size_t skipped_rows() const { return skipped_; }
  TableFormat format() const { return format_; }

 private:
  TableCatalog(std::vector<CatalogStar> stars, std::string name, std::size_t skipped,
               TableFormat format);
  StarBuckets buckets_;
  std::string name_;
  std::size_t skipped_ = 0;
  TableFormat format_ = TableFormat::kAuto;
};

}  // namespace lvmagp::astrometry
