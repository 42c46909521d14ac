// apps/lvmagp/web_host.hpp: the operator's page for a subcommand (`lvmagp web`, `--web` on demo
// and run): a web::WebServer observing every reply on a transport of its own, the products of
// what it saw (PHD2 guide logs and SVG plots, view/guide_log.hpp and view/svg.hpp) and the wait
// for Ctrl-C after a run.
#pragma once

#include <map>
#include <memory>
#include <ostream>
#include <string>

#include "actor/transport.hpp"
#include "core/result.hpp"
#include "view/observatory_view.hpp"
#include "web/server.hpp"

namespace lvmagp::app {

// The transport is declared last so that it goes first: its delivery thread calls the server.
struct WebHost {
  std::unique_ptr<web::WebServer> server;
  std::unique_ptr<actor::Transport> transport;  // the server's own connection (read-only)
};

// Starts the server on `listen` and binds its replies queue on `transport` (owned from then on).
core::Result<WebHost> start_web_host(const std::string& listen,
                                     std::unique_ptr<actor::Transport> transport,
                                     const std::string& queue_name);

struct ViewProductOptions {
  std::map<std::string, double> scale_arcsec_per_px;  // per telescope: the guider's plate scale
  double exposure_s = 5.0;                            // the guide exposure
  std::string version = "dev";                        // in the PHD2 log's first line
};

// Per telescope under `dir`/<tel>/: PHD2_GuideLog.txt (when it guided), guide_graph.svg and
// focus_curve.svg. A file that cannot be written is named on `err`; the others are still written.
void write_view_products(const view::ObservatoryView& v, const std::string& dir,
                         const ViewProductOptions& options, std::ostream& err);

// Blocks the calling thread until SIGINT or SIGTERM.
void wait_for_interrupt();

}  // namespace lvmagp::app
