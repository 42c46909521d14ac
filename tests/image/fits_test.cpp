#include "image/fits.hpp"

#include <fitsio.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "../support/temp_dir.hpp"

namespace lvmagp::image {
namespace {

namespace fs = std::filesystem;

// A scratch directory per test, removed afterwards.
class FitsTest : public ::testing::Test {
 protected:
  std::string path(const std::string& name) const { return dir_.file(name); }
  lvmagp::testing::TempDir dir_{"lvmagp_fits"};
};

// A frame that uses the whole 16-bit range, including 0, 32767, 32768 and 65535 (the BZERO
// boundaries), with seeded noise elsewhere.
ImageU16 test_frame_u16(int width, int height, unsigned seed) {
  ImageU16 image(width, height);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> dist(0, 65535);
  for (auto& p : image.pixels()) p = static_cast<std::uint16_t>(dist(rng));
  image.at(0, 0) = 0;
  image.at(1, 0) = 32767;
  image.at(2, 0) = 32768;
  image.at(3, 0) = 65535;
  image.at(width - 1, height - 1) = 12345;
  return image;
}

Header all_types_header() {
  Header h;
  h.set("CAMNAME", "sci.east", "camera name");
  h.set("EXPTIME", 5.0, "exposure time [s]");
  h.set("PIXSCALE", 1.0090909090909091, "arcsec/px, needs 17 digits");
  h.set("TINY", 1.2345678901234567e-300);
  h.set("NEGATIVE", -0.1);
  h.set("GAIN", 5, "e-/ADU");
  h.set("BIGINT", std::int64_t{9007199254740993});  // 2^53 + 1: not representable as a double
  h.set("SOLVED", true);
  h.set("ISFSWEEP", false);
  h.set("QUOTED", "it's \"quoted\"");
  h.set("EMPTYSTR", "");
  h.set("LONGSTR", std::string(150, 'x') + "end", "a CONTINUE'd string");
  h.add_comment("first comment");
  h.add_history("processed by lvmagp");
  h.add_comment("second comment");
  return h;
}

void expect_same_cards(const Header& want, const Header& got) {
  ASSERT_EQ(want.cards().size(), got.cards().size());
  for (std::size_t i = 0; i < want.cards().size(); ++i) {
    const auto& w = want.cards()[i];
    const auto& g = got.cards()[i];
    EXPECT_EQ(w.key, g.key) << "card " << i;
    EXPECT_EQ(w.value, g.value) << "card " << w.key;
    EXPECT_EQ(w.comment, g.comment) << "card " << w.key;
  }
}

TEST_F(FitsTest, Uint16RoundTripIsExact) {
  const ImageU16 frame = test_frame_u16(37, 23, 1);
  ASSERT_TRUE(write_fits(path("a.fits"), frame, Header{}));
  auto read = read_fits_image(path("a.fits"));
  ASSERT_TRUE(read) << read.error().brief();
  EXPECT_EQ(read->bitpix, 16);
  EXPECT_EQ(read->hdu_index, 0);
  EXPECT_FALSE(read->compressed);
  ASSERT_EQ(read->pixels.width(), 37);
  ASSERT_EQ(read->pixels.height(), 23);
  for (int y = 0; y < 23; ++y) {
    for (int x = 0; x < 37; ++x) {
      ASSERT_EQ(read->pixels.at(x, y), static_cast<float>(frame.at(x, y))) << x << "," << y;
    }
  }
  // BZERO/BSCALE are applied, not reported as user cards.
  EXPECT_FALSE(read->header.contains("BZERO"));
  EXPECT_FALSE(read->header.contains("BITPIX"));
}

// The same file's bytes read from memory (an INDI BLOB): the same pixels and cards; a buffer
// cut short of its data and one that is not FITS are errors naming the label.
TEST_F(FitsTest, AFileInMemoryReadsAsTheFileOnDisk) {
  const ImageU16 frame = test_frame_u16(41, 19, 7);
  ASSERT_TRUE(write_fits(path("m.fits"), frame, all_types_header()));
  std::ifstream in(path("m.fits"), std::ios::binary);
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), {});
  auto disk = read_fits_image(path("m.fits"));
  auto memory = read_fits_image_from_memory(bytes, "the BLOB");
  ASSERT_TRUE(disk && memory) << (memory ? "" : memory.error().brief());
  ASSERT_EQ(memory->pixels.width(), 41);
  for (int y = 0; y < 19; ++y)
    for (int x = 0; x < 41; ++x)
      ASSERT_EQ(memory->pixels.at(x, y), static_cast<float>(frame.at(x, y))) << x << "," << y;
  expect_same_cards(disk->header, memory->header);
  const std::vector<std::uint8_t> cut(bytes.begin(), bytes.end() - 2880);
  auto short_read = read_fits_image_from_memory(cut, "the cut BLOB");
  ASSERT_FALSE(short_read);
  EXPECT_NE(short_read.error().message.find("the cut BLOB"), std::string::npos)
      << short_read.error().message;
  const std::vector<std::uint8_t> text(4000, 'x');
  auto not_fits = read_fits_image_from_memory(text, "the text BLOB");
  ASSERT_FALSE(not_fits);
  EXPECT_EQ(not_fits.error().code, lvmagp::core::ErrorCode::kParse);
}

