// The instrument as built stays hidden from the guider (sim/world.hpp, sim/world_config.hpp): no
// source of the guider's layers (src/agp, src/control, src/devices, src/instruments) includes a
// simulator header or names the world's types, functions or YAML keys. The scanner is checked
// on a planted bad include too, so an empty scan cannot pass by accident.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

namespace lvmagp::sim {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kGuiderLayers = {"agp", "control", "devices", "instruments"};

// What a guider source must not hold: a simulator include, the world's names, its YAML keys
// ("focal_plane." as in so.focal_plane.x or sim.focal_plane.x, not optics/focal_plane.hpp).
constexpr const char* kForbidden =
    R"re(#\s*include\s*["<]sim(_devices)?/|\bworld_preset\b|\bFocalPlaneErrorOptions\b|)re"
    R"re(\bBuiltFocalPlane\b|\bworld_from_(yaml|file|config)\b|focal_plane\.(?!hpp\b|cpp\b)|)re"
    R"re("sim")re";

struct Scan {
  std::size_t files = 0;
  std::vector<std::string> hits;  // "path:line: text"
};

// Every .hpp/.cpp under root/src/<layer> for each layer, line by line.
Scan scan(const fs::path& root, const std::vector<std::string>& layers) {
  const std::regex forbidden(kForbidden);
  Scan s;
  for (const std::string& layer : layers) {
    const fs::path dir = root / "src" / layer;
    if (!fs::is_directory(dir)) continue;
    for (const fs::directory_entry& f : fs::recursive_directory_iterator(dir)) {
      const std::string ext = f.path().extension().string();
      if (!f.is_regular_file() || (ext != ".cpp" && ext != ".hpp")) continue;
      ++s.files;
      std::ifstream in(f.path());
      std::string line;
      for (int n = 1; std::getline(in, line); ++n)
        if (std::regex_search(line, forbidden))
          s.hits.push_back(fs::relative(f.path(), root).string() + ":" + std::to_string(n) + ": " +
                           line);
    }
  }
  return s;
}

std::string joined(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& l : lines) out += "  " + l + "\n";
  return out;
}

TEST(WorldHidden, NoGuiderSourceNamesTheWorldOrIncludesTheSimulator) {
  for (const std::string& layer : kGuiderLayers)
    EXPECT_TRUE(fs::is_directory(fs::path(LVMAGP_SOURCE_DIR) / "src" / layer)) << layer;
  const Scan s = scan(LVMAGP_SOURCE_DIR, kGuiderLayers);
  EXPECT_GT(s.files, 50u) << "the guider's sources under " << LVMAGP_SOURCE_DIR << " look empty";
  EXPECT_TRUE(s.hits.empty()) << "the guider reads the simulated world:\n" << joined(s.hits);
}

TEST(WorldHidden, TheScannerFindsEachForbiddenLine) {
  const fs::path root = fs::path(LVMAGP_BINARY_DIR) / "world_hidden_test_tree";
  fs::remove_all(root);
  fs::create_directories(root / "src" / "agp");
  const std::vector<std::string> bad = {"#include \"sim/world.hpp\"",
                                        "#include <sim_devices/sim_drivers.hpp>",
                                        "auto w = world_preset(\"lco\");",
                                        "FocalPlaneErrorOptions o;",
                                        "const BuiltFocalPlane& b = t.built;",
                                        "auto o = world_from_file(path);",
                                        "double d = so.focal_plane.distortion_corner_px;",
                                        "auto s = root.get(\"sim\");"};
  const std::vector<std::string> fine = {"#include \"optics/focal_plane.hpp\"",
                                         "// see optics/focal_plane.cpp", "simulate(x);",
                                         "#include \"core/config.hpp\""};
  {
    std::ofstream out(root / "src" / "agp" / "planted.cpp");
    for (const auto& l : fine) out << l << "\n";
    for (const auto& l : bad) out << l << "\n";
  }
  const Scan s = scan(root, {"agp"});
  EXPECT_EQ(s.files, 1u);
  ASSERT_EQ(s.hits.size(), bad.size()) << joined(s.hits);
  for (std::size_t i = 0; i < bad.size(); ++i)
    EXPECT_NE(s.hits[i].find(bad[i]), std::string::npos) << s.hits[i];
  fs::remove_all(root);
}

}  // namespace
}  // namespace lvmagp::sim
