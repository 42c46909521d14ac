// tests/apps/cli_test_util.hpp: runs the lvmagp CLI in-process for the apps tests.
//
// run_cli({"solve", file, "--json"}) calls lvmagp::app::run with argv[0] = "lvmagp" and returns
// the exit status and what the command printed on stdout and stderr. Test-only; no state.
#pragma once

#include <sstream>
#include <string>
#include <vector>

#include "lvmagp/commands.hpp"

namespace lvmagp::app {

struct CliRun {
  int code = -1;  // exit status returned by run()
  std::string out, err;
};

inline CliRun run_cli(std::vector<std::string> args) {
  args.insert(args.begin(), "lvmagp");
  std::vector<const char*> argv;
  argv.reserve(args.size());
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  CliRun r;
  r.code = run(static_cast<int>(argv.size()), argv.data(), out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

}  // namespace lvmagp::app
