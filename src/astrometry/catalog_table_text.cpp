// The text tables of catalog_table.hpp: CSV, ECSV and plain whitespace/comma tables.
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "astrometry/catalog_table_detail.hpp"

namespace lvmagp::astrometry::detail {
namespace {

using core::ErrorCode;
constexpr double kNull = std::numeric_limits<double>::quiet_NaN();
constexpr char kBlank = ' ';  // the delimiter meaning "runs of blanks and tabs"

bool is_blank(char c) {
  return c == ' ' || c == '\t';
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && (is_blank(s.back()) || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::string_view unquote(std::string_view s) {
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') return s.substr(1, s.size() - 2);
  return s;
}

// Splits at delim (kBlank: runs of blanks), keeping a double-quoted field whole; fields trimmed
// and unquoted. Quotes inside a field are kept as they are (numbers never hold them).
void split_fields(std::string_view line, char delim, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (true) {
    if (delim == kBlank) {
      while (i < n && is_blank(line[i])) ++i;
      if (i >= n) return;
    }
    const std::size_t start = i;
    bool quoted = false;
    while (i < n) {
      const char c = line[i];
      if (c == '"') quoted = !quoted;
      if (!quoted && (delim == kBlank ? is_blank(c) : c == delim)) break;
      ++i;
    }
    out.push_back(unquote(trim(line.substr(start, i - start))));
    if (i >= n) return;
    ++i;  // past the delimiter
  }
}

bool is_null_token(std::string_view s) {
  auto lower = [](std::string_view t, std::string_view want) {
    if (t.size() != want.size()) return false;
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (std::tolower(static_cast<unsigned char>(t[i])) != want[i]) return false;
    }
    return true;
  };
  return s.empty() || s == "--" || lower(s, "null") || lower(s, "nan") || lower(s, "none");
}

// A number, NaN for a null field, nullopt for text that is not a number.
std::optional<double> parse_number(std::string_view s) {
  if (is_null_token(s)) return kNull;
  if (s.front() == '+') s.remove_prefix(1);
  double value = 0.0;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return value;
}

bool all_numbers(const std::vector<std::string_view>& fields) {
  for (auto f : fields) {
    if (auto v = parse_number(f); !v || std::isnan(*v)) return false;
  }
  return !fields.empty();
}

// The ECSV header's `delimiter:` value ("# delimiter: ','"), if this line sets it.
std::optional<char> ecsv_delimiter(std::string_view line) {
  line = trim(line.substr(1));  // past the '#'
  constexpr std::string_view kKey = "delimiter:";
  if (line.substr(0, kKey.size()) != kKey) return std::nullopt;
  std::string_view value = trim(line.substr(kKey.size()));
  if (value.size() >= 3 && (value.front() == '\'' || value.front() == '"'))
    value = value.substr(1, 1);
  if (value.empty()) return std::nullopt;
  return value.front() == ' ' ? kBlank : value.front();
}

// Reads one table line by line; the state of the header and the columns found.
class TextReader {
 public:
  TextReader(const std::string& path, TableFormat format, const TableReadOptions& options)
      : path_(path),
        format_(format),
        options_(options),
        delim_(format == TableFormat::kCsv ? ',' : kBlank) {}

  core::Status line(std::string_view text, int line_number) {
    text = trim(text);
    if (text.empty()) return core::ok();
    if (text.front() == '#') {
      if (format_ == TableFormat::kEcsv && !have_columns_) {
        if (auto d = ecsv_delimiter(text)) delim_ = *d;
      }
      return core::ok();
    }
    if (!have_columns_) {
      if (format_ == TableFormat::kPlain && text.find(',') != std::string_view::npos) delim_ = ',';
      split_fields(text, delim_, fields_);
      have_columns_ = true;
      if (format_ != TableFormat::kPlain || !all_numbers(fields_)) return header(line_number);
      if (auto s = positional_columns(line_number); !s) return s;
    }
    return data(text, line_number);
  }

  StarTable take() { return std::move(table_); }
  bool have_columns() const { return have_columns_; }

 private:
  // A plain table without a header: RA Dec mag [pmra pmdec].
  core::Status positional_columns(int line_number) {
    const int n = static_cast<int>(fields_.size());
    if (n < 3) {
      return core::fail(ErrorCode::kParse,
                        fmt::format("catalog table {} line {}: {} fields; a table without a "
                                    "header needs RA Dec mag [pmra pmdec]",
                                    path_, line_number, n));
    }
    map_.ra = 0;
    map_.dec = 1;
    map_.mag = 2;
    map_.pmra = n > 3 ? 3 : -1;
    map_.pmdec = n > 4 ? 4 : -1;
    for (const char* name : {"ra", "dec", "mag", "pmra", "pmdec"}) names_.emplace_back(name);
    return core::ok();
  }

  core::Status header(int line_number) {
    names_.assign(fields_.begin(), fields_.end());
    auto map = map_columns(path_, names_, options_.columns);
    if (!map) {
      auto e = map.error();
      e.message += fmt::format(" (header on line {})", line_number);
      return tl::unexpected(e);
    }
    map_ = *map;
    table_.has_id_column = map_.id >= 0;
    return core::ok();
  }

  // The number in column col, NaN when null or absent (col < 0).
  core::Result<double> number(int col, int line_number) const {
    if (col < 0) return kNull;
    if (static_cast<std::size_t>(col) >= fields_.size()) {
      return core::fail(ErrorCode::kParse,
                        fmt::format("catalog table {} line {}: column '{}' is missing ({} fields)",
                                    path_, line_number, names_[col], fields_.size()));
    }
    auto v = parse_number(fields_[col]);
    if (!v) {
      return core::fail(ErrorCode::kParse,
                        fmt::format("catalog table {} line {}: column '{}' = '{}' is not a number",
                                    path_, line_number, names_[col], fields_[col]));
    }
    return *v;
  }

  core::Result<std::optional<std::uint64_t>> id(int line_number) const {
    if (map_.id < 0 || static_cast<std::size_t>(map_.id) >= fields_.size() ||
        is_null_token(fields_[map_.id])) {
      return std::optional<std::uint64_t>{};
    }
    const auto s = fields_[map_.id];
    std::uint64_t value = 0;
    auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
    if (ec != std::errc() || end != s.data() + s.size()) {
      return core::fail(ErrorCode::kParse,
                        fmt::format("catalog table {} line {}: column '{}' = '{}' is not an "
                                    "unsigned integer",
                                    path_, line_number, names_[map_.id], s));
    }
    return std::optional<std::uint64_t>{value};
  }

  core::Status data(std::string_view text, int line_number) {
    split_fields(text, delim_, fields_);
    RawRow row;
    for (auto [col, out] :
         {std::pair{map_.ra, &row.ra}, std::pair{map_.dec, &row.dec}, std::pair{map_.mag, &row.mag},
          std::pair{map_.pmra, &row.pmra}, std::pair{map_.pmdec, &row.pmdec},
          std::pair{map_.ref_epoch, &row.ref_epoch}}) {
      auto v = number(col, line_number);
      if (!v) return tl::unexpected(v.error());
      *out = *v;
    }
    if (auto parallax = number(map_.parallax, line_number); !parallax) {
      return tl::unexpected(parallax.error());
    }
    auto star_id = id(line_number);
    if (!star_id) return tl::unexpected(star_id.error());
    row.id = *star_id;
    return add_row(row, path_, fmt::format("line {}", line_number), options_, table_);
  }

  const std::string& path_;
  TableFormat format_;
  const TableReadOptions& options_;
  char delim_;
  bool have_columns_ = false;
  std::vector<std::string> names_;
  std::vector<std::string_view> fields_;
  ColumnMap map_;
  StarTable table_;
};

}  // namespace

core::Result<StarTable> read_text_table(const std::string& path, TableFormat format,
                                        const TableReadOptions& options) {
  std::ifstream in(path);
  if (!in) {
    return core::fail(ErrorCode::kIo, fmt::format("catalog table {} cannot be opened", path));
  }
  TextReader reader(path, format, options);
  std::string text;
  int line_number = 0;
  while (std::getline(in, text)) {
    if (auto s = reader.line(text, ++line_number); !s) return tl::unexpected(s.error());
  }
  if (in.bad()) {
    return core::fail(ErrorCode::kIo, fmt::format("catalog table {}: read error", path));
  }
  if (!reader.have_columns()) {
    return core::fail(ErrorCode::kParse,
                      fmt::format("catalog table {} has no header line and no data", path));
  }
  return reader.take();
}

core::Status write_csv_table(const std::string& path, std::span<const CatalogStar> stars,
                             double ref_epoch_yr) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) {
    return core::fail(ErrorCode::kIo, fmt::format("cannot create catalog table {}", path));
  }
  out << "source_id,ra,dec,pmra,pmdec,phot_g_mean_mag,ref_epoch\n";
  const double years = ref_epoch_yr - kCatalogEpochYr;
  for (const auto& star : stars) {
    const CatalogStar s = propagate_star(star, years);
    // fmt's shortest round-trip form: the file reads back to the same doubles.
    out << fmt::format("{},{},{},{},{},{},{}\n", local_id(s.id), s.ra_deg, s.dec_deg, s.pmra_mas_yr,
                       s.pmdec_mas_yr, s.mag, ref_epoch_yr);
  }
  out.close();
  if (!out) return core::fail(ErrorCode::kIo, fmt::format("cannot write catalog table {}", path));
  return core::ok();
}

}  // namespace lvmagp::astrometry::detail
