#include "astrometry/star_tree.hpp"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <system_error>

#include <fmt/format.h>

extern "C" {
#include <astrometry/starkd.h>
}

namespace lvmagp::astrometry::detail {
namespace {

using core::ErrorCode;
constexpr double kDegToRad = std::numbers::pi / 180.0;

// Owns a malloc'ed array returned by libastrometry.
template <class T>
struct CFree {
  T* ptr = nullptr;
  ~CFree() { std::free(ptr); }
};

bool iequal(const char* a, const std::string& b) {
  std::size_t i = 0;
  for (; a[i] != '\0' && i < b.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) !=
        std::tolower(static_cast<unsigned char>(b[i])))
      return false;
  }
  return a[i] == '\0' && i == b.size();
}

std::vector<std::string> tagalong_columns(startree_t* tree) {
  std::vector<std::string> names;
  if (!startree_has_tagalong(tree)) return names;
  const int n = startree_get_tagalong_N_columns(tree);
  for (int i = 0; i < n; ++i) {
    const char* column = startree_get_tagalong_column_name(tree, i);
    if (column != nullptr) names.emplace_back(column);
  }
  return names;
}

}  // namespace

struct StarTreeFile::Handles {
  anqfits_t* fits = nullptr;
  startree_t* tree = nullptr;
  // startree_open(path) leaks its anqfits_t (~100 kB per open, LeakSanitizer, libastrometry
  // 0.93): so the file is opened here and closed after the tree.
  ~Handles() {
    if (tree != nullptr) startree_close(tree);
    if (fits != nullptr) anqfits_close(fits);
  }
};

StarTreeFile::StarTreeFile(std::string path, std::string mag_column,
                           std::unique_ptr<Handles> handles)
    : path_(std::move(path)), mag_column_(std::move(mag_column)), handles_(std::move(handles)) {}
StarTreeFile::~StarTreeFile() = default;

core::Result<std::unique_ptr<StarTreeFile>> StarTreeFile::open(
    const std::string& path, std::span<const std::string> mag_columns, const std::string& what,
    const std::string& not_found_hint) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return core::fail(ErrorCode::kNotFound,
                      fmt::format("{} {} not found{}", what, path, not_found_hint));
  }
  auto h = std::make_unique<Handles>();
  h->fits = anqfits_open(path.c_str());
  if (h->fits != nullptr) h->tree = startree_open_fits(h->fits);
  if (h->tree == nullptr || h->tree->tree == nullptr || startree_N(h->tree) <= 0 ||
      startree_D(h->tree) != 3) {
    return core::fail(ErrorCode::kIo,
                      fmt::format("{} {} is not a readable astrometry.net star kd-tree (corrupt "
                                  "or truncated file?)",
                                  what, path));
  }
  const auto present = tagalong_columns(h->tree);
  for (const auto& want : mag_columns) {
    for (const auto& name : present) {
      if (iequal(name.c_str(), want)) {
        return std::unique_ptr<StarTreeFile>(new StarTreeFile(path, name, std::move(h)));
      }
    }
  }
  std::string tried, have;
  for (const auto& n : mag_columns) tried += (tried.empty() ? "" : ", ") + n;
  for (const auto& n : present) have += (have.empty() ? "" : ", ") + n;
  return core::fail(ErrorCode::kParse,
                    fmt::format("{} {} has no magnitude tag-along column (tried {}; it has: {})",
                                what, path, tried, have.empty() ? "none" : have));
}

std::size_t StarTreeFile::size() const {
  return static_cast<std::size_t>(startree_N(handles_->tree));
}

core::Result<std::vector<TreeStar>> StarTreeFile::cone(const ConeQuery& query) const {
  const double ra = query.ra_deg * kDegToRad;
  const double dec = query.dec_deg * kDegToRad;
  const double centre[3] = {std::cos(dec) * std::cos(ra), std::cos(dec) * std::sin(ra),
                            std::sin(dec)};
  // Squared chord length of the radius: exact at all radii, unlike 1 - cos(r) near 0.
  const double half_chord = std::sin(0.5 * query.radius_deg * kDegToRad);
  const double chord2 = 4.0 * half_chord * half_chord;

  CFree<double> xyz;
  CFree<int> indices;
  CFree<double> mags;
  int n = 0;
  startree_search_for(handles_->tree, centre, chord2, &xyz.ptr, nullptr, &indices.ptr, &n);
  if (n > 0) {
    mags.ptr = startree_get_data_column(handles_->tree, mag_column_.c_str(), indices.ptr, n);
    if (mags.ptr == nullptr) {
      return core::fail(ErrorCode::kIo,
                        fmt::format("index {}: reading {} failed", path_, mag_column_));
    }
  }
  std::vector<TreeStar> stars;
  stars.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    if (!(mags.ptr[i] <= query.mag_limit)) continue;
    const double* v = xyz.ptr + 3 * i;
    double ra_deg = std::atan2(v[1], v[0]) / kDegToRad;
    if (ra_deg < 0.0) ra_deg += 360.0;
    if (ra_deg >= 360.0) ra_deg -= 360.0;
    stars.push_back({indices.ptr[i], ra_deg, std::atan2(v[2], std::hypot(v[0], v[1])) / kDegToRad,
                     mags.ptr[i]});
  }
  return stars;
}

}  // namespace lvmagp::astrometry::detail