TEST_F(FitsTest, RiceCompressedUint16IsLossless) {
  const ImageU16 frame = test_frame_u16(160, 110, 2);
  FitsWriteOptions options;
  options.compression = FitsCompression::kRice1;
  ASSERT_TRUE(write_fits(path("c.fits"), frame, all_types_header(), options));
  auto read = read_fits_image(path("c.fits"));
  ASSERT_TRUE(read) << read.error().brief();
  EXPECT_TRUE(read->compressed);
  EXPECT_EQ(read->hdu_index, 1);  // cfitsio puts a compressed image after an empty primary
  EXPECT_EQ(read->bitpix, 16);
  for (std::size_t i = 0; i < frame.size(); ++i) {
    ASSERT_EQ(read->pixels.pixels()[i], static_cast<float>(frame.pixels()[i])) << i;
  }
  // None of the ZIMAGE/ZBITPIX/TTYPE1 machinery leaks into the user header.
  expect_same_cards(all_types_header(), read->header);
}

TEST_F(FitsTest, FloatRoundTripIsExact) {
  ImageF image(31, 17);
  std::mt19937 rng(3);
  std::normal_distribution<float> dist(0.0f, 1e4f);
  for (auto& p : image.pixels()) p = dist(rng);
  image.at(0, 0) = 1.0e-30f;
  image.at(1, 0) = -3.4e38f;
  image.at(2, 0) = std::nanf("");
  ASSERT_TRUE(write_fits(path("f.fits"), image, Header{}));
  auto read = read_fits_image(path("f.fits"));
  ASSERT_TRUE(read) << read.error().brief();
  EXPECT_EQ(read->bitpix, -32);
  EXPECT_TRUE(std::isnan(read->pixels.at(2, 0)));
  for (std::size_t i = 0; i < image.size(); ++i) {
    if (i == 2) continue;
    ASSERT_EQ(read->pixels.pixels()[i], image.pixels()[i]) << i;
  }
}

TEST_F(FitsTest, RiceCompressedFloatIsWithinOneQuantizationStep) {
  // RICE of floats quantizes with a step of sigma / q (sigma = the noise cfitsio estimates per
  // tile): with sigma = 10 and q = 16 each pixel must come back within one step, 0.625.
  ImageF image(200, 50);
  std::mt19937 rng(4);
  std::normal_distribution<float> noise(1000.0f, 10.0f);
  for (auto& p : image.pixels()) p = noise(rng);
  FitsWriteOptions options;
  options.compression = FitsCompression::kRice1;
  ASSERT_TRUE(write_fits(path("fc.fits"), image, Header{}, options));
  auto read = read_fits_image(path("fc.fits"));
  ASSERT_TRUE(read) << read.error().brief();
  EXPECT_EQ(read->bitpix, -32);
  double max_error = 0.0;
  for (std::size_t i = 0; i < image.size(); ++i) {
    max_error = std::max(max_error, std::abs(double(read->pixels.pixels()[i]) - image.pixels()[i]));
  }
  EXPECT_LT(max_error, 10.0 / 16.0);
  EXPECT_GT(max_error, 0.0);  // it is lossy: a lossless result would mean quantization was off
}

