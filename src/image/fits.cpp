#include "image/fits.hpp"

#include <fitsio.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <string_view>
#include <system_error>
#include <type_traits>

namespace lvmagp::image {

namespace {

namespace fs = std::filesystem;
using core::ErrorCode;

// Closes a cfitsio handle on every path out of a function.
struct FitsCloser {
  void operator()(fitsfile* file) const noexcept {
    int status = 0;
    fits_close_file(file, &status);
  }
};
using FitsFile = std::unique_ptr<fitsfile, FitsCloser>;

std::string cfitsio_text(int status) {
  char text[FLEN_STATUS] = {};
  fits_get_errstatus(status, text);
  return std::string(text) + " (cfitsio status " + std::to_string(status) + ")";
}

core::Error error_at(const std::string& path, ErrorCode code, const std::string& what) {
  return core::Error{code, "FITS file '" + path + "': " + what};
}

// Maps a cfitsio status to our codes: running off the end is a truncated file, a malformed
// header is a parse error, anything else an I/O failure.
core::Error cfitsio_error(const std::string& path, const std::string& what, int status) {
  ErrorCode code = ErrorCode::kIo;
  std::string reason = cfitsio_text(status);
  switch (status) {
    case END_OF_FILE:
    case READ_ERROR:
      reason = "the file is truncated or unreadable: " + reason;
      break;
    case NO_SIMPLE:
    case BAD_SIMPLE:
    case NO_BITPIX:
    case NO_NAXIS:
    case BAD_BITPIX:
    case BAD_NAXIS:
    case BAD_ORDER:
    case NO_END:
    case UNKNOWN_REC:
    case UNKNOWN_EXT:
    case NO_XTENSION:
    case BAD_HEADER_FILL:
      code = ErrorCode::kParse;
      reason = "malformed FITS header: " + reason;
      break;
    default:
      break;
  }
  return error_at(path, code, what + ": " + reason);
}

// key is prefix followed by one or more digits (NAXIS1, ZTILE2, TFORM10).
bool is_indexed(std::string_view key, std::string_view prefix) {
  if (key.size() <= prefix.size() || key.substr(0, prefix.size()) != prefix) return false;
  for (char c : key.substr(prefix.size())) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

// Cards that describe the file's structure (cfitsio writes them itself) or its tile
// compression; they are neither returned by a read nor written from a user's Header.
bool is_structural(std::string_view key) {
  static constexpr std::array<std::string_view, 34> kFixed = {
      "SIMPLE",   "BITPIX",   "NAXIS",    "EXTEND",   "XTENSION", "PCOUNT",   "GCOUNT",
      "BZERO",    "BSCALE",   "BLANK",    "EXTNAME",  "CHECKSUM", "DATASUM",  "END",
      "CONTINUE", "LONGSTRN", "TFIELDS",  "THEAP",    "ZIMAGE",   "ZBITPIX",  "ZNAXIS",
      "ZCMPTYPE", "ZQUANTIZ", "ZDITHER0", "ZSIMPLE",  "ZEXTEND",  "ZBLOCKED", "ZTENSION",
      "ZPCOUNT",  "ZGCOUNT",  "ZHECKSUM", "ZDATASUM", "ZBLANK",   "ZTHEAP"};
  static constexpr std::array<std::string_view, 10> kIndexed = {
      "NAXIS", "ZNAXIS", "ZTILE", "ZNAME", "ZVAL", "TTYPE", "TFORM", "TUNIT", "TZERO", "TSCAL"};
  for (auto k : kFixed) {
    if (key == k) return true;
  }
  for (auto k : kIndexed) {
    if (is_indexed(key, k)) return true;
  }
  return false;
}

bool is_commentary(std::string_view key) {
  return key == "COMMENT" || key == "HISTORY" || key.empty();
}

// Writes one user card into the current HDU; with update, a card of the same key is replaced
// (cfitsio's update calls) instead of a second one being appended.
core::Status write_card(fitsfile* file, const HeaderCard& card, const std::string& where,
                        bool update = false) {
  int status = 0;
  const char* key = card.key.c_str();
  const char* comment = card.comment.empty() ? nullptr : card.comment.c_str();
  if (card.key == "COMMENT" || card.key == "HISTORY" || card.key.empty()) {
    const auto* text = std::get_if<std::string>(&card.value);
    if (!text) {
      return core::fail(ErrorCode::kInvalidArgument,
                        where + ": commentary card '" + card.key + "' must hold a string");
    }
    if (card.key == "COMMENT") {
      fits_write_comment(file, text->c_str(), &status);
    } else if (card.key == "HISTORY") {
      fits_write_history(file, text->c_str(), &status);
    } else {
      // A blank-keyword commentary card: 8 spaces, then the text (cut at 72 characters).
      std::string record = "        " + text->substr(0, 72);
      fits_write_record(file, record.c_str(), &status);
    }
  } else if (const auto* s = std::get_if<std::string>(&card.value)) {
    if (update)
      fits_update_key_longstr(file, key, s->c_str(), comment, &status);
    else
      fits_write_key_longstr(file, key, s->c_str(), comment, &status);
  } else if (const auto* d = std::get_if<double>(&card.value)) {
    if (!std::isfinite(*d)) {
      return core::fail(ErrorCode::kInvalidArgument,
                        where + ": card " + card.key + " = " + std::to_string(*d) +
                            " is not finite; FITS cannot store NaN or infinity in a header");
    }
    // 17 significant digits: every double survives the text round trip exactly.
    if (update)
      fits_update_key_dbl(file, key, *d, -17, comment, &status);
    else
      fits_write_key_dbl(file, key, *d, -17, comment, &status);
  } else if (const auto* i = std::get_if<std::int64_t>(&card.value)) {
    if (update)
      fits_update_key_lng(file, key, static_cast<LONGLONG>(*i), comment, &status);
    else
      fits_write_key_lng(file, key, static_cast<LONGLONG>(*i), comment, &status);
  } else if (const auto* b = std::get_if<bool>(&card.value)) {
    if (update)
      fits_update_key_log(file, key, *b ? 1 : 0, comment, &status);
    else
      fits_write_key_log(file, key, *b ? 1 : 0, comment, &status);
  }
  if (status != 0) {
    return core::fail(ErrorCode::kInvalidArgument,
                      where + ": cannot write card '" + card.key + "': " + cfitsio_text(status));
  }
  return core::ok();
}

core::Status write_cards(fitsfile* file, const Header& header, const std::string& where,
                         bool update = false) {
  for (const auto& card : header.cards()) {
    if (!is_commentary(card.key) && is_structural(card.key)) continue;
    if (auto st = write_card(file, card, where, update); !st) return st;
  }
  return core::ok();
}

std::string trim_right(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  return s;
}

// Appends a user card to header the way Header would hold it.
void append(Header& header, HeaderCard card) {
  if (card.key == "COMMENT") {
    header.add_comment(std::get<std::string>(std::move(card.value)));
  } else if (card.key == "HISTORY") {
    header.add_history(std::get<std::string>(std::move(card.value)));
  } else {
    header.set(card.key, std::move(card.value), std::move(card.comment));
  }
}

// Parses keyword record n and appends it to header, unless it is to be skipped (structural,
// CONTINUE, or with an undefined value).
core::Status read_card(fitsfile* file, int n, const std::string& path, Header& header) {
  int status = 0;
  char record[FLEN_CARD] = {};
  fits_read_record(file, n, record, &status);
  char name[FLEN_KEYWORD] = {};
  int length = 0;
  fits_get_keyname(record, name, &length, &status);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "reading header record", status));
  const std::string key = name;
  if (is_commentary(key)) {
    const std::string text(record);
    append(header, HeaderCard{key, trim_right(text.size() > 8 ? text.substr(8) : ""), {}});
    return core::ok();
  }
  if (is_structural(key)) return core::ok();

