// A hardware build carries no simulator: no library but sim and sim_devices links lvmagp_sim or
// lvmagp_sim_devices (their link closures as CMake computed them, tests/CMakeLists.txt), and no
// source of theirs includes a header of either (#include "sim/..." or "sim_devices/...").
#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace lvmagp::devices {
namespace {

namespace fs = std::filesystem;

bool is_simulator(const std::string& lib) {
  return lib == "sim" || lib == "sim_devices";
}

// The libraries that must hold no simulator whatever else is added below src/.
const std::vector<std::string> kHardwareLayers = {"devices", "devices_aravis", "instruments", "agp",
                                                  "control"};

std::string joined(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& l : lines) out += "  " + l + "\n";
  return out;
}

TEST(NoSimulator, OnlySimAndSimDevicesLinkTheSimulator) {
  const fs::path path = fs::path(LVMAGP_BINARY_DIR) / "tests" / "link_closures.txt";
  std::ifstream in(path);
  ASSERT_TRUE(in) << "cannot read " << path;
  std::map<std::string, std::vector<std::string>> links;  // library -> what it links
  std::string line;
  while (std::getline(in, line)) {
    const std::size_t colon = line.find(':');
    ASSERT_NE(colon, std::string::npos) << path << ": " << line;
    std::istringstream targets(line.substr(colon + 1));
    std::vector<std::string>& out = links[line.substr(0, colon)];
    for (std::string t; targets >> t;) out.push_back(t);
  }
  std::vector<std::string> hits;
  for (const auto& [lib, targets] : links) {
    for (const std::string& t : targets)
      if (t == "lvmagp_sim" || t == "lvmagp_sim_devices")
        hits.push_back("lvmagp_" + lib + ": " + t);
  }
  for (const std::string& lib : kHardwareLayers) {
    ASSERT_TRUE(links.count(lib)) << lib << " is missing from " << path;
    // Every layer stands on core: an empty or truncated walk would pass vacuously.
    const std::vector<std::string>& t = links[lib];
    EXPECT_NE(std::find(t.begin(), t.end(), "lvmagp_core"), t.end()) << lib;
  }
  EXPECT_TRUE(hits.empty()) << "libraries linking the simulator:\n" << joined(hits);
}

TEST(NoSimulator, OnlySimAndSimDevicesIncludeItsHeaders) {
  const fs::path src = fs::path(LVMAGP_SOURCE_DIR) / "src";
  const std::regex include(R"re(^\s*#\s*include\s*["<]([^/">]+)/)re");
  std::vector<std::string> hits, libs;
  std::size_t files = 0;
  for (const fs::directory_entry& dir : fs::directory_iterator(src)) {
    const std::string lib = dir.path().filename().string();
    if (!dir.is_directory() || is_simulator(lib)) continue;
    libs.push_back(lib);
    for (const fs::directory_entry& f : fs::recursive_directory_iterator(dir.path())) {
      const std::string ext = f.path().extension().string();
      if (!f.is_regular_file() || (ext != ".cpp" && ext != ".hpp")) continue;
      ++files;
      std::ifstream in(f.path());
      std::string line;
      for (int n = 1; std::getline(in, line); ++n) {
        std::smatch m;
        if (line.find("include") != std::string::npos && std::regex_search(line, m, include) &&
            is_simulator(m[1].str()))
          hits.push_back(fs::relative(f.path(), LVMAGP_SOURCE_DIR).string() + ":" +
                         std::to_string(n) + ": " + line);
      }
    }
  }
  for (const std::string& lib : kHardwareLayers)
    EXPECT_NE(std::find(libs.begin(), libs.end(), lib), libs.end()) << "no src/" << lib;
  EXPECT_GT(files, 50u) << "the source tree under " << src << " looks empty";
  EXPECT_TRUE(hits.empty()) << "simulator headers included outside src/sim and src/sim_devices:\n"
                            << joined(hits);
}

}  // namespace
}  // namespace lvmagp::devices