TEST_F(FitsTest, HeaderCardsOfEveryTypeSurvive) {
  const Header want = all_types_header();
  ASSERT_TRUE(write_fits(path("h.fits"), ImageU16(4, 3, 7), want));
  auto read = read_fits_header(path("h.fits"));
  ASSERT_TRUE(read) << read.error().brief();
  expect_same_cards(want, read->header);
  EXPECT_EQ(std::get<double>(read->header.find("PIXSCALE")->value), 1.0090909090909091);
  EXPECT_EQ(*read->header.get_int("BIGINT"), 9007199254740993);
}

TEST_F(FitsTest, KeysAreUpperCasedAndLongKeysUseHierarch) {
  Header h;
  h.set("CamType", "BFS-PGE-16S7M");  // as lvmcam names it; FITS keys are upper case
  h.set("VERYLONGKEYWORD", 3.5);
  ASSERT_TRUE(write_fits(path("k.fits"), ImageU16(2, 2), h));
  auto read = read_fits_header(path("k.fits"));
  ASSERT_TRUE(read) << read.error().brief();
  EXPECT_EQ(*read->header.get_string("CAMTYPE"), "BFS-PGE-16S7M");
  EXPECT_EQ(*read->header.get_double("VERYLONGKEYWORD"), 3.5);
}

TEST(Header, SetKeepsTheValueType) {
  // Without exact overloads a double or bool argument would pick set(key, int).
  Header h;
  h.set("D", 1.009);
  h.set("F", 0.5f);
  h.set("B", true);
  h.set("L", 7L);
  h.set("U", 7u);
  h.set("S", std::string("text"));
  EXPECT_EQ(std::get<double>(h.find("D")->value), 1.009);
  EXPECT_EQ(std::get<double>(h.find("F")->value), 0.5);
  EXPECT_EQ(std::get<bool>(h.find("B")->value), true);
  EXPECT_EQ(std::get<std::int64_t>(h.find("L")->value), 7);
  EXPECT_EQ(std::get<std::int64_t>(h.find("U")->value), 7);
  EXPECT_EQ(std::get<std::string>(h.find("S")->value), "text");
}

TEST_F(FitsTest, StructuralCardsInAUserHeaderAreIgnored) {
  Header h;
  h.set("BITPIX", 8);
  h.set("NAXIS1", 999);
  h.set("BZERO", 5.0);
  h.set("OBJECT", "M31");
  ASSERT_TRUE(write_fits(path("s.fits"), ImageU16(4, 3, 40000), h));
  auto read = read_fits_image(path("s.fits"));
  ASSERT_TRUE(read) << read.error().brief();
  EXPECT_EQ(read->pixels.width(), 4);
  EXPECT_EQ(read->pixels.at(0, 0), 40000.0f);  // BZERO 32768 from cfitsio, not the user's 5
  ASSERT_EQ(read->header.cards().size(), 1u);
  EXPECT_EQ(*read->header.get_string("OBJECT"), "M31");
}

TEST_F(FitsTest, LvmcamLayoutIsReadableByNameIndexAndDefault) {
  const ImageU16 frame = test_frame_u16(160, 110, 5);
  Header raw;
  raw.set("CAMNAME", "east");
  raw.set("EXPTIME", 5.0);
  raw.set("ZEROPT", 1.5);  // starts with Z, yet is not a compression card
  Header proc;
  proc.set("SOLVED", false);
  proc.set("WCSMODE", "none");
  ASSERT_TRUE(write_lvmcam_fits(path("lvm.fits"), frame, raw, proc));

  auto hdus = list_hdus(path("lvm.fits"));
  ASSERT_TRUE(hdus) << hdus.error().brief();
  ASSERT_EQ(hdus->size(), 3u);
  EXPECT_FALSE((*hdus)[0].has_image_data());
  EXPECT_EQ((*hdus)[1].name, "RAW");
  EXPECT_TRUE((*hdus)[1].compressed);
  EXPECT_TRUE((*hdus)[1].has_image_data());
  EXPECT_EQ((*hdus)[1].axes, (std::vector<long>{160, 110}));
  EXPECT_EQ((*hdus)[2].name, "PROC");
  EXPECT_FALSE((*hdus)[2].compressed);
  EXPECT_FALSE((*hdus)[2].has_image_data());

  for (const HduSelector& sel : {HduSelector{}, HduSelector("RAW"), HduSelector(1)}) {
    auto read = read_fits_image(path("lvm.fits"), sel);
    ASSERT_TRUE(read) << sel.describe() << ": " << read.error().brief();
    EXPECT_EQ(read->hdu_index, 1);
    EXPECT_EQ(read->hdu_name, "RAW");
    for (std::size_t i = 0; i < frame.size(); ++i) {
      ASSERT_EQ(read->pixels.pixels()[i], static_cast<float>(frame.pixels()[i]));
    }
    expect_same_cards(raw, read->header);
  }
  auto p = read_fits_header(path("lvm.fits"), "PROC");
  ASSERT_TRUE(p) << p.error().brief();
  EXPECT_EQ(p->hdu_index, 2);
  expect_same_cards(proc, p->header);
  auto primary = read_fits_header(path("lvm.fits"), 0);
  ASSERT_TRUE(primary);
  EXPECT_TRUE(primary->header.cards().empty());
}

