#include "lvmagp/web_host.hpp"

#include <signal.h>

#include <filesystem>
#include <fstream>

#include "lvmagp/blocked_signals.hpp"
#include "view/guide_log.hpp"
#include "view/svg.hpp"

namespace lvmagp::app {

core::Result<WebHost> start_web_host(const std::string& listen,
                                     std::unique_ptr<actor::Transport> transport,
                                     const std::string& queue_name) {
  web::WebOptions wo;
  wo.listen = listen;
  auto server = web::WebServer::start(wo);
  if (!server) return tl::unexpected(server.error());
  WebHost h{std::move(*server), std::move(transport)};
  if (auto id = web::observe(*h.transport, *h.server, queue_name); !id)
    return tl::unexpected(id.error());
  return h;
}

namespace {

void write_text(const std::filesystem::path& path, const std::string& text, std::ostream& err) {
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (ec || !out) err << "lvmagp: cannot write " << path.string() << "\n";
}

}  // namespace

void write_view_products(const view::ObservatoryView& v, const std::string& dir,
                         const ViewProductOptions& options, std::ostream& err) {
  for (const auto& [name, t] : v.telescopes()) {
    const std::filesystem::path base = std::filesystem::path(dir) / name;
    view::GuideRunOptions ro;
    if (auto it = options.scale_arcsec_per_px.find(name); it != options.scale_arcsec_per_px.end())
      ro.pixel_scale_arcsec_per_px = it->second;
    ro.exposure_s = options.exposure_s;
    const auto sections = view::guide_log_sections(t, ro);
    if (!sections.empty()) {
      view::Phd2LogOptions lo;
      lo.lvmagp_version = options.version;
      lo.log_enabled_unix_s = sections.front().start_unix_s;
      write_text(base / "PHD2_GuideLog.txt", view::phd2_guide_log(sections, lo), err);
    }
    write_text(base / "guide_graph.svg", view::guide_graph_svg(t), err);
    write_text(base / "focus_curve.svg", view::focus_curve_svg(t), err);
  }
}

void wait_for_interrupt() {
  const BlockedSignals signals({SIGINT, SIGTERM});
  while (signals.wait() == 0) {
  }
}

}  // namespace lvmagp::app
