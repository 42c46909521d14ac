// astrometry/catalog_tycho2.hpp: real Tycho-2 stars from an astrometry.net index file.
//
// Reads Debian's index-tycho2-07.littleendian.fits through libastrometry (startree_*): the star
// kd-tree holds ICRS unit vectors (quantised to u32, ~0.1 mas) and the MAG_VT tag-along column
// the Tycho VT magnitude; the file has no proper motions and no Tycho ids, so pm = 0 and the id is
// the star's row in the kd-tree (stable for a given file). Thread safety: cone() may be called from
// many threads; libastrometry calls are serialised by a per-catalog mutex. Failures (missing or
// corrupt file, no MAG_VT column, bad query) are core::Error values naming the file.
//
// Notes
// 1. The index is a *uniformized* subset of Tycho-2 (1,871,011 of 2.54 million stars): for each
//    HEALPix cell at nside 156 (22.6') it keeps at most the 10 brightest stars (10 sweeps, 1"
//    de-duplication). Where the sky is dense the faint end is cut, so the file is complete only to
//    a position-dependent magnitude. Measured (catalog_tycho2_test.cpp,
//    CompleteToTheHandOverMagnitude): 89,088 of the 292,032 cells are full (78% at |b| < 10,
//    0.4% at |b| > 60); a full cell's faintest star is 10.7 (5th percentile) at |b| < 10 and
//    11.5-11.7 at |b| > 30; only 136 cells (0.05%) are complete to less than VT 10.0, 949 to
//    less than 10.5. Sparse cells reach Tycho-2's own limit (~11.5). Hence
//    kTycho2IndexCompleteMag = 10.0, the default CatalogOptions::handover_mag.
// 2. Choice: the file is used in place, not converted. startree_open maps the 140 MB file in
//    ~2 ms (CPU); a 0.5 deg cone takes ~0.13 ms CPU for ~50 stars (bench/astrometry_bench.cpp,
//    BM_Tycho2Open, BM_Tycho2Cone). A private HEALPix file would save neither noticeably and
//    would add a set-up step.
// 3. Positions: most stars carry Tycho-2's mean position at epoch J2000 (Barnard's star, 10"/yr,
//    within 0.4"; Rigel 0.02"). Some bright stars carry a Hipparcos-epoch (J1991.25) position:
//    Betelgeuse 0.27" off, Arcturus 20" off (its 2.3"/yr times 8.75 yr). The brightest stars of
//    Tycho-2's Supplement 1 are absent (Sirius, Vega, Polaris). Magnitudes are VT, not V.
#pragma once

#include <cstddef>
#include <limits>
#include <memory>
#include <string>

#include "astrometry/catalog.hpp"

namespace lvmagp::astrometry {

// Tycho VT magnitude to which the index is complete over the whole sky, including the Galactic
// plane (Note 1; measured, see the test).
inline constexpr double kTycho2IndexCompleteMag = 10.0;

class Tycho2Catalog final : public Catalog {
 public:
  // Opens an index file. faint_limit_mag drops stars with mag >= faint_limit_mag from every
  // answer (the hand-over to the synthetic catalog); +inf keeps all. Errors: kNotFound (no such
  // file), kIo (not a readable star kd-tree), kParse (no MAG_VT column).
  static core::Result<std::shared_ptr<Tycho2Catalog>> open(
      const std::string& path, double faint_limit_mag = std::numeric_limits<double>::infinity());

  ~Tycho2Catalog() override;
  Tycho2Catalog(const Tycho2Catalog&) = delete;
  Tycho2Catalog& operator=(const Tycho2Catalog&) = delete;

  core::Result<std::vector<CatalogStar>> cone(const ConeQuery& query) const override;
  std::string name() const override { return "tycho2"; }

  // Stars in the file (before the faint limit).
  std::size_t size() const;
  const std::string& path() const;

 private:
  struct Impl;
  explicit Tycho2Catalog(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace lvmagp::astrometry
