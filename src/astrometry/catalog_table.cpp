#include "astrometry/catalog_table.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <system_error>

#include <fmt/format.h>

#include "astrometry/catalog_table_detail.hpp"
#include "astrometry/healpix_cells.hpp"

namespace lvmagp::astrometry {
namespace {

using core::ErrorCode;

bool iequal(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

bool ends_with_nocase(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && iequal(s.substr(s.size() - suffix.size()), suffix);
}

std::string quoted_list(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "'" : ", '") + n + "'";
  return out.empty() ? "no names" : out;
}

}  // namespace

const char* to_string(TableFormat format) {
  switch (format) {
    case TableFormat::kAuto:
      return "auto";
    case TableFormat::kFits:
      return "fits";
    case TableFormat::kCsv:
      return "csv";
    case TableFormat::kEcsv:
      return "ecsv";
    case TableFormat::kPlain:
      return "plain";
  }
  return "?";
}

TableFormat format_of_path(const std::string& path) {
  for (const char* ext : {".fits", ".fit", ".fts", ".fits.gz", ".fit.gz", ".fts.gz", ".fz"}) {
    if (ends_with_nocase(path, ext)) return TableFormat::kFits;
  }
  if (ends_with_nocase(path, ".csv")) return TableFormat::kCsv;
  if (ends_with_nocase(path, ".ecsv")) return TableFormat::kEcsv;
  return TableFormat::kPlain;
}

core::Status TableReadOptions::validate() const {
  if (!std::isfinite(ref_epoch_yr) || ref_epoch_yr < 1000.0 || ref_epoch_yr > 3000.0) {
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("table ref_epoch_yr {} must be a Julian year in [1000, 3000]", ref_epoch_yr));
  }
  for (auto [list, field] : {std::pair{&columns.ra, "ra"}, std::pair{&columns.dec, "dec"},
                             std::pair{&columns.mag, "mag"}}) {
    if (list->empty()) {
      return core::fail(ErrorCode::kInvalidArgument,
                        fmt::format("table columns.{} needs at least one name", field));
    }
  }
  return core::ok();
}

core::Result<StarTable> read_star_table(const std::string& path, const TableReadOptions& options) {
  if (auto valid = options.validate(); !valid) return tl::unexpected(valid.error());
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return core::fail(ErrorCode::kNotFound, fmt::format("catalog table {} not found", path));
  }
  const TableFormat format =
      options.format == TableFormat::kAuto ? format_of_path(path) : options.format;
  auto table = format == TableFormat::kFits ? detail::read_fits_table(path, options)
                                            : detail::read_text_table(path, format, options);
  if (table) table->format = format;
  return table;
}

core::Status write_catalog_table(const std::string& path, std::span<const CatalogStar> stars,
                                 double ref_epoch_yr) {
  if (!std::isfinite(ref_epoch_yr)) {
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("catalog table {}: ref_epoch_yr {} is not finite", path, ref_epoch_yr));
  }
  switch (format_of_path(path)) {
    case TableFormat::kFits:
      if (ends_with_nocase(path, ".fz")) break;  // cfitsio writes tile compression for images only
      return detail::write_fits_table(path, stars, ref_epoch_yr);
    case TableFormat::kCsv:
      return detail::write_csv_table(path, stars, ref_epoch_yr);
    default:
      break;
  }
  return core::fail(
      ErrorCode::kInvalidArgument,
      fmt::format("catalog table {}: write .fits, .fit, .fts, .fits.gz or .csv", path));
}

namespace detail {

int find_column(std::span<const std::string> names, const std::vector<std::string>& candidates) {
  for (const auto& want : candidates) {
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (iequal(names[i], want)) return static_cast<int>(i);
    }
  }
  return -1;
}

core::Error missing_column(const std::string& path, std::string_view what,
                           const std::vector<std::string>& candidates,
                           std::span<const std::string> names) {
  std::string have;
  for (std::size_t i = 0; i < names.size() && i < 30; ++i) have += (i ? ", " : "") + names[i];
  if (names.size() > 30) have += ", ...";
  return core::Error{ErrorCode::kParse,
                     fmt::format("catalog table {}: no {} column (looked for {}); its columns: {}",
                                 path, what, quoted_list(candidates), have)};
}

core::Result<ColumnMap> map_columns(const std::string& path, std::span<const std::string> names,
                                    const TableColumns& columns) {
  ColumnMap m;
  m.ra = find_column(names, columns.ra);
  m.dec = find_column(names, columns.dec);
  m.mag = find_column(names, columns.mag);
  if (m.ra < 0) return tl::unexpected(missing_column(path, "RA", columns.ra, names));
  if (m.dec < 0) return tl::unexpected(missing_column(path, "Dec", columns.dec, names));
  if (m.mag < 0) return tl::unexpected(missing_column(path, "magnitude", columns.mag, names));
  m.pmra = find_column(names, columns.pmra);
  m.pmdec = find_column(names, columns.pmdec);
  m.ref_epoch = find_column(names, columns.ref_epoch);
  m.parallax = find_column(names, columns.parallax);
  m.id = find_column(names, columns.id);
  return m;
}

