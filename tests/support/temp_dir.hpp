// tests/support/temp_dir.hpp: a fresh scratch directory per test, removed at scope exit.
#pragma once

#include <stdlib.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace lvmagp::testing {

// A fresh directory <temp>/<prefix>_XXXXXX (mkdtemp: unique across tests and processes),
// removed with everything in it at scope exit. path() is empty when it could not be made.
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "lvmagp") {
    std::string tmpl = (std::filesystem::temp_directory_path() / (prefix + "_XXXXXX")).string();
    if (::mkdtemp(tmpl.data()) != nullptr) path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    if (!path_.empty()) std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

}  // namespace lvmagp::testing
