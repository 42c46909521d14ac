// image/fits.hpp: FITS files through cfitsio: 16-bit and float images with their headers.
//
// Writes Image<uint16_t> as BITPIX 16 + BZERO 32768 and Image<float> as BITPIX -32, optionally
// RICE_1 tile-compressed (lossless for uint16), and the lvmcam layout (empty primary, RAW, PROC).
// Reads any 2-D image HDU as physical values (BZERO/BSCALE applied) in an Image<float>. Pixel
// convention: pixel (ix, iy) 0-based of the Image is FITS pixel (ix + 1, iy + 1); row iy = 0 is
// the first row in the file. Every failure (missing, non-FITS or truncated file, missing HDU, an
// HDU without image data or of the wrong type, a bad card) is a core::Error naming the file and
// the problem; nothing throws. Functions are reentrant (Debian's cfitsio is built thread-safe),
// but two calls must not write the same path at once.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "core/result.hpp"
#include "core/time.hpp"
#include "image/image.hpp"

namespace lvmagp::image {

// Which HDU of a file to read. Converts implicitly from an index (0 = primary) or an EXTNAME, so
// read_fits_image(path, 1) and read_fits_image(path, "RAW") both work. The default selects the
// first HDU (primary first) that holds image data, which is RAW in an lvmcam file and the
// primary HDU in a plain file.
class HduSelector {
 public:
  HduSelector() = default;
  HduSelector(int index) : which_(index) {}                           // NOLINT: implicit on purpose
  HduSelector(std::string extname) : which_(std::move(extname)) {}    // NOLINT
  HduSelector(const char* extname) : which_(std::string(extname)) {}  // NOLINT

  bool is_default() const { return std::holds_alternative<std::monostate>(which_); }
  const int* index() const { return std::get_if<int>(&which_); }
  const std::string* name() const { return std::get_if<std::string>(&which_); }
  // "the first HDU with image data", "HDU 2", "HDU 'RAW'": for error messages.
  std::string describe() const;

 private:
  std::variant<std::monostate, int, std::string> which_;
};

enum class FitsCompression {
  kNone,   // a plain image HDU (the primary HDU when it is the only image)
  kRice1,  // RICE_1 tile compression, one tile per row; the image goes into a compressed
           // extension after an empty primary HDU (cfitsio's convention)
};

struct FitsWriteOptions {
  // Default: kNone. kRice1 is lossless for uint16; for float it quantizes (see below).
  FitsCompression compression = FitsCompression::kNone;
  // Default: false, so an existing file is an error; true replaces it.
  bool overwrite = false;
  // EXTNAME of the image HDU. Default: none. Written on the primary HDU when uncompressed.
  std::string extname;
  // RICE_1 of a float image stores round((v - offset) / step) with step = (noise sigma) / q,
  // the noise estimated per tile by cfitsio with subtractive dithering. Default: 16 (cfitsio's own
  // default is 4); the error per pixel is below one step. Must be > 0. Ignored for uint16.
  float float_quantize_level = 16.0f;