  char value[FLEN_VALUE] = {};
  char comment[FLEN_COMMENT] = {};
  fits_parse_value(record, value, comment, &status);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "parsing card " + key, status));
  if (value[0] == '\0') return core::ok();  // undefined value: dropped
  char type = 0;
  fits_get_keytype(value, &type, &status);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "parsing card " + key, status));

  HeaderCard card{key, std::string(), trim_right(comment)};
  switch (type) {
    case 'C': {
      // Reassembles CONTINUE'd long strings too.
      char* text = nullptr;
      char long_comment[FLEN_COMMENT] = {};  // of a CONTINUE'd string: on its last card
      fits_read_key_longstr(file, key.c_str(), &text, long_comment, &status);
      if (status != 0) return tl::unexpected(cfitsio_error(path, "reading card " + key, status));
      card.comment = trim_right(long_comment);
      if (card.comment.starts_with(' ')) card.comment.erase(0, 1);  // the space after '/'
      card.value = trim_right(text ? text : "");
      fits_free_memory(text, &status);
      break;
    }
    case 'L':
      card.value = (value[0] == 'T');
      break;
    case 'I':
      card.value = static_cast<std::int64_t>(std::strtoll(value, nullptr, 10));
      break;
    case 'F': {
      std::string text = value;
      for (auto& c : text) {
        if (c == 'D' || c == 'd') c = 'E';  // Fortran double exponent
      }
      card.value = std::strtod(text.c_str(), nullptr);
      break;
    }
    default:  // complex values: kept as their text
      card.value = std::string(value);
      break;
  }
  append(header, std::move(card));
  return core::ok();
}

