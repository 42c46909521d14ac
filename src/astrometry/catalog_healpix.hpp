// astrometry/catalog_healpix.hpp: a HEALPix-partitioned catalog directory (a user's whole-sky
// extract), written from table files and read lazily with bounded memory.
//
// Layout: DIR/index.json (format "lvmagp-healpix-catalog", version 1, nside, ordering "NESTED",
// max_mag, the source files, and per non-empty cell its pixel, star count and file) and one FITS
// binary table per non-empty cell, DIR/cells/n<nside>-<pixel>.fits, in the columns that
// write_catalog_table writes, at epoch J2000.0 (ref_epoch 2000). build_healpix_catalog writes it
// from files that read_star_table reads; HealpixDirCatalog reads index.json at open and a cell's
// file at the first cone that needs it, keeping the most recently used cells up to a bound in
// stars (least recently used dropped first). Thread safety: cone() is const and may be called from
// many threads; the cell cache is guarded by a mutex (a cell is read while holding it). Failures
// are core::Error naming the directory or file: kNotFound (no directory, no index.json, a listed
// cell file missing when a cone needs it), kParse (index.json malformed: the key), kIo (a file
// that cannot be written or read), and the table reader's errors for the inputs.
#pragma once

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "astrometry/catalog.hpp"
#include "astrometry/catalog_table.hpp"

namespace lvmagp::astrometry {

struct HealpixBuildOptions {
  // HEALPix NESTED resolution of the cells: 32 = 12288 cells of 1.8 deg, a few guide fields each.
  // A power of two in [1, 256].
  long nside = 32;
  // Stars fainter than this are left out; the paper's guide stars reach G ~ 17. Finite.
  double max_mag = 17.0;
  // How the inputs are read (columns, the epoch of their positions).
  TableReadOptions read;

  // Checks the fields: a message names the field, its value and the rule it breaks.
  core::Status validate() const;
};

// What build_healpix_catalog did.
struct HealpixBuildSummary {
  std::string dir;
  long nside = 0;
  std::size_t rows = 0;        // data rows of all inputs
  std::size_t skipped = 0;     // rows with a null magnitude or position
  std::size_t fainter = 0;     // stars fainter than max_mag, left out
  std::size_t duplicates = 0;  // stars whose id another input already gave, left out
  std::size_t stars = 0;       // stars written
  std::size_t cells = 0;       // cell files written
};

// Reads the inputs one at a time (memory: the largest input, plus one cell when writing) and
// writes DIR (created if needed; an older index.json there is replaced, last, so a failed build
// leaves no index.json). A star is identified by its id column (Gaia source_id): the same id in
// two inputs is one star (the first input's). Inputs without an id column get ids from the input's
// position in the list and the row, so their stars never merge. Errors: no inputs
// (kInvalidArgument), an input's read error, kIo naming DIR or the file that cannot be written.
core::Result<HealpixBuildSummary> build_healpix_catalog(std::span<const std::string> inputs,
                                                        const std::string& dir,
                                                        const HealpixBuildOptions& options);

struct HealpixDirOptions {
  // Cells stay cached while their stars total at most this (48 bytes a star: 2e6 ~ 100 MB). >= 1.
  std::size_t max_cached_stars = 2'000'000;

  // Checks the fields: a message names the field, its value and the rule it breaks.
  core::Status validate() const;
};

// The cache of a HealpixDirCatalog now.
struct HealpixCacheStats {
  std::size_t cells_loaded = 0;  // cell files read since open (a cell dropped and read again: 2)
  std::size_t cells_cached = 0;
  std::size_t cached_stars = 0;  // <= max_cached_stars after every cone
};

class HealpixDirCatalog final : public Catalog {
 public:
  // Reads DIR/index.json (errors as in the header comment).
  static core::Result<std::shared_ptr<HealpixDirCatalog>> open(
      const std::string& dir, const HealpixDirOptions& options = {});
  ~HealpixDirCatalog() override;
  HealpixDirCatalog(const HealpixDirCatalog&) = delete;
  HealpixDirCatalog& operator=(const HealpixDirCatalog&) = delete;

  core::Result<std::vector<CatalogStar>> cone(const ConeQuery& query) const override;
  // "healpix:<dir> (nside <n>)".
  std::string name() const override;

  long nside() const;
  double max_mag() const;
  // Stars in the directory (index.json's counts).
  std::size_t size() const;
  HealpixCacheStats stats() const;

 private:
  struct Impl;
  explicit HealpixDirCatalog(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace lvmagp::astrometry
