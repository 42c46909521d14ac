// The operator's page in a real browser: `lvmagp demo --web` on one telescope, Debian's chromium
// (headless, tests/support/cdp_pipe.hpp) loading its page. The page's own counters (docs/web.md,
// test hooks) say that the guide graph received points and kept updating, that a frame image
// loaded and that the plots were drawn; the page throws nothing; a screenshot is kept under the
// build directory (artifacts/web-page.png). Skipped without chromium.
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <string>
#include <thread>

#include "../support/cdp_pipe.hpp"
#include "../support/child_helpers.hpp"

namespace lvmagp::web::testing {
namespace {

using lvmagp::testing::CdpBrowser;
using lvmagp::testing::slurp;

int number(const CdpBrowser::Json& dataset, const char* key) {
  if (!dataset.is_object() || !dataset.contains(key) || !dataset[key].is_string()) return 0;
  return std::stoi(dataset[key].get<std::string>());
}

TEST(WebPage, ChromiumShowsTheDemosGuideGraphAndFramesAsTheyArrive) {
  if (!CdpBrowser::installed()) GTEST_SKIP() << lvmagp::testing::kChromium << " is not installed";
  const auto dir =
      std::filesystem::temp_directory_path() / ("lvmagp-web-browser-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string log = (dir / "demo.log").string();
  std::unique_ptr<app::ChildProcess> demo;
  std::string url;
  ASSERT_TRUE(lvmagp::testing::spawn_until_ready(
      demo,
      {LVMAGP_CLI, "demo", "--web", "127.0.0.1:0", "--telescopes", "sci", "--guide-minutes", "2",
       "--speed", "10", "--out", (dir / "out").string()},
      log,
      [&] {
        std::smatch m;
        const std::string text = slurp(log);
        if (!std::regex_search(text, m, std::regex(R"(the page is (http://[0-9.:]+/))")))
          return false;
        url = m[1];
        return true;
      },
      std::chrono::milliseconds(200)));

  CdpBrowser browser;
  ASSERT_TRUE(browser.start((dir / "profile").string())) << browser.last_error();
  ASSERT_TRUE(browser.navigate(url)) << browser.last_error();
  // Guide points and a loaded frame, then more guide points: the graph follows the run.
  int first_points = 0;
  int points = 0;
  int frames = 0;
  CdpBrowser::Json dataset;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(240);
  while (std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    auto d = browser.eval("Object.assign({}, document.body.dataset)");
    ASSERT_TRUE(d) << browser.last_error();
    dataset = *d;
    points = number(dataset, "guidePoints");
    frames = number(dataset, "framesLoaded");
    if (first_points == 0 && points > 0 && frames > 0) first_points = points;
    if (first_points > 0 && points > first_points) break;
  }
  EXPECT_GT(first_points, 0) << "no guide point with a loaded frame: " << dataset.dump() << "\n"
                             << slurp(log);
  EXPECT_GT(points, first_points) << "the guide graph did not update: " << dataset.dump();
  EXPECT_EQ(number(dataset, "connected"), 1) << dataset.dump();
  EXPECT_GE(number(dataset, "snapshots"), 1);
  EXPECT_GT(number(dataset, "plotsDrawn"), 0);
  auto images = browser.eval(
      "Array.from(document.querySelectorAll('#tel-sci .frame img')).filter(i => i.complete && "
      "i.naturalWidth > 0).length");
  ASSERT_TRUE(images) << browser.last_error();
  EXPECT_GE(images->get<int>(), 1);
  auto canvas = browser.eval("document.querySelectorAll('#tel-sci .guide-plot canvas').length");
  ASSERT_TRUE(canvas) << browser.last_error();
  EXPECT_GE(canvas->get<int>(), 1);
  EXPECT_TRUE(browser.exceptions().empty()) << browser.exceptions().front();
  // For docs/performance.md (a figure, not a limit): update to frame on screen, median and max.
  std::cout << "frame latency median " << dataset.value("frameLatencyMedianMs", "-") << " ms, max "
            << dataset.value("frameLatencyMaxMs", "-") << " ms over " << frames << " frames\n";
  const auto artifacts = std::filesystem::path(LVMAGP_BINARY_DIR) / "artifacts";
  std::filesystem::create_directories(artifacts);
  EXPECT_TRUE(browser.screenshot((artifacts / "web-page.png").string())) << browser.last_error();
  lvmagp::testing::kill_now(demo);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lvmagp::web::testing