TEST_F(FitsTest, OverwriteOnlyOnRequest) {
  ASSERT_TRUE(write_fits(path("o.fits"), ImageU16(2, 2, 1), Header{}));
  auto again = write_fits(path("o.fits"), ImageU16(2, 2, 2), Header{});
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(again.error().message.find("o.fits"), std::string::npos);
  EXPECT_EQ(read_fits_image(path("o.fits"))->pixels.at(0, 0), 1.0f);  // untouched
  FitsWriteOptions options;
  options.overwrite = true;
  ASSERT_TRUE(write_fits(path("o.fits"), ImageU16(2, 2, 2), Header{}, options));
  EXPECT_EQ(read_fits_image(path("o.fits"))->pixels.at(0, 0), 2.0f);
  EXPECT_FALSE(fs::exists(path("o.fits") + ".lvmagp-tmp"));
}

TEST_F(FitsTest, BracketsInAPathAreNotCfitsioSyntax) {
  const std::string p = path("frame[1].fits");
  ASSERT_TRUE(write_fits(p, ImageU16(3, 3, 9), Header{}));
  EXPECT_TRUE(fs::exists(p));
  auto read = read_fits_image(p);
  ASSERT_TRUE(read) << read.error().brief();
  EXPECT_EQ(read->pixels.at(2, 2), 9.0f);
}

// Every error names the file and says what is wrong.
template <class T>
void expect_error(const core::Result<T>& result, core::ErrorCode code, const std::string& file,
                  const std::string& words) {
  ASSERT_FALSE(result);
  EXPECT_EQ(result.error().code, code) << result.error().brief();
  EXPECT_NE(result.error().message.find(file), std::string::npos) << result.error().message;
  EXPECT_NE(result.error().message.find(words), std::string::npos) << result.error().message;
}

TEST_F(FitsTest, MissingFile) {
  expect_error(read_fits_image(path("nope.fits")), core::ErrorCode::kNotFound, "nope.fits",
               "no such file");
  EXPECT_FALSE(list_hdus(path("nope.fits")));
  EXPECT_FALSE(read_fits_header(path("nope.fits")));
}

TEST_F(FitsTest, NotAFitsFile) {
  std::ofstream(path("text.fits")) << "this is a text file, not FITS\n";
  expect_error(read_fits_image(path("text.fits")), core::ErrorCode::kParse, "text.fits",
               "not a FITS file");
  std::ofstream(path("empty.fits")).close();
  expect_error(read_fits_image(path("empty.fits")), core::ErrorCode::kParse, "empty.fits",
               "not a FITS file");
}

void truncate_to_half(const std::string& p) {
  const auto size = fs::file_size(p);
  fs::resize_file(p, size / 2);
}

TEST_F(FitsTest, TruncatedFiles) {
  ASSERT_TRUE(write_fits(path("t.fits"), test_frame_u16(300, 200, 6), Header{}));
  truncate_to_half(path("t.fits"));
  expect_error(read_fits_image(path("t.fits")), core::ErrorCode::kIo, "t.fits", "truncated");

  ASSERT_TRUE(write_lvmcam_fits(path("tl.fits"), test_frame_u16(300, 200, 7), Header{}, Header{}));
  truncate_to_half(path("tl.fits"));
  expect_error(read_fits_image(path("tl.fits")), core::ErrorCode::kIo, "tl.fits", "truncated");

  // Cut inside the first header block: the header itself is incomplete.
  ASSERT_TRUE(write_fits(path("th.fits"), ImageU16(2, 2), Header{}));
  fs::resize_file(path("th.fits"), 1000);
  auto r = read_fits_image(path("th.fits"));
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("th.fits"), std::string::npos);
}