core::Result<Header> read_cards(fitsfile* file, const std::string& path) {
  int status = 0;
  int nkeys = 0;
  fits_get_hdrspace(file, &nkeys, nullptr, &status);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "reading header", status));
  Header header;
  for (int n = 1; n <= nkeys; ++n) {
    if (auto st = read_card(file, n, path, header); !st) return tl::unexpected(st.error());
  }
  return header;
}

// Opens an existing file read-only after checking, with clearer messages than cfitsio's, that
// it exists and starts like a FITS file. fits_open_diskfile does not parse cfitsio's extended
// file-name syntax, so brackets in a path are just characters.
core::Result<FitsFile> open_for_reading(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    return tl::unexpected(error_at(path, ErrorCode::kNotFound, "no such file"));
  }
  if (!fs::is_regular_file(path, ec)) {
    return tl::unexpected(error_at(path, ErrorCode::kInvalidArgument, "not a regular file"));
  }
  {
    std::ifstream in(path, std::ios::binary);
    char start[9] = {};
    in.read(start, 9);
    if (in.gcount() < 9 || std::string_view(start, 9) != "SIMPLE  =") {
      return tl::unexpected(error_at(path, ErrorCode::kParse,
                                     "not a FITS file (it does not start with 'SIMPLE  =')"));
    }
  }
  fitsfile* raw = nullptr;
  int status = 0;
  fits_open_diskfile(&raw, path.c_str(), READONLY, &status);
  FitsFile file(raw);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "cannot open", status));
  return file;
}

std::string extname_of(fitsfile* file) {
  int status = 0;
  char name[FLEN_VALUE] = {};
  fits_read_key(file, TSTRING, "EXTNAME", name, nullptr, &status);
  return status == 0 ? trim_right(name) : std::string();
}

std::string hdu_label(int index, const std::string& name) {
  std::string label = "HDU " + std::to_string(index);
  if (!name.empty()) label += " ('" + name + "')";
  return label;
}

// Describes the current HDU; the caller has moved there.
core::Result<HduInfo> describe_current(fitsfile* file, int index, const std::string& path) {
  int status = 0;
  HduInfo info;
  info.index = index;
  info.name = extname_of(file);
  int type = 0;
  fits_get_hdu_type(file, &type, &status);
  info.compressed = fits_is_compressed_image(file, &status) != 0;
  if (status != 0)
    return tl::unexpected(cfitsio_error(path, "reading " + hdu_label(index, info.name), status));
  if (info.compressed || type == IMAGE_HDU) {
    info.type = HduType::kImage;
    int naxis = 0;
    std::array<long, 9> naxes{};
    fits_get_img_param(file, static_cast<int>(naxes.size()), &info.bitpix, &naxis, naxes.data(),
                       &status);
    if (status != 0) {
      return tl::unexpected(cfitsio_error(path, "reading " + hdu_label(index, info.name), status));
    }
    info.axes.assign(naxes.begin(), naxes.begin() + std::min<int>(naxis, 9));
  } else {
    info.type = type == ASCII_TBL ? HduType::kAsciiTable : HduType::kBinaryTable;
  }
  return info;
}

// Moves to HDU index (0-based); false when there is no such HDU.
core::Result<bool> move_to(fitsfile* file, int index, const std::string& path) {
  int status = 0;
  int type = 0;
  fits_movabs_hdu(file, index + 1, &type, &status);
  if (status == END_OF_FILE || status == BAD_HDU_NUM) return false;
  if (status != 0)
    return tl::unexpected(cfitsio_error(path, "moving to HDU " + std::to_string(index), status));
  return true;
}

core::Result<std::vector<HduInfo>> list_open(fitsfile* file, const std::string& path) {
  std::vector<HduInfo> hdus;
  for (int index = 0;; ++index) {
    auto moved = move_to(file, index, path);
    if (!moved) return tl::unexpected(moved.error());
    if (!*moved) break;
    auto info = describe_current(file, index, path);
    if (!info) return tl::unexpected(info.error());
    hdus.push_back(std::move(*info));
  }
  return hdus;
}

std::string names_of(const std::vector<HduInfo>& hdus) {
  std::string names;
  for (const auto& h : hdus) {
    if (!names.empty()) names += ", ";
    names += h.name.empty() ? std::to_string(h.index) : "'" + h.name + "'";
  }
  return names;
}

