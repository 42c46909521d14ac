// image/image.hpp: pixel arrays and FITS-style headers, the data types every stage shares.
//
// Image<T> owns a row-major width x height array (x fastest). Inside a function pixels are
// addressed 0-based, at(ix, iy); in every public API, file and CLI star positions use the FITS
// convention, (1, 1) at the centre of the first pixel (to_fits/from_fits convert). Header is an
// ordered list of FITS cards (key, value, comment) with typed getters that return a Result
// naming the key. Both are plain values: copy, move and share const across threads freely.
#pragma once

#include <cassert>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "core/result.hpp"

namespace lvmagp::image {

template <class T>
class Image {
 public:
  Image() = default;
  Image(int width, int height, T fill = T{})
      : width_(width), height_(height), pixels_(static_cast<std::size_t>(width) * height, fill) {
    assert(width >= 0 && height >= 0);
  }
  Image(int width, int height, std::vector<T> pixels)
      : width_(width), height_(height), pixels_(std::move(pixels)) {
    assert(pixels_.size() == static_cast<std::size_t>(width) * height);
  }

  int width() const { return width_; }
  int height() const { return height_; }
  std::size_t size() const { return pixels_.size(); }
  bool empty() const { return pixels_.empty(); }

  // 0-based pixel access, x along a row.
  T& at(int ix, int iy) { return pixels_[index(ix, iy)]; }
  const T& at(int ix, int iy) const { return pixels_[index(ix, iy)]; }
  bool contains(int ix, int iy) const { return ix >= 0 && iy >= 0 && ix < width_ && iy < height_; }

  std::span<T> row(int iy) {
    return {pixels_.data() + index(0, iy), static_cast<std::size_t>(width_)};
  }
  std::span<const T> row(int iy) const {
    return {pixels_.data() + index(0, iy), static_cast<std::size_t>(width_)};
  }
  std::span<T> pixels() { return pixels_; }
  std::span<const T> pixels() const { return pixels_; }
  T* data() { return pixels_.data(); }
  const T* data() const { return pixels_.data(); }

 private:
  std::size_t index(int ix, int iy) const {
    assert(contains(ix, iy));
    return static_cast<std::size_t>(iy) * width_ + ix;
  }
  int width_ = 0;
  int height_ = 0;
  std::vector<T> pixels_;
};

using ImageU16 = Image<std::uint16_t>;
using ImageF = Image<float>;
using ImageD = Image<double>;

// FITS pixel coordinate (first pixel centre = 1) from a 0-based array coordinate, and back.
constexpr double to_fits(double zero_based) {
  return zero_based + 1.0;
}
constexpr double from_fits(double fits) {
  return fits - 1.0;
}

// One FITS header card. A card with an empty key and a string value is a COMMENT/HISTORY line.
struct HeaderCard {
  using Value = std::variant<std::string, double, std::int64_t, bool>;
  std::string key;
  Value value;
  std::string comment;
};

// An ordered set of FITS cards with unique keys (COMMENT and HISTORY may repeat).
class Header {
 public:
  // Sets key to value, replacing an existing card in place or appending a new one.
  void set(const std::string& key, HeaderCard::Value value, std::string comment = {});
  void set(const std::string& key, const char* value, std::string comment = {}) {
    set(key, HeaderCard::Value(std::string(value)), std::move(comment));
  }
  void set(const std::string& key, int value, std::string comment = {}) {
    set(key, HeaderCard::Value(static_cast<std::int64_t>(value)), std::move(comment));
  }
  // Exact overloads so that a double or a bool is not converted to int by the overload above
  // (a standard conversion beats the user-defined one to Value): set("PIXSCALE", 1.009) stores
  // a real number, set("SOLVED", true) a logical, any other integer type an integer.
  void set(const std::string& key, bool value, std::string comment = {}) {
    set(key, HeaderCard::Value(value), std::move(comment));
  }
  void set(const std::string& key, std::string value, std::string comment = {}) {
    set(key, HeaderCard::Value(std::move(value)), std::move(comment));
  }
  template <std::floating_point T>
  void set(const std::string& key, T value, std::string comment = {}) {
    set(key, HeaderCard::Value(static_cast<double>(value)), std::move(comment));
  }
  template <std::integral T>  // bool and int take the exact overloads above
  void set(const std::string& key, T value, std::string comment = {}) {
    set(key, HeaderCard::Value(static_cast<std::int64_t>(value)), std::move(comment));
  }
  void add_comment(std::string text);
  void add_history(std::string text);
  bool erase(const std::string& key);
  // Copies every card of other into this header (set semantics: later values win).
  void merge(const Header& other);

  bool contains(const std::string& key) const { return find(key) != nullptr; }
  const HeaderCard* find(const std::string& key) const;
  const std::vector<HeaderCard>& cards() const { return cards_; }

  // Typed getters; an error names the key and what was found instead. Integer cards convert to
  // double; get_int refuses a non-integral double.
  core::Result<double> get_double(const std::string& key) const;
  core::Result<std::int64_t> get_int(const std::string& key) const;
  core::Result<std::string> get_string(const std::string& key) const;
  core::Result<bool> get_bool(const std::string& key) const;
  double get_double_or(const std::string& key, double fallback) const;

 private:
  std::vector<HeaderCard> cards_;
};

}  // namespace lvmagp::image