core::Status add_row(const RawRow& row, const std::string& path, std::string_view where,
                     const TableReadOptions& options, StarTable& table) {
  const std::size_t data_row = table.rows++;
  if (std::isnan(row.ra) || std::isnan(row.dec) || std::isnan(row.mag)) {
    ++table.skipped;
    return core::ok();
  }
  if (!(row.ra >= 0.0 && row.ra < 360.0) || !(row.dec >= -90.0 && row.dec <= 90.0) ||
      !std::isfinite(row.mag)) {
    return core::fail(ErrorCode::kParse,
                      fmt::format("catalog table {} {}: RA {} / Dec {} / mag {} outside [0, 360) / "
                                  "[-90, 90] / finite",
                                  path, where, row.ra, row.dec, row.mag));
  }
  CatalogStar star;
  star.id = make_star_id(options.source, row.id.value_or(data_row));
  star.ra_deg = row.ra;
  star.dec_deg = row.dec;
  star.mag = row.mag;
  star.pmra_mas_yr = std::isfinite(row.pmra) ? row.pmra : 0.0;
  star.pmdec_mas_yr = std::isfinite(row.pmdec) ? row.pmdec : 0.0;
  const double epoch = std::isfinite(row.ref_epoch) ? row.ref_epoch : options.ref_epoch_yr;
  if (!(epoch >= 1000.0 && epoch <= 3000.0)) {
    return core::fail(ErrorCode::kParse,
                      fmt::format("catalog table {} {}: ref_epoch {} is not a Julian year in "
                                  "[1000, 3000]",
                                  path, where, epoch));
  }
  table.stars.push_back(propagate_star(star, kCatalogEpochYr - epoch));
  return core::ok();
}

}  // namespace detail

StarBuckets::StarBuckets(std::vector<CatalogStar> stars) {
  const long n_cells = 12 * kNside * kNside;
  std::vector<long> cell(stars.size());
  offset_.assign(static_cast<std::size_t>(n_cells) + 1, 0);
  for (std::size_t i = 0; i < stars.size(); ++i) {
    cell[i] = healpix_cell(kNside, stars[i].ra_deg, stars[i].dec_deg);
    ++offset_[static_cast<std::size_t>(cell[i]) + 1];
  }
  for (std::size_t c = 1; c < offset_.size(); ++c) offset_[c] += offset_[c - 1];
  stars_.resize(stars.size());
  std::vector<std::uint32_t> next(offset_.begin(), offset_.end() - 1);
  for (std::size_t i = 0; i < stars.size(); ++i) {
    stars_[next[static_cast<std::size_t>(cell[i])]++] = stars[i];
  }
}

std::vector<CatalogStar> StarBuckets::cone(const ConeQuery& query) const {
  const ConeTest test(query);
  std::vector<CatalogStar> out;
  for (long c : healpix_cells_in_cone(kNside, query)) {
    const auto begin = stars_.begin() + offset_[static_cast<std::size_t>(c)];
    const auto end = stars_.begin() + offset_[static_cast<std::size_t>(c) + 1];
    std::copy_if(begin, end, std::back_inserter(out),
                 [&test](const CatalogStar& s) { return test.accepts(s); });
  }
  std::sort(out.begin(), out.end(),
            [](const CatalogStar& a, const CatalogStar& b) { return a.id < b.id; });
  return out;
}

TableCatalog::TableCatalog(std::vector<CatalogStar> stars, std::string name, std::size_t skipped,
                           TableFormat format)
    : buckets_(std::move(stars)), name_(std::move(name)), skipped_(skipped), format_(format) {}

core::Result<std::shared_ptr<TableCatalog>> TableCatalog::open(const std::string& path,
                                                               const TableReadOptions& options) {
  auto table = read_star_table(path, options);
  if (!table) return tl::unexpected(table.error());
  const std::size_t n = table->stars.size();
  std::string name =
      fmt::format("{} ({} stars)", std::filesystem::path(path).filename().string(), n);
  return std::shared_ptr<TableCatalog>(
      new TableCatalog(std::move(table->stars), std::move(name), table->skipped, table->format));
}

std::shared_ptr<TableCatalog> TableCatalog::from_stars(std::vector<CatalogStar> stars,
                                                       std::string name) {
  // A position outside the sphere has no HEALPix cell: such stars are not listed.
  std::erase_if(stars, [](const CatalogStar& s) {
    return !(s.ra_deg >= 0.0 && s.ra_deg < 360.0 && s.dec_deg >= -90.0 && s.dec_deg <= 90.0);
  });
  return std::shared_ptr<TableCatalog>(
      new TableCatalog(std::move(stars), std::move(name), 0, TableFormat::kAuto));
}

core::Result<std::vector<CatalogStar>> TableCatalog::cone(const ConeQuery& query) const {
  if (auto valid = validate(query); !valid) return tl::unexpected(valid.error());
  return buckets_.cone(query);
}

}  // namespace lvmagp::astrometry
