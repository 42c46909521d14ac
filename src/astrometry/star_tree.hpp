// astrometry/star_tree.hpp: one astrometry.net index file's star kd-tree (libastrometry
// startree), private to the index catalogs (catalog_tycho2.hpp, catalog_index.hpp).
//
// Not thread-safe: libastrometry's kd-tree search and tag-along reads share file buffers and a
// global error stack, so the owning catalog serialises every call with its mutex.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "astrometry/catalog.hpp"

namespace lvmagp::astrometry::detail {

struct TreeStar {
  int row = 0;  // the star's row in the kd-tree: stable for a given file
  double ra_deg = 0.0, dec_deg = 0.0;
  double mag = 0.0;
};

class StarTreeFile {
 public:
  // Opens the kd-tree of an index file and finds its magnitude tag-along column: the first of
  // mag_columns present (case-insensitive). `what` names the file in errors ("Tycho-2 index").
  // Errors: kNotFound (no such file; the message adds not_found_hint), kIo (not a readable star
  // kd-tree), kParse (no magnitude column: names the names tried and the columns present).
  static core::Result<std::unique_ptr<StarTreeFile>> open(const std::string& path,
                                                          std::span<const std::string> mag_columns,
                                                          const std::string& what,
                                                          const std::string& not_found_hint = "");
  ~StarTreeFile();
  StarTreeFile(const StarTreeFile&) = delete;
  StarTreeFile& operator=(const StarTreeFile&) = delete;

  // Stars inside the cone with mag <= query.mag_limit (query valid), in kd-tree order.
  core::Result<std::vector<TreeStar>> cone(const ConeQuery& query) const;
  std::size_t size() const;
  const std::string& path() const { return path_; }
  const std::string& mag_column() const { return mag_column_; }

 private:
  struct Handles;
  StarTreeFile(std::string path, std::string mag_column, std::unique_ptr<Handles> handles);
  std::string path_;
  std::string mag_column_;
  std::unique_ptr<Handles> handles_;
};

}  // namespace lvmagp::astrometry::detail