  // An error naming the field, its value and the rule when an option is out of range.
  core::Status validate() const;
};

// Card keys are written upper-case (cfitsio's rule: 'CamType' becomes CAMTYPE); a key longer
// than 8 characters uses the HIERARCH convention and reads back under the same name. Doubles are
// written with 17 significant digits, so every value survives a write and read exactly.
//
// Writes a single image with the cards of header (structural cards such as SIMPLE, BITPIX,
// NAXISn, BZERO, BSCALE, EXTEND, EXTNAME, CHECKSUM in header are ignored; cfitsio writes its own).
// The file is written beside path and renamed into place, so a reader never sees half a file.
core::Status write_fits(const std::string& path, const ImageU16& image, const Header& header,
                        const FitsWriteOptions& options = {});
core::Status write_fits(const std::string& path, const ImageF& image, const Header& header,
                        const FitsWriteOptions& options = {});

// Writes an lvmcam frame (reference/lvm-software.md §4.3): an empty primary HDU, a RICE_1
// compressed image extension EXTNAME = 'RAW' holding raw and raw_header, and an empty image
// extension EXTNAME = 'PROC' holding proc_header. overwrite as in FitsWriteOptions.
core::Status write_lvmcam_fits(const std::string& path, const ImageU16& raw,
                               const Header& raw_header, const Header& proc_header,
                               bool overwrite = false);

// An image read from a file, with where it came from.
struct FitsImage {
  ImageF pixels;         // physical values, BZERO/BSCALE applied
  Header header;         // user cards only: no structural or compression cards, no EXTNAME
  int bitpix = 0;        // BITPIX as stored (16 for a BZERO 32768 uint16 image, -32 for float);
                         // ZBITPIX for a compressed HDU
  int hdu_index = 0;     // 0 = primary
  std::string hdu_name;  // EXTNAME, empty when absent
  bool compressed = false;
};

// The header of one HDU, with where it came from.
struct FitsHeader {
  Header header;  // as FitsImage::header
  int hdu_index = 0;
  std::string hdu_name;
};

// Reads the 2-D image of the selected HDU (NAXIS > 2 is accepted only when the extra axes have
// length 1). Integer images of more than 24 bits and double images lose precision in float.
core::Result<FitsImage> read_fits_image(const std::string& path, const HduSelector& hdu = {});
// The same from a FITS file in memory (an INDI BLOB); `label` names it in errors.
core::Result<FitsImage> read_fits_image_from_memory(std::span<const std::uint8_t> bytes,
                                                    const std::string& label,
                                                    const HduSelector& hdu = {});

// Reads the cards of the selected image HDU (an empty HDU such as PROC is fine when selected by
// index or name; the default selects as read_fits_image does). A table HDU is an error.
core::Result<FitsHeader> read_fits_header(const std::string& path, const HduSelector& hdu = {});

enum class HduType { kImage, kAsciiTable, kBinaryTable };

struct HduInfo {
  int index = 0;     // 0 = primary
  std::string name;  // EXTNAME, empty when absent
  HduType type = HduType::kImage;
  bool compressed = false;  // a tile-compressed image (stored as a binary table)
  int bitpix = 0;           // images only; ZBITPIX when compressed
  std::vector<long> axes;   // NAXISn of an image (uncompressed sizes); empty for no data
  bool has_image_data() const;
};

// Every HDU of a file, in order.
core::Result<std::vector<HduInfo>> list_hdus(const std::string& path);

// The cards of header as a string of 80-character FITS records ending with END, formatted by
// cfitsio exactly as write_fits would write them (so wcslib's wcspih can parse them). Structural
// cards are dropped as in write_fits. An error names a card cfitsio cannot format.
core::Result<std::string> format_fits_records(const Header& header);

// Updates the cards of the HDU named extname of an existing file in place (an lvmcam frame's
// PROC HDU after the guider solved it): each card of cards replaces the card of that key, or is
// appended when the HDU has none; COMMENT and HISTORY cards are appended; structural cards are
// ignored as in write_fits; every other card and the data stay as they were. Unlike write_fits
// this is not atomic (cfitsio rewrites the header where it lies), so a reader may see the
// header half-updated. Errors name the file: kNotFound (no file, no such HDU, listing the HDUs),
// kParse (not FITS), kInvalidArgument (a card cfitsio cannot write, a non-finite double),
// kIo (cannot open it for writing).
core::Status update_fits_header(const std::string& path, const std::string& extname,
                                const Header& cards);

// One column of a binary table: a name (TTYPEn), an optional unit (TUNITn) and one value per row.
// Types map to TFORM D (double; NaN is the IEEE null), K (int64), L (logical) and nA (string, n
// the longest value, at least 1).
struct FitsColumn {
  using Values = std::variant<std::vector<double>, std::vector<std::int64_t>, std::vector<bool>,
                              std::vector<std::string>>;
  std::string name;
  std::string unit;
  Values values;
  std::size_t rows() const;
};

// Writes a file of an empty primary HDU holding primary_header and one binary-table extension
// EXTNAME = extname holding table_header and columns (all of the same length). Written beside path
// and renamed into place, as write_fits; overwrite as in FitsWriteOptions. Errors:
// kInvalidArgument (no columns, columns of different lengths, an empty or repeated name, a bad
// card, an existing file without overwrite), kIo as write_fits.
core::Status write_fits_table(const std::string& path, const Header& primary_header,
                              const std::string& extname, const Header& table_header,
                              const std::vector<FitsColumn>& columns, bool overwrite = false);

// The header's DATE-OBS as a Time in its TIMESYS (TAI when the card says so, else UTC, as lvmcam
// and the simulator write them); nullopt without the card. Errors: a DATE-OBS that is not ISO 8601
// (kParse naming the value).
core::Result<std::optional<core::Time>> date_obs(const Header& header);

}  // namespace lvmagp::image
