#include <malloc.h>

#include <csignal>
#include <iostream>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "lvmagp/commands.hpp"

int main(int argc, char** argv) {
  // Frames are 7 MB buffers made and dropped every exposure: above glibc's mmap threshold each one
  // is a fresh mapping, zero-filled page by page (a tenth of the demo's time). Keep them in the
  // heap.
  mallopt(M_MMAP_THRESHOLD, 256 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 512 * 1024 * 1024);
  // A peer that closed its socket (a browser, an INDI server, a camera) is a failed write, not
  // the end of an actor.
  std::signal(SIGPIPE, SIG_IGN);
  // Logs go to stderr: stdout carries the commands' output (--json tables, replies).
  spdlog::set_default_logger(spdlog::stderr_color_mt("lvmagp"));
  return lvmagp::app::run(argc, argv, std::cout, std::cerr);
}