// Moves to the selected HDU and describes it. A table is refused here; an empty image is left
// to the caller (a header may be read from it, pixels may not).
core::Result<HduInfo> select(fitsfile* file, const HduSelector& selector, const std::string& path) {
  auto hdus = list_open(file, path);
  if (!hdus) return tl::unexpected(hdus.error());
  const HduInfo* chosen = nullptr;
  if (const int* index = selector.index()) {
    if (*index < 0 || *index >= static_cast<int>(hdus->size())) {
      return tl::unexpected(error_at(path, ErrorCode::kNotFound,
                                     "no HDU " + std::to_string(*index) + " (the file has " +
                                         std::to_string(hdus->size()) + ", numbered from 0)"));
    }
    chosen = &(*hdus)[*index];
  } else if (const std::string* name = selector.name()) {
    for (const auto& h : *hdus) {
      if (h.name == *name) {
        chosen = &h;
        break;
      }
    }
    if (!chosen) {
      return tl::unexpected(
          error_at(path, ErrorCode::kNotFound,
                   "no HDU named '" + *name + "' (HDUs: " + names_of(*hdus) + ")"));
    }
  } else {
    for (const auto& h : *hdus) {
      if (h.has_image_data()) {
        chosen = &h;
        break;
      }
    }
    if (!chosen) {
      return tl::unexpected(error_at(path, ErrorCode::kNotFound,
                                     "no HDU holds image data (HDUs: " + names_of(*hdus) + ")"));
    }
  }
  if (chosen->type != HduType::kImage) {
    const char* kind = chosen->type == HduType::kAsciiTable ? "an ASCII table" : "a binary table";
    return tl::unexpected(
        error_at(path, ErrorCode::kInvalidArgument,
                 hdu_label(chosen->index, chosen->name) + " is " + kind + ", not an image"));
  }
  auto moved = move_to(file, chosen->index, path);
  if (!moved) return tl::unexpected(moved.error());
  return *chosen;
}

// The data of the current HDU must lie inside the file; cfitsio would otherwise report a
// truncation only once it reads the missing bytes.
// `size`: the bytes the file has (on disk or in memory).
core::Status check_complete(fitsfile* file, const HduInfo& hdu, const std::string& path,
                            LONGLONG size) {
  int status = 0;
  LONGLONG head_start = 0, data_start = 0, data_end = 0;
  fits_get_hduaddrll(file, &head_start, &data_start, &data_end, &status);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "reading HDU address", status));
  // data_end includes the padding to a whole 2880-byte block, which FITS requires.
  if (size < data_end) {
    return core::fail(ErrorCode::kIo, "FITS file '" + path +
                                          "': truncated: " + hdu_label(hdu.index, hdu.name) +
                                          " needs " + std::to_string(data_end) +
                                          " bytes but the file has " + std::to_string(size));
  }
  return core::ok();
}

// cfitsio's tile decoders (4.2, Debian 12) read past the end of a corrupt tile (fixed upstream in
// 4.7): a compressed HDU that carries CHECKSUM/DATASUM is verified before it is decompressed, so
// a truncated or bit-flipped frame is refused instead of crashing the reader.
core::Status check_checksums(fitsfile* file, const std::string& label, const std::string& path) {
  int status = 0, data_ok = 0, hdu_ok = 0;
  fits_verify_chksum(file, &data_ok, &hdu_ok, &status);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "verifying " + label, status));
  if (data_ok == -1 || hdu_ok == -1)
    return core::fail(ErrorCode::kIo, "FITS file '" + path + "': " + label + " is corrupt: its " +
                                          (data_ok == -1 ? "DATASUM" : "CHECKSUM") +
                                          " does not match");
  return core::ok();
}

// A new file is written at a temporary path beside the target and renamed into place.
class PendingFile {
 public:
  explicit PendingFile(std::string path) : path_(std::move(path)), temp_(path_ + ".lvmagp-tmp") {}
  ~PendingFile() {
    file_.reset();
    if (!committed_) {
      std::error_code ec;
      fs::remove(temp_, ec);
    }
  }
  PendingFile(const PendingFile&) = delete;
  PendingFile& operator=(const PendingFile&) = delete;

  core::Status create(bool overwrite) {
    std::error_code ec;
    if (!overwrite && fs::exists(path_, ec)) {
      return core::fail(ErrorCode::kInvalidArgument,
                        "FITS file '" + path_ + "': already exists and overwrite is false");
    }
    fs::remove(temp_, ec);
    fitsfile* raw = nullptr;
    int status = 0;
    fits_create_diskfile(&raw, temp_.c_str(), &status);
    file_.reset(raw);
    if (status != 0) return tl::unexpected(cfitsio_error(path_, "cannot create", status));
    return core::ok();
  }