// An lvmcam frame carries RAW's CHECKSUM/DATASUM; a byte flipped inside its compressed tiles is
// refused before cfitsio decompresses it (its Rice decoder reads past a corrupt tile).
TEST_F(FitsTest, ACorruptCompressedFrameIsRefusedByItsChecksum) {
  ASSERT_TRUE(write_lvmcam_fits(path("c.fits"), test_frame_u16(160, 110, 8), Header{}, Header{}));
  ASSERT_TRUE(read_fits_image(path("c.fits")));
  std::string bytes;
  {
    std::ifstream in(path("c.fits"), std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  // RAW's data: from the block after its END card to the PROC header's block.
  const std::size_t raw = bytes.find("EXTNAME = 'RAW");
  const std::size_t proc = bytes.find("EXTNAME = 'PROC");
  ASSERT_NE(raw, std::string::npos);
  ASSERT_NE(proc, std::string::npos);
  std::size_t end = (raw / 80 + 1) * 80;
  while (end + 80 <= bytes.size() && bytes.compare(end, 80, "END" + std::string(77, ' ')) != 0)
    end += 80;
  const std::size_t data_start = (end / 2880 + 1) * 2880;
  const std::size_t data_end = proc / 2880 * 2880;
  ASSERT_LT(data_start + 2880, data_end);
  bytes[(data_start + data_end) / 2] ^= 0x5a;
  std::ofstream(path("c.fits"), std::ios::binary | std::ios::trunc) << bytes;
  expect_error(read_fits_image(path("c.fits")), core::ErrorCode::kIo, "c.fits",
               "DATASUM does not match");
}

TEST_F(FitsTest, MissingHdu) {
  ASSERT_TRUE(write_lvmcam_fits(path("l.fits"), ImageU16(8, 8), Header{}, Header{}));
  expect_error(read_fits_image(path("l.fits"), "GUIDERDATA"), core::ErrorCode::kNotFound, "l.fits",
               "no HDU named 'GUIDERDATA' (HDUs: 0, 'RAW', 'PROC')");
  expect_error(read_fits_image(path("l.fits"), 3), core::ErrorCode::kNotFound, "l.fits",
               "no HDU 3");
  expect_error(read_fits_image(path("l.fits"), -1), core::ErrorCode::kNotFound, "l.fits",
               "no HDU -1");
}

TEST_F(FitsTest, HduWithoutImageData) {
  ASSERT_TRUE(write_lvmcam_fits(path("l.fits"), ImageU16(8, 8), Header{}, Header{}));
  expect_error(read_fits_image(path("l.fits"), "PROC"), core::ErrorCode::kNotFound, "l.fits",
               "HDU 2 ('PROC') has no image data");
  expect_error(read_fits_image(path("l.fits"), 0), core::ErrorCode::kNotFound, "l.fits",
               "has no image data");
}

// A binary table written with cfitsio directly, as another program would.
TEST_F(FitsTest, TableHduIsTheWrongType) {
  const std::string p = path("table.fits");
  fitsfile* f = nullptr;
  int status = 0;
  fits_create_diskfile(&f, p.c_str(), &status);
  fits_create_img(f, BYTE_IMG, 0, nullptr, &status);
  char* ttype[] = {const_cast<char*>("FLUX")};
  char* tform[] = {const_cast<char*>("1E")};
  fits_create_tbl(f, BINARY_TBL, 3, 1, ttype, tform, nullptr, "SOURCES", &status);
  fits_close_file(f, &status);
  ASSERT_EQ(status, 0);
  expect_error(read_fits_image(p, "SOURCES"), core::ErrorCode::kInvalidArgument, "table.fits",
               "HDU 1 ('SOURCES') is a binary table, not an image");
  expect_error(read_fits_image(p), core::ErrorCode::kNotFound, "table.fits",
               "no HDU holds image data");
  auto hdus = list_hdus(p);
  ASSERT_TRUE(hdus);
  ASSERT_EQ(hdus->size(), 2u);
  EXPECT_EQ((*hdus)[1].type, HduType::kBinaryTable);
}

TEST_F(FitsTest, BadCardsAreErrors) {
  Header h;
  h.set("EXPTIME", std::nan(""));
  auto st = write_fits(path("n.fits"), ImageU16(2, 2), h);
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(st.error().message.find("EXPTIME"), std::string::npos);
  EXPECT_FALSE(fs::exists(path("n.fits")));  // nothing half-written is left behind
  EXPECT_FALSE(fs::exists(path("n.fits") + ".lvmagp-tmp"));

  FitsWriteOptions options;
  options.float_quantize_level = 0.0f;
  auto v = options.validate();
  ASSERT_FALSE(v);
  EXPECT_NE(v.error().message.find("float_quantize_level"), std::string::npos);
  EXPECT_TRUE(FitsWriteOptions{}.validate());
}

TEST(FitsRecords, EightyCharacterRecordsEndingWithEnd) {
  Header h;
  h.set("CRVAL1", 10.5);
  h.set("CTYPE1", "RA---TAN");
  h.add_comment("hello");
  auto text = format_fits_records(h);
  ASSERT_TRUE(text) << text.error().brief();
  ASSERT_EQ(text->size() % 80, 0u);
  // Only the user's cards: cfitsio's two COMMENT cards citing the FITS paper are removed.
  ASSERT_EQ(text->size(), 4u * 80) << *text;
  EXPECT_EQ(text->substr(0, 80).find("CRVAL1  =                 10.5"), 0u) << *text;
  EXPECT_EQ(text->substr(80, 20), "CTYPE1  = 'RA---TAN'");
  EXPECT_EQ(text->substr(160, 13), "COMMENT hello");
  EXPECT_EQ(text->substr(240, 3), "END");
}

}  // namespace
}  // namespace lvmagp::image

