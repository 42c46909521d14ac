// `lvmagp actor agcam --driver aravis` refuses bad camera lists before it touches a broker or a
// camera (exit 2, naming the problem), and --camera without the aravis driver. The actor itself
// runs against Aravis' fake camera in tests/devices_aravis/agcam_broker_test.cpp.
#include <gtest/gtest.h>

#include "cli_test_util.hpp"

namespace lvmagp::app {
namespace {

void expect_refused(const std::vector<std::string>& args, const std::string& why) {
  const CliRun r = run_cli(args);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(why), std::string::npos) << r.err;
}

TEST(AgcamAravisCli, RefusesBadCameraLists) {
  const std::vector<std::string> base = {"actor", "agcam",    "--telescope",
                                         "sci",   "--driver", "aravis"};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = base;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  expect_refused(base, "needs --camera NAME=ID");
  expect_refused(with({"--camera", "east"}), "must be NAME=ID");
  expect_refused(with({"--camera", "=10.8.38.101"}), "AravisCameraOptions.name is empty");
  expect_refused(with({"--camera", "east=1.2.3.4", "--camera", "east=1.2.3.5"}),
                 "camera 'east' is given twice");
  expect_refused({"actor", "agcam", "--telescope", "sci", "--camera", "east=1.2.3.4"},
                 "--camera needs --driver aravis");
  const CliRun r = run_cli({"actor", "agcam", "--telescope", "sci", "--driver", "indi"});
  EXPECT_NE(r.code, 0);
}

}  // namespace
}  // namespace lvmagp::app