  // Closes the file (flushing it) and renames it to the target path.
  core::Status commit() {
    int status = 0;
    fits_close_file(file_.release(), &status);
    if (status != 0) return tl::unexpected(cfitsio_error(path_, "writing", status));
    std::error_code ec;
    fs::rename(temp_, path_, ec);
    if (ec) return core::fail(ErrorCode::kIo, "FITS file '" + path_ + "': rename: " + ec.message());
    committed_ = true;
    return core::ok();
  }

  fitsfile* get() const { return file_.get(); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::string temp_;
  FitsFile file_;
  bool committed_ = false;
};

// Resets cfitsio's compression request. Not NOCOMPRESS (-1): cfitsio 4.2 treats any non-zero
// request as "compress", and a -1 request makes the next pixel write fail with status 410.
constexpr int kNoCompression = 0;

template <class T>
constexpr int kBitpix = std::is_same_v<T, std::uint16_t> ? USHORT_IMG : FLOAT_IMG;
template <class T>
constexpr int kDatatype = std::is_same_v<T, std::uint16_t> ? TUSHORT : TFLOAT;

// cfitsio adds two COMMENT cards citing the FITS paper to every primary header it creates; they
// would come back as the user's comments, so they are removed right after the HDU is made.
void remove_boilerplate_comments(fitsfile* file) {
  int status = 0;
  int nkeys = 0;
  fits_get_hdrspace(file, &nkeys, nullptr, &status);
  for (int n = nkeys; n >= 1 && status == 0; --n) {
    char record[FLEN_CARD] = {};
    fits_read_record(file, n, record, &status);
    const std::string_view text(record);
    if (text.starts_with("COMMENT   FITS (Flexible Image Transport System) format is") ||
        text.starts_with("COMMENT   and Astrophysics', volume 376, page 359")) {
      fits_delete_record(file, n, &status);
    }
  }
}

core::Status set_extname(fitsfile* file, const std::string& name, const std::string& path) {
  if (name.empty()) return core::ok();
  int status = 0;
  fits_update_key_str(file, "EXTNAME", name.c_str(), nullptr, &status);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "writing EXTNAME", status));
  return core::ok();
}

// Appends one image HDU (the primary when the file is empty) with its cards and pixels.
template <class T>
core::Status append_image(fitsfile* file, const Image<T>& image, const Header& header,
                          FitsCompression compression, float quantize_level,
                          const std::string& extname, const std::string& path) {
  int status = 0;
  if (compression == FitsCompression::kRice1) {
    fits_set_compression_type(file, RICE_1, &status);
    if constexpr (std::is_same_v<T, float>) fits_set_quantize_level(file, quantize_level, &status);
  } else {
    fits_set_compression_type(file, kNoCompression, &status);
  }
  std::array<long, 2> naxes = {image.width(), image.height()};
  fits_create_img(file, kBitpix<T>, 2, naxes.data(), &status);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "creating the image HDU", status));
  remove_boilerplate_comments(file);
  if (auto st = set_extname(file, extname, path); !st) return st;
  if (auto st = write_cards(file, header, "FITS file '" + path + "'"); !st) return st;
  if (!image.empty()) {
    fits_write_img(file, kDatatype<T>, 1, static_cast<LONGLONG>(image.size()),
                   const_cast<T*>(image.data()), &status);
  }
  if (status != 0) return tl::unexpected(cfitsio_error(path, "writing pixels", status));
  // A compressed HDU is checked against these before it is decompressed (check_checksums).
  if (compression != FitsCompression::kNone) fits_write_chksum(file, &status);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "writing the checksums", status));
  return core::ok();
}

// Appends an HDU without data (NAXIS = 0): the primary when the file is empty, else an IMAGE
// extension.
core::Status append_empty(fitsfile* file, const Header& header, const std::string& extname,
                          const std::string& path) {
  int status = 0;
  fits_set_compression_type(file, kNoCompression, &status);
  fits_create_img(file, BYTE_IMG, 0, nullptr, &status);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "creating an empty HDU", status));
  remove_boilerplate_comments(file);
  if (auto st = set_extname(file, extname, path); !st) return st;
  return write_cards(file, header, "FITS file '" + path + "'");
}

template <class T>
core::Status write_single(const std::string& path, const Image<T>& image, const Header& header,
                          const FitsWriteOptions& options) {
  if (auto st = options.validate(); !st) return st;
  PendingFile out(path);
  if (auto st = out.create(options.overwrite); !st) return st;
  if (auto st = append_image(out.get(), image, header, options.compression,
                             options.float_quantize_level, options.extname, path);
      !st) {
    return st;
  }
  return out.commit();
}

}  // namespace

