// Tests web/assets.hpp: the page and the vendored uPlot are compiled in, byte for byte.
#include "web/assets.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <set>
#include <string>

namespace lvmagp::web {
namespace {

std::string read_source_file(const std::string& relative) {
  std::ifstream in(std::string(LVMAGP_SOURCE_DIR) + "/" + relative, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(Assets, RootIsTheHtmlPageLoadingTheApp) {
  const Asset* page = find_asset("/");
  ASSERT_NE(page, nullptr);
  EXPECT_EQ(page->content_type, "text/html; charset=utf-8");
  EXPECT_NE(page->body.find("<!DOCTYPE html>"), std::string_view::npos);
  EXPECT_NE(page->body.find("src=\"/assets/app.js\""), std::string_view::npos);
  EXPECT_EQ(page->body, read_source_file("src/web/assets/index.html"));
}

TEST(Assets, VendoredUplotIsServedByteForByte) {
  const std::string relative = "src/web/assets/vendor/uplot/uPlot.iife.min.js";
  const std::string want = read_source_file(relative);
  ASSERT_FALSE(want.empty()) << "could not read " << relative;
  const Asset* js = find_asset("/assets/vendor/uplot/uPlot.iife.min.js");
  ASSERT_NE(js, nullptr);
  EXPECT_EQ(js->content_type, "text/javascript; charset=utf-8");
  EXPECT_EQ(js->body.size(), want.size());
  EXPECT_TRUE(js->body == want);  // not EXPECT_EQ: a mismatch would print 50 kB twice

  const Asset* css = find_asset("/assets/vendor/uplot/uPlot.min.css");
  ASSERT_NE(css, nullptr);
  EXPECT_EQ(css->content_type, "text/css; charset=utf-8");
}

TEST(Assets, UnknownPathsAreNull) {
  EXPECT_EQ(find_asset("/nope"), nullptr);
  EXPECT_EQ(find_asset(""), nullptr);
  EXPECT_EQ(find_asset("/assets/"), nullptr);
  EXPECT_EQ(find_asset("/index.html"), nullptr);  // the page is "/" only
  EXPECT_EQ(find_asset("/assets/index.html"), nullptr);
}

TEST(Assets, PathsAreUniqueAndUnderAssets) {
  std::set<std::string_view> seen;
  for (const Asset& a : all_assets()) {
    EXPECT_TRUE(seen.insert(a.path).second) << a.path;
    EXPECT_TRUE(a.path == "/" || a.path.starts_with("/assets/")) << a.path;
    EXPECT_FALSE(a.content_type.empty()) << a.path;
    EXPECT_EQ(find_asset(a.path), &a) << a.path;
  }
  EXPECT_TRUE(seen.contains("/assets/app.js"));
  EXPECT_TRUE(seen.contains("/assets/style.css"));
}

}  // namespace
}  // namespace lvmagp::web