namespace lvmagp::image {
namespace {

// The guider's PROC update: cards of the same key are replaced in place (no second SOLVED), new
// ones appended, the rest of the HDU and the pixels of RAW untouched.
TEST_F(FitsTest, UpdateHeaderReplacesAndAppendsCardsInPlace) {
  const ImageU16 frame = test_frame_u16(40, 30, 9);
  Header raw;
  raw.set("CAMNAME", "east");
  Header proc;
  proc.set("TELESCOP", "sci");
  proc.set("SOLVED", false, "Was an astrometric solution found?");
  proc.set("WCSMODE", "none");
  ASSERT_TRUE(write_lvmcam_fits(path("f.fits"), frame, raw, proc));
  Header update;
  update.set("SOLVED", true, "Was an astrometric solution found?");
  update.set("WCSMODE", "astrometrynet");
  update.set("FWHM", 1.2345678901234567, "[arcsec] FWHM from sources");
  update.set("NSTARS", 12);
  update.set("NAXIS", 2);  // structural: ignored
  ASSERT_TRUE(update_fits_header(path("f.fits"), "PROC", update));

  auto p = read_fits_header(path("f.fits"), "PROC");
  ASSERT_TRUE(p) << p.error().brief();
  Header want;
  want.set("TELESCOP", "sci");
  want.set("SOLVED", true, "Was an astrometric solution found?");
  want.set("WCSMODE", "astrometrynet");
  want.set("FWHM", 1.2345678901234567, "[arcsec] FWHM from sources");
  want.set("NSTARS", 12);
  expect_same_cards(want, p->header);
  auto r = read_fits_image(path("f.fits"), "RAW");
  ASSERT_TRUE(r) << r.error().brief();
  expect_same_cards(raw, r->header);
  for (std::size_t i = 0; i < frame.size(); ++i)
    ASSERT_EQ(r->pixels.pixels()[i], static_cast<float>(frame.pixels()[i]));
}

TEST_F(FitsTest, UpdateHeaderErrorsNameTheFile) {
  Header h;
  h.set("SOLVED", true);
  expect_error(update_fits_header(path("none.fits"), "PROC", h), core::ErrorCode::kNotFound,
               "none.fits", "no such file");
  ASSERT_TRUE(write_fits(path("plain.fits"), ImageU16(4, 4), Header{}));
  expect_error(update_fits_header(path("plain.fits"), "PROC", h), core::ErrorCode::kNotFound,
               "plain.fits", "no HDU named 'PROC'");
  ASSERT_TRUE(write_lvmcam_fits(path("l.fits"), ImageU16(8, 8), Header{}, Header{}));
  Header bad;
  bad.set("FWHM", std::nan(""));
  expect_error(update_fits_header(path("l.fits"), "PROC", bad), core::ErrorCode::kInvalidArgument,
               "l.fits", "not finite");
}

// A one-row table of every column type, read back with bare cfitsio.
TEST_F(FitsTest, TableOfEveryColumnTypeReadsBackWithCfitsio) {
  Header primary;
  primary.set("TELESCOP", "sci");
  Header table;
  table.set("FRAMENO", 42);
  std::vector<FitsColumn> cols = {
      {"ra", "deg", std::vector<double>{12.5, std::nan("")}},
      {"frameno", "", std::vector<std::int64_t>{42, 9007199254740993}},
      {"applied", "", std::vector<bool>{true, false}},
      {"file_east", "", std::vector<std::string>{"lvm.sci.agcam.east_00000042.fits", ""}}};
  ASSERT_TRUE(write_fits_table(path("t.fits"), primary, "GUIDERDATA", table, cols));
  auto hdus = list_hdus(path("t.fits"));
  ASSERT_TRUE(hdus);
  ASSERT_EQ(hdus->size(), 2u);
  EXPECT_EQ((*hdus)[1].name, "GUIDERDATA");
  EXPECT_EQ((*hdus)[1].type, HduType::kBinaryTable);
  auto ph = read_fits_header(path("t.fits"), 0);
  ASSERT_TRUE(ph);
  expect_same_cards(primary, ph->header);

  fitsfile* f = nullptr;
  int status = 0;
  fits_open_table(&f, (path("t.fits") + "[GUIDERDATA]").c_str(), READONLY, &status);
  ASSERT_EQ(status, 0);
  long nrows = 0;
  fits_get_num_rows(f, &nrows, &status);
  EXPECT_EQ(nrows, 2);
  long frameno = 0;
  fits_read_key(f, TLONG, "FRAMENO", &frameno, nullptr, &status);
  EXPECT_EQ(frameno, 42);
  double ra[2] = {};
  int anynul = 0;
  fits_read_col(f, TDOUBLE, 1, 1, 1, 2, nullptr, ra, &anynul, &status);
  LONGLONG fn[2] = {};
  fits_read_col(f, TLONGLONG, 2, 1, 1, 2, nullptr, fn, &anynul, &status);
  char applied[2] = {};
  fits_read_col(f, TLOGICAL, 3, 1, 1, 2, nullptr, applied, &anynul, &status);
  char name0[64] = {}, name1[64] = {};
  char* names[2] = {name0, name1};
  fits_read_col(f, TSTRING, 4, 1, 1, 2, nullptr, names, &anynul, &status);
  char unit[FLEN_VALUE] = {};
  fits_read_key(f, TSTRING, "TUNIT1", unit, nullptr, &status);
  fits_close_file(f, &status);
  ASSERT_EQ(status, 0);
  EXPECT_EQ(ra[0], 12.5);
  EXPECT_TRUE(std::isnan(ra[1]));
  EXPECT_EQ(fn[1], 9007199254740993);
  EXPECT_EQ(applied[0], 1);
  EXPECT_EQ(applied[1], 0);
  EXPECT_STREQ(name0, "lvm.sci.agcam.east_00000042.fits");
  EXPECT_STREQ(name1, " ");  // cfitsio reads an all-blank cell as one space; astropy as "".
  EXPECT_STREQ(unit, "deg");
}

TEST_F(FitsTest, TableOfUnequalColumnsIsRefused) {
  std::vector<FitsColumn> cols = {{"a", "", std::vector<double>{1.0}},
                                  {"b", "", std::vector<double>{1.0, 2.0}}};
  expect_error(write_fits_table(path("t.fits"), Header{}, "T", Header{}, cols),
               core::ErrorCode::kInvalidArgument, "t.fits", "column 'b' has 2 rows");
  expect_error(write_fits_table(path("t.fits"), Header{}, "T", Header{}, {}),
               core::ErrorCode::kInvalidArgument, "t.fits", "needs columns");
  EXPECT_FALSE(fs::exists(path("t.fits")));
}

}  // namespace
}  // namespace lvmagp::image
