// tests/support/broker_suite.hpp: a GoogleTest fixture sharing one private RabbitMQ node
// (tests/support/rabbitmq_broker.hpp) among the tests of a suite, and a runner for the
// python3-pika peers. Tests skip when rabbitmq-server is not installed and fail when the node
// does not start. Test-only code (popen, the real clock).
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "rabbitmq_broker.hpp"

namespace lvmagp::testing {

class BrokerSuite : public ::testing::Test {
 protected:
  static std::string script() {
    return std::string(LVMAGP_SOURCE_DIR) + "/tests/support/rabbitmq.sh";
  }

  static void SetUpTestSuite() {
    if (!RabbitMqBroker::available(script())) return;
    std::string err;
    broker_ = RabbitMqBroker::start(script(), &err).release();
    start_error_ = err;
  }
  static void TearDownTestSuite() {
    delete broker_;
    broker_ = nullptr;
  }
  void SetUp() override {
    if (!RabbitMqBroker::available(script())) {
      GTEST_SKIP() << "rabbitmq-server is not installed (/usr/lib/rabbitmq/bin/rabbitmq-server)";
    }
    ASSERT_NE(broker_, nullptr) << "private RabbitMQ did not start: " << start_error_;
  }

  // Runs `/usr/bin/python3 SCRIPT BROKER_URL ARGS` and returns its stdout lines (its stderr goes
  // to the test's); `after_ready` runs when the script prints READY. `status`: pclose's status.
  static std::vector<std::string> run_python(const std::string& python_script,
                                             const std::string& args, int* status = nullptr,
                                             const std::function<void()>& after_ready = {}) {
    const std::string cmd =
        "/usr/bin/python3 '" + python_script + "' '" + broker_->url() + "' " + args;
    FILE* f = popen(cmd.c_str(), "r");
    std::vector<std::string> lines;
    if (f == nullptr) return lines;
    char buf[65536];
    while (std::fgets(buf, sizeof(buf), f) != nullptr) {
      std::string line(buf);
      if (!line.empty() && line.back() == '\n') line.pop_back();
      lines.push_back(line);
      if (line == "READY" && after_ready) after_ready();
    }
    const int st = pclose(f);
    if (status != nullptr) *status = st;
    return lines;
  }

  static inline RabbitMqBroker* broker_ = nullptr;
  static inline std::string start_error_;
};

}  // namespace lvmagp::testing