std::string HduSelector::describe() const {
  if (const int* i = index()) return "HDU " + std::to_string(*i);
  if (const std::string* n = name()) return "HDU '" + *n + "'";
  return "the first HDU with image data";
}

core::Status FitsWriteOptions::validate() const {
  if (!(float_quantize_level > 0.0f) || !std::isfinite(float_quantize_level)) {
    return core::fail(ErrorCode::kInvalidArgument, "FitsWriteOptions.float_quantize_level = " +
                                                       std::to_string(float_quantize_level) +
                                                       " must be a finite number > 0");
  }
  return core::ok();
}

bool HduInfo::has_image_data() const {
  if (type != HduType::kImage || axes.empty()) return false;
  for (long n : axes) {
    if (n <= 0) return false;
  }
  return true;
}

core::Status write_fits(const std::string& path, const ImageU16& image, const Header& header,
                        const FitsWriteOptions& options) {
  return write_single(path, image, header, options);
}

core::Status write_fits(const std::string& path, const ImageF& image, const Header& header,
                        const FitsWriteOptions& options) {
  return write_single(path, image, header, options);
}

core::Status write_lvmcam_fits(const std::string& path, const ImageU16& raw,
                               const Header& raw_header, const Header& proc_header,
                               bool overwrite) {
  PendingFile out(path);
  if (auto st = out.create(overwrite); !st) return st;
  if (auto st = append_empty(out.get(), Header{}, "", path); !st) return st;
  if (auto st =
          append_image(out.get(), raw, raw_header, FitsCompression::kRice1, 16.0f, "RAW", path);
      !st) {
    return st;
  }
  if (auto st = append_empty(out.get(), proc_header, "PROC", path); !st) return st;
  return out.commit();
}

core::Status update_fits_header(const std::string& path, const std::string& extname,
                                const Header& cards) {
  // The same existence and FITS-signature checks as a read, with their clearer messages.
  if (auto probe = open_for_reading(path); !probe) return tl::unexpected(probe.error());
  fitsfile* raw = nullptr;
  int status = 0;
  fits_open_diskfile(&raw, path.c_str(), READWRITE, &status);
  FitsFile file(raw);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "cannot open for writing", status));
  auto hdus = list_open(file.get(), path);
  if (!hdus) return tl::unexpected(hdus.error());
  const auto it =
      std::find_if(hdus->begin(), hdus->end(), [&](const HduInfo& h) { return h.name == extname; });
  if (it == hdus->end()) {
    return core::fail(ErrorCode::kNotFound, "FITS file '" + path + "': no HDU named '" + extname +
                                                "' (HDUs: " + names_of(*hdus) + ")");
  }
  auto moved = move_to(file.get(), it->index, path);
  if (!moved) return tl::unexpected(moved.error());
  if (auto st = write_cards(file.get(), cards, "FITS file '" + path + "'", true); !st) return st;
  fits_close_file(file.release(), &status);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "writing", status));
  return core::ok();
}

std::size_t FitsColumn::rows() const {
  return std::visit([](const auto& v) { return v.size(); }, values);
}

namespace {

// TFORM of a column: D, K, L or nA (n the longest string, at least 1: a zero-width string column
// is not valid FITS).
std::string tform_of(const FitsColumn& column) {
  struct Visitor {
    std::string operator()(const std::vector<double>&) const { return "D"; }
    std::string operator()(const std::vector<std::int64_t>&) const { return "K"; }
    std::string operator()(const std::vector<bool>&) const { return "L"; }
    std::string operator()(const std::vector<std::string>& v) const {
      std::size_t n = 1;
      for (const auto& s : v) n = std::max(n, s.size());
      return std::to_string(n) + "A";
    }
  };
  return std::visit(Visitor{}, column.values);
}

int write_column(fitsfile* file, int colnum, const FitsColumn& column) {
  int status = 0;
  const auto rows = static_cast<LONGLONG>(column.rows());
  if (rows == 0) return 0;
  if (const auto* d = std::get_if<std::vector<double>>(&column.values)) {
    fits_write_col(file, TDOUBLE, colnum, 1, 1, rows, const_cast<double*>(d->data()), &status);
  } else if (const auto* i = std::get_if<std::vector<std::int64_t>>(&column.values)) {
    std::vector<LONGLONG> v(i->begin(), i->end());
    fits_write_col(file, TLONGLONG, colnum, 1, 1, rows, v.data(), &status);
  } else if (const auto* b = std::get_if<std::vector<bool>>(&column.values)) {
    std::vector<char> v;
    for (bool x : *b) v.push_back(x ? 1 : 0);
    fits_write_col(file, TLOGICAL, colnum, 1, 1, rows, v.data(), &status);
  } else if (const auto* s = std::get_if<std::vector<std::string>>(&column.values)) {
    std::vector<char*> v;
    for (const auto& x : *s) v.push_back(const_cast<char*>(x.c_str()));
    fits_write_col(file, TSTRING, colnum, 1, 1, rows, v.data(), &status);
  }
  return status;
}

}  // namespace

