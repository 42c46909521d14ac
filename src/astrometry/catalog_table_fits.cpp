// The FITS binary tables of catalog_table.hpp, through cfitsio.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "astrometry/catalog_table_detail.hpp"

namespace lvmagp::astrometry::detail {
namespace {

using core::ErrorCode;

// Moves to the first binary table HDU; false when the file has none.
bool move_to_binary_table(fitsfile* f, int* status) {
  int n_hdus = 0;
  fits_get_num_hdus(f, &n_hdus, status);
  for (int hdu = 1; hdu <= n_hdus && *status == 0; ++hdu) {
    int type = 0;
    fits_movabs_hdu(f, hdu, &type, status);
    if (*status == 0 && type == BINARY_TBL) return true;
  }
  return false;
}

std::vector<std::string> column_names(fitsfile* f, int n_columns, int* status) {
  std::vector<std::string> names;
  for (int i = 1; i <= n_columns; ++i) {
    char key[FLEN_KEYWORD], value[FLEN_VALUE] = {0};
    fits_make_keyn("TTYPE", i, key, status);
    int key_status = 0;
    fits_read_key(f, TSTRING, key, value, nullptr, &key_status);
    names.emplace_back(key_status == 0 ? value : "");
  }
  return names;
}

// Reads rows [first, first + n) of one column as doubles, NaN for nulls; NaN-filled when col < 0.
core::Status read_doubles(fitsfile* f, int col, LONGLONG first, LONGLONG n, const std::string& path,
                          const std::vector<std::string>& names, std::vector<double>& out) {
  out.assign(static_cast<std::size_t>(n), std::numeric_limits<double>::quiet_NaN());
  if (col < 0) return core::ok();
  int status = 0, any_null = 0;
  double null_value = std::numeric_limits<double>::quiet_NaN();
  fits_read_col(f, TDOUBLE, col + 1, first, 1, n, &null_value, out.data(), &any_null, &status);
  if (status) {
    return core::fail(ErrorCode::kIo,
                      fmt::format("catalog table {}: cannot read column '{}' (rows {}-{}): {}",
                                  path, names[col], first, first + n - 1, fits_error_text(status)));
  }
  return core::ok();
}

core::Status read_ids(fitsfile* f, int col, LONGLONG first, LONGLONG n, const std::string& path,
                      const std::vector<std::string>& names, std::vector<LONGLONG>& out) {
  out.assign(static_cast<std::size_t>(n), -1);
  if (col < 0) return core::ok();
  int status = 0, any_null = 0;
  LONGLONG null_value = -1;  // Gaia's source_id is never negative
  fits_read_col(f, TLONGLONG, col + 1, first, 1, n, &null_value, out.data(), &any_null, &status);
  if (status) {
    return core::fail(ErrorCode::kIo,
                      fmt::format("catalog table {}: cannot read column '{}' (rows {}-{}): {}",
                                  path, names[col], first, first + n - 1, fits_error_text(status)));
  }
  return core::ok();
}

}  // namespace

std::string fits_error_text(int status) {
  char text[FLEN_STATUS] = {0};
  fits_get_errstatus(status, text);
  fits_clear_errmsg();
  return text;
}

core::Result<StarTable> read_fits_table(const std::string& path, const TableReadOptions& options) {
  int status = 0;
  fitsfile* raw = nullptr;
  fits_open_file(&raw, path.c_str(), READONLY, &status);
  if (status) {
    return core::fail(ErrorCode::kIo,
                      fmt::format("catalog table {} is not a readable FITS file: {}", path,
                                  fits_error_text(status)));
  }
  FitsFile f(raw);
  if (!move_to_binary_table(raw, &status)) {
    if (status) {
      return core::fail(ErrorCode::kIo,
                        fmt::format("catalog table {}: {}", path, fits_error_text(status)));
    }
    return core::fail(ErrorCode::kParse,
                      fmt::format("catalog table {} has no binary table HDU", path));
  }
  LONGLONG n_rows = 0;
  int n_columns = 0;
  fits_get_num_rowsll(raw, &n_rows, &status);
  fits_get_num_cols(raw, &n_columns, &status);
  const auto names = column_names(raw, n_columns, &status);
  if (status) {
    return core::fail(ErrorCode::kIo,
                      fmt::format("catalog table {}: {}", path, fits_error_text(status)));
  }
  auto map = map_columns(path, names, options.columns);
  if (!map) return tl::unexpected(map.error());

  StarTable table;
  table.has_id_column = map->id >= 0;
  constexpr LONGLONG kChunk = 65536;
  // NAXIS2 of a corrupt file may be anything: grow with the rows actually read.
  table.stars.reserve(static_cast<std::size_t>(std::min(n_rows, kChunk)));
  std::vector<double> ra, dec, mag, pmra, pmdec, epoch;
  std::vector<LONGLONG> ids;
  for (LONGLONG first = 1; first <= n_rows; first += kChunk) {
    const LONGLONG n = std::min(kChunk, n_rows - first + 1);
    for (auto [col, out] : {std::pair{map->ra, &ra}, std::pair{map->dec, &dec},
                            std::pair{map->mag, &mag}, std::pair{map->pmra, &pmra},
                            std::pair{map->pmdec, &pmdec}, std::pair{map->ref_epoch, &epoch}}) {
      if (auto s = read_doubles(raw, col, first, n, path, names, *out); !s) {
        return tl::unexpected(s.error());
      }
    }
    if (auto s = read_ids(raw, map->id, first, n, path, names, ids); !s) {
      return tl::unexpected(s.error());
    }
    for (LONGLONG i = 0; i < n; ++i) {
      const auto k = static_cast<std::size_t>(i);
      RawRow row{ra[k], dec[k], mag[k], pmra[k], pmdec[k], epoch[k], std::nullopt};
      if (ids[k] >= 0) row.id = static_cast<std::uint64_t>(ids[k]);
      if (auto s = add_row(row, path, fmt::format("row {}", first + i), options, table); !s) {
        return tl::unexpected(s.error());
      }
    }
  }
  return table;
}

core::Status write_fits_table(const std::string& path, std::span<const CatalogStar> stars,
                              double ref_epoch_yr) {
  int status = 0;
  fitsfile* raw = nullptr;
  const std::string name = "!" + path;  // '!': replace an existing file
  fits_create_file(&raw, name.c_str(), &status);
  if (status) {
    return core::fail(ErrorCode::kIo, fmt::format("cannot create catalog table {}: {}", path,
                                                  fits_error_text(status)));
  }
  FitsFile f(raw);
  char c_id[] = "source_id", c_ra[] = "ra", c_dec[] = "dec", c_pmra[] = "pmra", c_pmdec[] = "pmdec",
       c_mag[] = "phot_g_mean_mag", c_epoch[] = "ref_epoch";
  char f_k[] = "1K", f_d[] = "1D";
  char u_none[] = "", u_deg[] = "deg", u_mas[] = "mas.yr**-1", u_mag[] = "mag", u_yr[] = "yr";
  char* ttype[] = {c_id, c_ra, c_dec, c_pmra, c_pmdec, c_mag, c_epoch};
  char* tform[] = {f_k, f_d, f_d, f_d, f_d, f_d, f_d};
  char* tunit[] = {u_none, u_deg, u_deg, u_mas, u_mas, u_mag, u_yr};
  char extname[] = "CATALOG";
  fits_create_tbl(raw, BINARY_TBL, 0, 7, ttype, tform, tunit, extname, &status);

  const std::size_t n = stars.size();
  std::vector<LONGLONG> id(n);
  std::vector<double> ra(n), dec(n), pmra(n), pmdec(n), mag(n), epoch(n, ref_epoch_yr);
  const double years = ref_epoch_yr - kCatalogEpochYr;
  for (std::size_t i = 0; i < n; ++i) {
    const CatalogStar s = propagate_star(stars[i], years);
    id[i] = static_cast<LONGLONG>(local_id(s.id));
    ra[i] = s.ra_deg;
    dec[i] = s.dec_deg;
    pmra[i] = s.pmra_mas_yr;
    pmdec[i] = s.pmdec_mas_yr;
    mag[i] = s.mag;
  }
  if (n > 0) {
    const auto rows = static_cast<LONGLONG>(n);
    fits_write_col(raw, TLONGLONG, 1, 1, 1, rows, id.data(), &status);
    int col = 2;
    for (auto* column : {&ra, &dec, &pmra, &pmdec, &mag, &epoch}) {
      fits_write_col(raw, TDOUBLE, col++, 1, 1, rows, column->data(), &status);
    }
  }
  raw = f.release();
  fits_close_file(raw, &status);
  if (status) {
    return core::fail(ErrorCode::kIo, fmt::format("cannot write catalog table {}: {}", path,
                                                  fits_error_text(status)));
  }
  return core::ok();
}

}  // namespace lvmagp::astrometry::detail
