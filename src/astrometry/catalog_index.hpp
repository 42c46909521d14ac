// astrometry/catalog_index.hpp: astrometry.net index files (4100, 4200, 5200 series, Debian's
// Tycho-2 file, lvmagp's own from index_builder.hpp) read as star lists.
//
// PATH is one index file or a directory of them (*.fits, not recursive). Each file's star kd-tree
// holds ICRS unit vectors (quantised to ~0.1 mas) and a magnitude tag-along column, found by
// name (IndexCatalogOptions::mag_columns). Index files carry no proper motions, so pm = 0; their
// positions are those of the catalog they were built from (Tycho-2: J2000 mostly, see
// catalog_tycho2.hpp Note 3; Gaia-based 5200 series: the builder's epoch). open() reads only the
// primary headers: a file whose HEALPIX/HPNSIDE keys name a cell (astrometry.net's own HEALPix
// numbering) covers that cell; one without them, or with HEALPIX = -1, the whole sky. A file is
// opened at the first cone that reaches its sky and stays open (mapped, not read into memory).
// Thread safety: cone() may be called from many threads; libastrometry calls are serialised by a
// per-catalog mutex. Failures are core::Error naming the file: kNotFound (no such file or no
// *.fits in the directory), kIo (a file that is not a readable FITS file or star kd-tree), kParse
// (no magnitude column: the names tried and the columns present). A file that fails when it is
// first needed fails that cone (and the next ones).
//
// Notes
// 1. One star in several files is returned once: a HEALPix-partitioned series lists the stars
//    near a cell's edge in its neighbours' files too (their margin), so a file with a cell keeps
//    only the stars inside that cell; and the files of the scales of one series (4107, 4108, ...)
//    repeat stars, so a star within duplicate_radius_arcsec of a star of an earlier file (in path
//    order) is dropped.
// 2. Ids: make_star_id(kIndex, file << 32 | row), file the 0-based position of the file in path
//    order and row the star's row in its kd-tree: stable for a given set of files.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "astrometry/catalog.hpp"

namespace lvmagp::astrometry {

struct IndexCatalogOptions {
  // Magnitude tag-along columns tried in order (case-insensitive): Tycho-2's VT, the MAG of
  // build-astrometry-index inputs (index_builder.hpp), Gaia's G under its usual names, V.
  std::vector<std::string> mag_columns = {"MAG_VT", "MAG",   "phot_g_mean_mag", "G",
                                          "GMAG",   "MAG_G", "MAG_V",           "V"};
  // Stars of different files closer than this are one star (Note 1), arcsec. In [0, 60].
  double duplicate_radius_arcsec = 1.0;

  // Checks the fields: a message names the field, its value and the rule it breaks.
  core::Status validate() const;
};

class IndexCatalog final : public Catalog {
 public:
  static core::Result<std::shared_ptr<IndexCatalog>> open(const std::string& path,
                                                          const IndexCatalogOptions& options = {});
  ~IndexCatalog() override;
  IndexCatalog(const IndexCatalog&) = delete;
  IndexCatalog& operator=(const IndexCatalog&) = delete;

  core::Result<std::vector<CatalogStar>> cone(const ConeQuery& query) const override;
  // "index:<path>".
  std::string name() const override;

  std::size_t file_count() const;
  // Files opened so far by cone searches.
  std::size_t files_open() const;

 private:
  struct Impl;
  explicit IndexCatalog(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace lvmagp::astrometry