core::Status write_fits_table(const std::string& path, const Header& primary_header,
                              const std::string& extname, const Header& table_header,
                              const std::vector<FitsColumn>& columns, bool overwrite) {
  const std::string where = "FITS file '" + path + "'";
  if (columns.empty())
    return core::fail(ErrorCode::kInvalidArgument, where + ": a table needs columns");
  const std::size_t rows = columns.front().rows();
  std::vector<std::string> names, forms, units;
  for (const auto& c : columns) {
    if (c.name.empty() || std::find(names.begin(), names.end(), c.name) != names.end()) {
      return core::fail(ErrorCode::kInvalidArgument,
                        where + ": column name '" + c.name + "' is empty or repeated");
    }
    if (c.rows() != rows) {
      return core::fail(ErrorCode::kInvalidArgument,
                        where + ": column '" + c.name + "' has " + std::to_string(c.rows()) +
                            " rows, column '" + columns.front().name + "' " + std::to_string(rows));
    }
    names.push_back(c.name);
    forms.push_back(tform_of(c));
    units.push_back(c.unit);
  }
  PendingFile out(path);
  if (auto st = out.create(overwrite); !st) return st;
  if (auto st = append_empty(out.get(), primary_header, "", path); !st) return st;
  auto ptrs = [](std::vector<std::string>& v) {
    std::vector<char*> p;
    for (auto& s : v) p.push_back(s.data());
    return p;
  };
  auto ttype = ptrs(names), tform = ptrs(forms), tunit = ptrs(units);
  int status = 0;
  fits_create_tbl(out.get(), BINARY_TBL, static_cast<LONGLONG>(rows),
                  static_cast<int>(columns.size()), ttype.data(), tform.data(), tunit.data(),
                  extname.c_str(), &status);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "creating the table", status));
  if (auto st = write_cards(out.get(), table_header, where); !st) return st;
  for (std::size_t k = 0; k < columns.size(); ++k) {
    status = write_column(out.get(), static_cast<int>(k) + 1, columns[k]);
    if (status != 0) {
      return tl::unexpected(
          cfitsio_error(path, "writing column '" + columns[k].name + "'", status));
    }
  }
  return out.commit();
}

namespace {
// The 2-D image of `hdu` in an open file; `path` names it in errors.
// `size`: the bytes the file has.
core::Result<FitsImage> read_image(FitsFile& file, const std::string& path, const HduSelector& hdu,
                                   LONGLONG size) {
  auto info = select(file.get(), hdu, path);
  if (!info) return tl::unexpected(info.error());
  const std::string label = hdu_label(info->index, info->name);
  if (!info->has_image_data()) {
    return tl::unexpected(error_at(path, ErrorCode::kNotFound, label + " has no image data"));
  }
  for (std::size_t i = 2; i < info->axes.size(); ++i) {
    if (info->axes[i] != 1) {
      return tl::unexpected(error_at(
          path, ErrorCode::kInvalidArgument,
          label + " has " + std::to_string(info->axes.size()) + " axes; only 2-D images are read"));
    }
  }
  if (info->axes.size() < 2) {
    return tl::unexpected(
        error_at(path, ErrorCode::kInvalidArgument, label + " is 1-D; only 2-D images are read"));
  }
  if (auto st = check_complete(file.get(), *info, path, size); !st)
    return tl::unexpected(st.error());
  if (info->compressed)
    if (auto st = check_checksums(file.get(), label, path); !st) return tl::unexpected(st.error());

  auto header = read_cards(file.get(), path);
  if (!header) return tl::unexpected(header.error());

  const int width = static_cast<int>(info->axes[0]);
  const int height = static_cast<int>(info->axes[1]);
  std::vector<float> pixels(static_cast<std::size_t>(width) * height);
  // Undefined integer pixels (BLANK) become NaN; float NaNs stay NaN.
  float null_value = std::numeric_limits<float>::quiet_NaN();
  int any_null = 0;
  int status = 0;
  fits_read_img(file.get(), TFLOAT, 1, static_cast<LONGLONG>(pixels.size()), &null_value,
                pixels.data(), &any_null, &status);
  if (status != 0) return tl::unexpected(cfitsio_error(path, "reading pixels of " + label, status));

  FitsImage out;
  out.pixels = ImageF(width, height, std::move(pixels));
  out.header = std::move(*header);
  out.bitpix = info->bitpix;
  out.hdu_index = info->index;
  out.hdu_name = info->name;
  out.compressed = info->compressed;
  return out;
}
}  // namespace

