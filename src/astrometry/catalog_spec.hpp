// astrometry/catalog_spec.hpp: one entry point from a catalog spec string to a Catalog.
//
// Spec grammar (docs/catalogs.md):
//   tycho2          Debian's Tycho-2 index (CatalogSpecOptions::tycho2_path), every star
//   tycho2:PATH     another Tycho-2 index file
//   index:PATH      astrometry.net index files, a file or a directory (catalog_index.hpp)
//   DIR             a HEALPix directory, recognised by DIR/index.json (catalog_healpix.hpp)
//   FILE            a table by extension: .fits .fit .fts .fits.gz .fz FITS binary table; .csv;
//                   .ecsv; anything else a plain table (catalog_table.hpp)
// The catalog's name() says what it is ("tycho2", "gaia.csv (12345 stars)", "healpix:/path
// (nside 32)", "index:/path"); the solver reports it. Catalogs are immutable and thread-safe
// (each header says how). Failures are core::Error: an empty spec or a directory without
// index.json is kInvalidArgument/kNotFound with the spec in the message; every reader's own errors
// name the file. No synthetic stars ever come from here: they are the simulator's.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "astrometry/catalog.hpp"
#include "astrometry/catalog_healpix.hpp"
#include "astrometry/catalog_index.hpp"
#include "astrometry/catalog_table.hpp"

namespace lvmagp::astrometry {

struct CatalogSpecOptions {
  // The file behind the bare `tycho2` (Debian astrometry-data-tycho2-07-littleendian).
  std::string tycho2_path = CatalogOptions{}.tycho2_path;
  // How a table file is read (columns, the epoch of its positions).
  TableReadOptions table;
  // The cell cache of a HEALPix directory.
  HealpixDirOptions healpix;
  // The magnitude columns of index files.
  IndexCatalogOptions index;
};

core::Result<std::shared_ptr<const Catalog>> open_catalog(std::string_view spec,
                                                          const CatalogSpecOptions& options = {});

// Every spec of a list in its order (a solver's catalogs: deep first, then its fallback). The
// first that fails is the error, its message prefixed with "SPEC: ".
core::Result<std::vector<std::shared_ptr<const Catalog>>> open_catalogs(
    std::span<const std::string> specs, const CatalogSpecOptions& options = {});

}  // namespace lvmagp::astrometry
