// tests/support/rabbitmq_broker.hpp: a private RabbitMQ node for one test or benchmark run.
//
// Starts tests/support/rabbitmq.sh with a fresh temporary directory and three free loopback
// ports (AMQP, Erlang distribution, epmd), so each run has its own node name, port and data.
// The destructor stops the node and removes the directory; a watchdog started by the script
// also stops it if this process dies without running the destructor. Test-only code: it uses
// std::system and the real clock, which library code must not.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace lvmagp::testing {

class RabbitMqBroker {
 public:
  // `script`: path of tests/support/rabbitmq.sh.
  static bool available(const std::string& script) {
    return std::system((quote(script) + " available").c_str()) == 0;
  }

  // Starts a node; nullptr and `error` set when it does not come up.
  static std::unique_ptr<RabbitMqBroker> start(const std::string& script, std::string* error) {
    std::string tmpl = (std::filesystem::temp_directory_path() / "lvmagp-rmq-XXXXXX").string();
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    if (mkdtemp(buf.data()) == nullptr) {
      *error = "mkdtemp failed";
      return nullptr;
    }
    std::unique_ptr<RabbitMqBroker> b(new RabbitMqBroker(script, buf.data()));
    std::vector<int> ports = free_ports(3);
    if (ports.size() != 3) {
      *error = "no free loopback ports";
      return nullptr;
    }
    b->port_ = ports[0];
    b->dist_port_ = ports[1];
    b->epmd_port_ = ports[2];
    if (!b->start_node()) {
      *error = "rabbitmq.sh start failed (see " + b->dir_ + "/stdout.log)";
      b->keep_dir_ = true;
      return nullptr;
    }
    return b;
  }

  ~RabbitMqBroker() {
    stop();
    std::system((quote(script_) + " stop-epmd " + quote(dir_)).c_str());
    if (!keep_dir_) {
      std::error_code ec;
      std::filesystem::remove_all(dir_, ec);
    }
  }

  // Graceful stop (the data directory stays, so start_node() brings the same node back).
  void stop() {
    if (running_) std::system((quote(script_) + " stop " + quote(dir_)).c_str());
    running_ = false;
  }
  bool start_node() {
    const std::string cmd = quote(script_) + " start " + quote(dir_) + " " + std::to_string(port_) +
                            " " + std::to_string(dist_port_) + " " + std::to_string(epmd_port_) +
                            " " + std::to_string(getpid());
    running_ = std::system(cmd.c_str()) == 0;
    return running_;
  }

  // SIGSTOP / SIGCONT to the node's process group: a broker that hangs without closing sockets.
  void freeze() { signal_group("STOP"); }
  void thaw() { signal_group("CONT"); }

  int port() const { return port_; }
  int dist_port() const { return dist_port_; }
  int epmd_port() const { return epmd_port_; }
  std::string url() const { return "amqp://guest:guest@127.0.0.1:" + std::to_string(port_) + "/"; }
  const std::string& dir() const { return dir_; }

 private:
  RabbitMqBroker(std::string script, std::string dir)
      : script_(std::move(script)), dir_(std::move(dir)) {}

  static std::string quote(const std::string& s) { return "'" + s + "'"; }
  void signal_group(const std::string& sig) {
    // bash's kill takes "--" and a negative pid (a process group); dash's (sh) does not.
    std::system(
        ("bash -c \"kill -" + sig + " -- -$(cat " + quote(dir_ + "/server.pid") + ")\"").c_str());
  }

  // Ports the kernel hands out for 127.0.0.1:0, all held open until every one is chosen.
  static std::vector<int> free_ports(int n) {
    std::vector<int> fds, ports;
    for (int i = 0; i < n; ++i) {
      int fd = socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      a.sin_port = 0;
      socklen_t len = sizeof(a);
      if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
          getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
        if (fd >= 0) ::close(fd);
        break;
      }
      fds.push_back(fd);
      ports.push_back(ntohs(a.sin_port));
    }
    for (int fd : fds) ::close(fd);
    return ports;
  }

  std::string script_;
  std::string dir_;
  int port_ = 0, dist_port_ = 0, epmd_port_ = 0;
  bool running_ = false;
  bool keep_dir_ = false;
};

}  // namespace lvmagp::testing