core::Result<FitsImage> read_fits_image(const std::string& path, const HduSelector& hdu) {
  auto file = open_for_reading(path);
  if (!file) return tl::unexpected(file.error());
  std::error_code ec;
  const auto size = static_cast<LONGLONG>(fs::file_size(path, ec));
  if (ec) return core::fail(ErrorCode::kIo, "FITS file '" + path + "': " + ec.message());
  return read_image(*file, path, hdu, size);
}

core::Result<FitsImage> read_fits_image_from_memory(std::span<const std::uint8_t> bytes,
                                                    const std::string& label,
                                                    const HduSelector& hdu) {
  if (bytes.size() < 2880 ||
      std::string_view(reinterpret_cast<const char*>(bytes.data()), 9) != "SIMPLE  =")
    return tl::unexpected(
        error_at(label, ErrorCode::kParse, "not a FITS file (it does not start with 'SIMPLE  =')"));
  // cfitsio reads in place from a READONLY memory file; it never writes to or frees the buffer.
  void* buffer = const_cast<std::uint8_t*>(bytes.data());
  std::size_t size = bytes.size();
  fitsfile* raw = nullptr;
  int status = 0;
  fits_open_memfile(&raw, label.c_str(), READONLY, &buffer, &size, 0, nullptr, &status);
  FitsFile file(raw);
  if (status != 0) return tl::unexpected(cfitsio_error(label, "cannot open", status));
  return read_image(file, label, hdu, static_cast<LONGLONG>(bytes.size()));
}

core::Result<FitsHeader> read_fits_header(const std::string& path, const HduSelector& hdu) {
  auto file = open_for_reading(path);
  if (!file) return tl::unexpected(file.error());
  auto info = select(file->get(), hdu, path);
  if (!info) return tl::unexpected(info.error());
  auto header = read_cards(file->get(), path);
  if (!header) return tl::unexpected(header.error());
  return FitsHeader{std::move(*header), info->index, info->name};
}

core::Result<std::vector<HduInfo>> list_hdus(const std::string& path) {
  auto file = open_for_reading(path);
  if (!file) return tl::unexpected(file.error());
  return list_open(file->get(), path);
}

core::Result<std::string> format_fits_records(const Header& header) {
  const std::string where = "formatting a FITS header";
  fitsfile* raw = nullptr;
  int status = 0;
  // cfitsio's in-memory driver: the cards are formatted by the same calls that write files.
  fits_create_file(&raw, "mem://", &status);
  FitsFile file(raw);
  if (status != 0) {
    return core::fail(ErrorCode::kInternal, where + ": " + cfitsio_text(status));
  }
  fits_create_img(file.get(), BYTE_IMG, 0, nullptr, &status);
  if (status != 0) return core::fail(ErrorCode::kInternal, where + ": " + cfitsio_text(status));
  remove_boilerplate_comments(file.get());
  if (auto st = write_cards(file.get(), header, where); !st) return tl::unexpected(st.error());

  std::array<char*, 4> exclude = {const_cast<char*>("SIMPLE"), const_cast<char*>("BITPIX"),
                                  const_cast<char*>("NAXIS"), const_cast<char*>("EXTEND")};
  char* text = nullptr;
  int nkeys = 0;
  fits_hdr2str(file.get(), 0, exclude.data(), static_cast<int>(exclude.size()), &text, &nkeys,
               &status);
  if (status != 0) return core::fail(ErrorCode::kInternal, where + ": " + cfitsio_text(status));
  std::string records = text ? text : "";
  fits_free_memory(text, &status);
  return records;
}

core::Result<std::optional<core::Time>> date_obs(const Header& header) {
  auto date = header.get_string("DATE-OBS");
  if (!date) return std::optional<core::Time>{};
  auto sys = header.get_string("TIMESYS");
  const core::TimeScale scale =
      sys && *sys == "TAI" ? core::TimeScale::kTai : core::TimeScale::kUtc;
  auto t = core::Time::from_iso(*date, scale);
  if (!t)
    return core::fail(core::ErrorCode::kParse, "DATE-OBS '" + *date + "': " + t.error().message);
  return std::optional<core::Time>{*t};
}

}  // namespace lvmagp::image
