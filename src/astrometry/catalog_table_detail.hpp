// astrometry/catalog_table_detail.hpp: private pieces shared by the table readers and writers
// (catalog_table*.cpp, catalog_healpix.cpp). Not part of the library's interface.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <fitsio.h>

#include "astrometry/catalog_table.hpp"

namespace lvmagp::astrometry::detail {

// cfitsio's short text for a status code.
std::string fits_error_text(int status);

struct FitsCloser {
  void operator()(fitsfile* f) const {
    int status = 0;
    fits_close_file(f, &status);
  }
};
using FitsFile = std::unique_ptr<fitsfile, FitsCloser>;

// One row as read from a file; NaN marks a null field.
struct RawRow {
  double ra = 0.0, dec = 0.0, mag = 0.0;
  double pmra = 0.0, pmdec = 0.0, ref_epoch = 0.0;
  std::optional<std::uint64_t> id;
};

// Appends the row's star to table (propagated to J2000), or counts it skipped (null position or
// magnitude). where names the row for errors ("line 12", "row 12").
core::Status add_row(const RawRow& row, const std::string& path, std::string_view where,
                     const TableReadOptions& options, StarTable& table);

// Index of the first of `candidates` among `names` (case-insensitive), or -1.
int find_column(std::span<const std::string> names, const std::vector<std::string>& candidates);

// The kParse error of a required column that is missing: names the file, what the column holds,
// the names looked for and the columns the file has.
core::Error missing_column(const std::string& path, std::string_view what,
                           const std::vector<std::string>& candidates,
                           std::span<const std::string> names);

// Column positions of one table; -1 when absent.
struct ColumnMap {
  int ra = -1, dec = -1, mag = -1, pmra = -1, pmdec = -1, ref_epoch = -1, parallax = -1, id = -1;
};

// Finds the columns by name; an error when RA, Dec or mag is missing.
core::Result<ColumnMap> map_columns(const std::string& path, std::span<const std::string> names,
                                    const TableColumns& columns);

core::Result<StarTable> read_text_table(const std::string& path, TableFormat format,
                                        const TableReadOptions& options);
core::Result<StarTable> read_fits_table(const std::string& path, const TableReadOptions& options);

core::Status write_fits_table(const std::string& path, std::span<const CatalogStar> stars,
                              double ref_epoch_yr);
core::Status write_csv_table(const std::string& path, std::span<const CatalogStar> stars,
                             double ref_epoch_yr);

// The HEALPix directory's index file, its format name and version (catalog_healpix.hpp).
inline constexpr char kHealpixIndexFile[] = "index.json";
inline constexpr char kHealpixFormat[] = "lvmagp-healpix-catalog";
inline constexpr int kHealpixFormatVersion = 1;

// A cell's file, relative to the directory: "cells/n32-001234.fits".
std::string healpix_cell_file(long nside, long pixel);

// The local part of an id (its low 56 bits).
constexpr std::uint64_t local_id(std::uint64_t id) {
  return id & ((std::uint64_t{1} << 56) - 1);
}

}  // namespace lvmagp::astrometry::detail
