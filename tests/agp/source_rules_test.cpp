// agp's sources keep functions to a screen: a sequence that grows is split into a state value and
// pure steps (agp/guide.hpp), not lengthened. Reads the sources as text (clang-format's layout:
// a namespace-scope definition starts at column 0 and its body closes with "}" at column 0).
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace {

namespace fs = std::filesystem;

struct Definition {
  std::string file;
  int line = 0;
  int length = 0;
  std::string signature;
};

bool starts_with(const std::string& s, const char* p) {
  return s.rfind(p, 0) == 0;
}

// Namespace-scope function definitions of one file with their length in lines (signature to
// closing brace).
std::vector<Definition> definitions(const fs::path& path) {
  std::ifstream in(path);
  std::vector<Definition> out;
  std::string line;
  int n = 0, start = 0;
  bool in_body = false;
  std::string signature;
  while (std::getline(in, line)) {
    ++n;
    if (in_body) {
      if (line == "}") {
        out.push_back({path.filename().string(), start, n - start + 1, signature});
        in_body = false;
        start = 0;
      }
      continue;
    }
    const bool column0 = !line.empty() && line[0] != ' ' && line[0] != '#' && line[0] != '/' &&
                         line[0] != '}' && !starts_with(line, "namespace") &&
                         !starts_with(line, "struct") && !starts_with(line, "class") &&
                         !starts_with(line, "enum") && !starts_with(line, "using") &&
                         !starts_with(line, "template");
    if (start == 0 && column0 && line.find('(') != std::string::npos) {
      start = n;
      signature = line;
    }
    if (start != 0 && !line.empty() && line.back() == '{') in_body = true;
    if (start != 0 && !in_body && !line.empty() && line.back() == ';') start = 0;  // a declaration
  }
  return out;
}

TEST(SourceRules, NoFunctionInAgpIsLongerThanEightyLines) {
  const fs::path dir = fs::path(LVMAGP_SOURCE_DIR) / "src" / "agp";
  ASSERT_TRUE(fs::is_directory(dir)) << dir;
  int files = 0, functions = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".cpp") continue;
    ++files;
    for (const auto& d : definitions(e.path())) {
      ++functions;
      EXPECT_LE(d.length, 80) << d.file << ":" << d.line << " " << d.signature;
    }
  }
  EXPECT_GE(files, 6);
  EXPECT_GE(functions, 50);  // the reader found the definitions
}

TEST(SourceRules, TheReaderMeasuresADefinitionFromSignatureToBrace) {
  const fs::path p = fs::temp_directory_path() / "lvmagp_source_rules_probe.cpp";
  {
    std::ofstream out(p);
    out << "namespace x {\nstruct S {\n  int f() {\n    return 1;\n  }\n};\n"
           "int declared(int a);\n"
           "int g(int a,\n      int b) {\n  return a + b;\n}\n}  // namespace x\n";
  }
  const auto d = definitions(p);
  fs::remove(p);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].line, 8);
  EXPECT_EQ(d[0].length, 4);
}

}  // namespace
