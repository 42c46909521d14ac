// build_healpix_catalog (catalog_healpix.hpp): table files into a HEALPix directory.
#include <unistd.h>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <system_error>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "astrometry/catalog_healpix.hpp"
#include "astrometry/catalog_table_detail.hpp"
#include "astrometry/healpix_cells.hpp"

namespace lvmagp::astrometry {
namespace {

using core::ErrorCode;
namespace fs = std::filesystem;

// A private scratch directory inside DIR, removed on every exit path.
struct ScratchDir {
  std::string path;
  ~ScratchDir() {
    std::error_code ec;
    if (!path.empty()) fs::remove_all(path, ec);
  }
};

core::Result<std::string> make_scratch(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "cells", ec);
  if (ec) {
    return core::fail(ErrorCode::kIo,
                      fmt::format("cannot create the catalog directory {}: {}", dir, ec.message()));
  }
  std::string tmpl = (fs::path(dir) / ".build-XXXXXX").string();
  if (::mkdtemp(tmpl.data()) == nullptr) {
    return core::fail(ErrorCode::kIo, fmt::format("cannot create a build directory in {}: {}", dir,
                                                  std::strerror(errno)));
  }
  return tmpl;
}

std::string scratch_file(const std::string& scratch, long pixel) {
  return fmt::format("{}/{}.bin", scratch, pixel);
}

// Appends one input's stars of each cell to that cell's scratch file (raw CatalogStar records).
core::Status spill(const std::string& scratch, std::map<long, std::vector<CatalogStar>>& cells) {
  for (auto& [pixel, stars] : cells) {
    if (stars.empty()) continue;
    const std::string path = scratch_file(scratch, pixel);
    std::ofstream out(path, std::ios::binary | std::ios::app);
    out.write(reinterpret_cast<const char*>(stars.data()),
              static_cast<std::streamsize>(stars.size() * sizeof(CatalogStar)));
    if (!out) return core::fail(ErrorCode::kIo, fmt::format("cannot write {}", path));
    stars.clear();
  }
  return core::ok();
}

core::Result<std::vector<CatalogStar>> unspill(const std::string& scratch, long pixel,
                                               std::size_t n) {
  const std::string path = scratch_file(scratch, pixel);
  std::vector<CatalogStar> stars(n);
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(stars.data()),
          static_cast<std::streamsize>(n * sizeof(CatalogStar)));
  if (!in) return core::fail(ErrorCode::kIo, fmt::format("cannot read back {}", path));
  return stars;
}

// Reads one input and appends its stars to the cells' scratch files, counted in `counts`.
core::Status add_input(const std::string& input, std::size_t input_number,
                       const HealpixBuildOptions& options, const std::string& scratch,
                       std::map<long, std::size_t>& counts, HealpixBuildSummary& summary) {
  auto table = read_star_table(input, options.read);
  if (!table) return tl::unexpected(table.error());
  summary.rows += table->rows;
  summary.skipped += table->skipped;
  std::map<long, std::vector<CatalogStar>> cells;
  for (CatalogStar star : table->stars) {
    if (!(star.mag <= options.max_mag)) {
      ++summary.fainter;
      continue;
    }
    if (!table->has_id_column) {
      // Row ids of different inputs must not merge as duplicates: the input in bits 40-55.
      star.id = make_star_id(options.read.source, (static_cast<std::uint64_t>(input_number) << 40) |
                                                      detail::local_id(star.id));
    }
    const long pixel = healpix_cell(options.nside, star.ra_deg, star.dec_deg);
    cells[pixel].push_back(star);
    ++counts[pixel];
  }
  return spill(scratch, cells);
}

core::Status write_index(const std::string& dir, const nlohmann::json& index) {
  const fs::path final_path = fs::path(dir) / detail::kHealpixIndexFile;
  const fs::path tmp = fs::path(dir) / ".index.json.tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << index.dump(1) << "\n";
    if (!out) return core::fail(ErrorCode::kIo, fmt::format("cannot write {}", tmp.string()));
  }
  std::error_code ec;
  fs::rename(tmp, final_path, ec);
  if (ec) {
    return core::fail(ErrorCode::kIo,
                      fmt::format("cannot write {}: {}", final_path.string(), ec.message()));
  }
  return core::ok();
}

}  // namespace

core::Status HealpixBuildOptions::validate() const {
  if (!valid_healpix_nside(nside) || nside > 256) {
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("catalog nside {} must be a power of two in [1, 256]", nside));
  }
  if (!std::isfinite(max_mag)) {
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("catalog max_mag {} must be finite", max_mag));
  }
  return read.validate();
}

core::Result<HealpixBuildSummary> build_healpix_catalog(std::span<const std::string> inputs,
                                                        const std::string& dir,
                                                        const HealpixBuildOptions& options) {
  if (auto valid = options.validate(); !valid) return tl::unexpected(valid.error());
  if (inputs.empty()) {
    return core::fail(ErrorCode::kInvalidArgument, "catalog build: no input files");
  }
  std::error_code ec;
  fs::remove(fs::path(dir) / detail::kHealpixIndexFile, ec);
  auto scratch_path = make_scratch(dir);
  if (!scratch_path) return tl::unexpected(scratch_path.error());
  ScratchDir scratch{*scratch_path};

  HealpixBuildSummary summary;
  summary.dir = dir;
  summary.nside = options.nside;
  std::map<long, std::size_t> counts;
  nlohmann::json sources = nlohmann::json::array();
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    if (auto s = add_input(inputs[k], k, options, scratch.path, counts, summary); !s) {
      return tl::unexpected(s.error());
    }
    sources.push_back(fs::absolute(inputs[k], ec).string());
  }

  nlohmann::json cells = nlohmann::json::array();
  for (const auto& [pixel, n] : counts) {
    auto stars = unspill(scratch.path, pixel, n);
    if (!stars) return tl::unexpected(stars.error());
    // Stable: the scratch file is in input order, so the first input's copy of a star is kept.
    std::stable_sort(stars->begin(), stars->end(),
                     [](const CatalogStar& a, const CatalogStar& b) { return a.id < b.id; });
    const auto last =
        std::unique(stars->begin(), stars->end(),
                    [](const CatalogStar& a, const CatalogStar& b) { return a.id == b.id; });
    summary.duplicates += static_cast<std::size_t>(stars->end() - last);
    stars->erase(last, stars->end());
    const std::string file = detail::healpix_cell_file(options.nside, pixel);
    if (auto s = write_catalog_table((fs::path(dir) / file).string(), *stars, kCatalogEpochYr);
        !s) {
      return tl::unexpected(s.error());
    }
    cells.push_back({{"pixel", pixel}, {"n_stars", stars->size()}, {"file", file}});
    summary.stars += stars->size();
    ++summary.cells;
  }

  nlohmann::json index = {{"format", detail::kHealpixFormat},
                          {"version", detail::kHealpixFormatVersion},
                          {"nside", options.nside},
                          {"ordering", "NESTED"},
                          {"epoch", kCatalogEpochYr},
                          {"max_mag", options.max_mag},
                          {"n_stars", summary.stars},
                          {"sources", sources},
                          {"cells", cells}};
  if (auto s = write_index(dir, index); !s) return tl::unexpected(s.error());
  return summary;
}

}  // namespace lvmagp::astrometry
