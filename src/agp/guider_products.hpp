// agp/guider_products.hpp: lvmguider's data products of one guide iteration, as pure builders
// and the two write calls the guider actor makes (reference: sdss/lvmguider's Guider.update_fits
// and etc/datamodel.yml, whose card and column names these follow).
//
// 1. The guider frame <dir>/lvm.<tel>.guider_<seqno:08d>.fits, seqno the AG frame number (the
//    guider's `frame` keyword): a primary HDU (TELESCOP, GUIDERV, FRAMENO, DATE) and a one-row
//    binary table GUIDERDATA whose header holds lvmguider's GUIDERDATA_HEADER cards (GUIDMODE,
//    FILEEAST/FILEWEST, RAMEAS/DECMEAS/PAMEAS, OFF*MEA, CORRAPPL, *CORR, the full-frame WCS when
//    solved) and whose columns are its GUIDERDATA_FRAME names plus the cameras' files. Values
//    follow the guider's keywords of the same iteration: ra/dec/pa = measured_pointing, ra_off/
//    dec_off = radec_offset (arcsec), pa_off (deg), axis0_off/axis1_off = motax_offset,
//    separation, mode, measured; ax0/ax1_applied, ra/dec_applied, rot_applied =
//    correction_applied (0 and applied = F when no correction was sent). A header card whose
//    value is unknown (NaN, as lvmguider's None) is left out; a NaN table cell is the FITS null.
// 2. The PROC cards of one camera's agcam frame: that camera's WCS (camera pixels) when solved,
//    SOLVED, WCSMODE, FWHM (arcsec), PA, GUIDERV. REFFILE is not written: the tracking reference
//    of this project is not tied to one frame file.
// Errors as core::Error naming the file; nothing throws. Pure functions are thread-safe.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "agp/guide.hpp"
#include "core/result.hpp"
#include "core/time.hpp"
#include "image/fits.hpp"
#include "image/image.hpp"

namespace lvmagp::agp {

// What the guider adds to an iteration to describe it.
struct GuiderProductContext {
  std::string telescope;             // "sci", "skye", "skyw", "spec"
  std::string guider_version;        // GUIDERV
  double scale_arcsec_per_px = 0.0;  // to write FWHM in arcsec; 0: FWHM left out
};

// t as ISO 8601 UTC with milliseconds (DATE-OBS, the keywords' timestamps); "" when t is outside
// the range core::Time converts.
std::string iso_utc(core::TimePoint t);

// The AG frame number of an iteration (the cameras of one exposure share it; the largest when
// they disagree, 0 without cameras).
std::uint64_t guide_frame_number(const GuideIteration& it);

// The mean frame FWHM of the cameras that measured one, arcsec (scale in arcsec/px); NaN when
// none did or the scale is not > 0.
double guide_fwhm_arcsec(const GuideIteration& it, double scale_arcsec_per_px);

// "lvm.<tel>.guider_<seqno:08d>.fits".
std::string guider_frame_name(const std::string& telescope, std::uint64_t seqno);

image::Header guider_primary_header(const GuideIteration& it, const GuiderProductContext& ctx);
image::Header guider_data_header(const GuideIteration& it, const GuiderProductContext& ctx);
// One row: frameno, telescope, date_obs, guide_mode, measured, solved, n_cameras_solved, fwhm,
// ra, dec, pa, ra_off, dec_off, pa_off, axis0_off, axis1_off, separation, applied, ax0_applied,
// ax1_applied, ra_applied, dec_applied, rot_applied, file_east, file_west.
std::vector<image::FitsColumn> guider_data_columns(const GuideIteration& it,
                                                   const GuiderProductContext& ctx);

// Writes the guider frame into dir (created when missing), replacing one of the same frame
// number; returns its path.
core::Result<std::string> write_guider_frame(const std::string& dir, const GuideIteration& it,
                                             const GuiderProductContext& ctx);

// The cards the guider writes into a camera frame's PROC HDU.
image::Header proc_update_cards(const CameraSolution& camera, const GuiderProductContext& ctx);

}  // namespace lvmagp::agp
