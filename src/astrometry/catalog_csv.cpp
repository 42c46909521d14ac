#include "astrometry/catalog_csv.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <optional>
#include <string_view>

#include <fmt/format.h>

namespace lvmagp::astrometry {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '"')) {
    s.remove_prefix(1);
  }
  while (!s.empty() &&
         (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '"')) {
    s.remove_suffix(1);
  }
  return s;
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(trim(line.substr(start, comma - start)));
    if (comma == std::string_view::npos) return fields;
    start = comma + 1;
  }
}

bool iequal(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

std::optional<double> parse_double(std::string_view s) {
  double value = 0.0;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) return std::nullopt;
  return value;
}

}  // namespace

core::Result<std::shared_ptr<CsvCatalog>> CsvCatalog::open(const std::string& path,
                                                           const CsvCatalogOptions& options) {
  using core::ErrorCode;
  std::ifstream in(path);
  if (!in) return core::fail(ErrorCode::kNotFound, fmt::format("CSV catalog {} not found", path));

  std::string line;
  int line_number = 0;
  std::vector<std::string_view> header;
  std::string header_line;
  while (std::getline(in, line)) {
    ++line_number;
    if (trim(line).empty() || trim(line).front() == '#') continue;
    header_line = line;
    header = split(header_line);
    break;
  }
  if (header.empty()) {
    return core::fail(ErrorCode::kParse, fmt::format("CSV catalog {} has no header line", path));
  }
  auto column = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (iequal(header[i], name)) return static_cast<int>(i);
    }
    return -1;
  };
  const int ra_col = column(options.ra_column);
  const int dec_col = column(options.dec_column);
  const int mag_col = column(options.mag_column);
  const int pmra_col = column(options.pmra_column);
  const int pmdec_col = column(options.pmdec_column);
  const int id_col = column(options.id_column);
  for (auto [col, name] :
       {std::pair{ra_col, &options.ra_column}, std::pair{dec_col, &options.dec_column},
        std::pair{mag_col, &options.mag_column}}) {
    if (col < 0) {
      return core::fail(ErrorCode::kParse, fmt::format("CSV catalog {}: no column '{}' in the "
                                                       "header (line {})",
                                                       path, *name, line_number));
    }
  }

  std::vector<CatalogStar> stars;
  std::uint64_t row = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (trim(line).empty() || trim(line).front() == '#') continue;
    const auto fields = split(line);
    auto field = [&](int col, const std::string& name,
                     bool optional) -> core::Result<std::optional<double>> {
      if (col < 0) return std::optional<double>{};
      if (static_cast<std::size_t>(col) >= fields.size() || fields[col].empty()) {
        if (optional) return std::optional<double>{};
        return core::fail(
            ErrorCode::kParse,
            fmt::format("CSV catalog {} line {}: column '{}' is empty", path, line_number, name));
      }
      auto value = parse_double(fields[col]);
      if (!value || !std::isfinite(*value)) {
        return core::fail(ErrorCode::kParse,
                          fmt::format("CSV catalog {} line {}: column '{}' = '{}' is not a "
                                      "finite number",
                                      path, line_number, name, fields[col]));
      }
      return value;
    };
    auto ra = field(ra_col, options.ra_column, false);
    auto dec = field(dec_col, options.dec_column, false);
    auto mag = field(mag_col, options.mag_column, false);
    auto pmra = field(pmra_col, options.pmra_column, true);
    auto pmdec = field(pmdec_col, options.pmdec_column, true);
    for (auto* r : {&ra, &dec, &mag, &pmra, &pmdec}) {
      if (!*r) return tl::unexpected(r->error());
    }
    if (!(**ra >= 0.0 && **ra < 360.0) || !(**dec >= -90.0 && **dec <= 90.0)) {
      return core::fail(ErrorCode::kParse,
                        fmt::format("CSV catalog {} line {}: RA {} / Dec {} outside [0, 360) / "
                                    "[-90, 90]",
                                    path, line_number, **ra, **dec));
    }
    CatalogStar star;
    std::uint64_t local = row;
    if (id_col >= 0 && static_cast<std::size_t>(id_col) < fields.size()) {
      const auto s = fields[id_col];
      auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), local);
      if (ec != std::errc() || end != s.data() + s.size()) {
        return core::fail(ErrorCode::kParse,
                          fmt::format("CSV catalog {} line {}: column '{}' = '{}' is not an "
                                      "unsigned integer",
                                      path, line_number, options.id_column, s));
      }
    }
    star.id = make_star_id(CatalogSource::kCsv, local);
    star.ra_deg = **ra;
    star.dec_deg = **dec;
    star.mag = **mag;
    star.pmra_mas_yr = pmra->value_or(0.0);
    star.pmdec_mas_yr = pmdec->value_or(0.0);
    stars.push_back(star);
    ++row;
  }
  std::sort(stars.begin(), stars.end(),
            [](const CatalogStar& a, const CatalogStar& b) { return a.id < b.id; });
  return std::shared_ptr<CsvCatalog>(new CsvCatalog(std::move(stars)));
}

core::Result<std::vector<CatalogStar>> CsvCatalog::cone(const ConeQuery& query) const {
  if (auto valid = validate(query); !valid) return tl::unexpected(valid.error());
  const double ra = query.ra_deg * kDegToRad;
  const double dec = query.dec_deg * kDegToRad;
  const double cx = std::cos(dec) * std::cos(ra);
  const double cy = std::cos(dec) * std::sin(ra);
  const double cz = std::sin(dec);
  const double half_chord = std::sin(0.5 * query.radius_deg * kDegToRad);
  const double chord2 = 4.0 * half_chord * half_chord;
  // A linear scan: user lists are small (a guide field's Gaia extract); sorted by id already.
  std::vector<CatalogStar> out;
  for (const auto& s : stars_) {
    if (!(s.mag <= query.mag_limit)) continue;
    const double sra = s.ra_deg * kDegToRad;
    const double sdec = s.dec_deg * kDegToRad;
    const double dx = std::cos(sdec) * std::cos(sra) - cx;
    const double dy = std::cos(sdec) * std::sin(sra) - cy;
    const double dz = std::sin(sdec) - cz;
    if (dx * dx + dy * dy + dz * dz <= chord2) out.push_back(s);
  }
  return out;
}

}  // namespace lvmagp::astrometry
