// libFuzzer target for image/fits.hpp: any bytes as a FITS file in memory (what an INDI camera's
// BLOB or a truncated agcam frame hands the guider) give an image or an error with a message,
// never a crash. An image read has the size it declares, and header cards that format back to
// FITS records.
//
// Left out: tile-compressed HDUs (any input naming ZIMAGE, the keyword that makes cfitsio treat
// a table as a compressed image). cfitsio 4.2 (Debian 12) divides by a zero ZTILEn while moving to
// such an HDU and decodes a corrupt tile past its end (fixed upstream in 4.7.0). lvmagp writes
// checksums on its compressed frames and verifies them before decompressing
// (FitsTest.ACorruptCompressedFrameIsRefusedByItsChecksum); a hostile compressed header still
// reaches cfitsio (docs/faults.md).
#include <cctype>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <string_view>

#include "image/fits.hpp"

namespace {

// In any case: cfitsio matches keyword names without regard to case.
bool names_zimage(const std::uint8_t* data, std::size_t size) {
  constexpr std::string_view kKey = "ZIMAGE";
  for (std::size_t i = 0; i + kKey.size() <= size; ++i) {
    std::size_t k = 0;
    while (k < kKey.size() && std::toupper(data[i + k]) == kKey[k]) ++k;
    if (k == kKey.size()) return true;
  }
  return false;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lvmagp::image;
  if (names_zimage(data, size)) return 0;
  auto img = read_fits_image_from_memory(std::span<const std::uint8_t>(data, size), "fuzz");
  if (!img) {
    if (img.error().message.empty()) std::abort();
    return 0;
  }
  const ImageF& p = img->pixels;
  if (p.width() <= 0 || p.height() <= 0 ||
      p.size() != static_cast<std::size_t>(p.width()) * static_cast<std::size_t>(p.height()))
    std::abort();
  if (auto records = format_fits_records(img->header); records && records->size() % 80 != 0)
    std::abort();
  return 0;
}
