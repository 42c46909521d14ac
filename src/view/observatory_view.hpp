// view/observatory_view.hpp: what an observer of the actors' replies knows of each telescope:
// sequence state, guide graph, acquisition steps, focus sweep and fit, the latest AG frame of each
// camera with its sources and the IFU, the devices' positions, and an event log. Built only from
// replies (lvmguider's, lvmcam's, lvmpwi's and lvmtan's keywords, as lvmagp's actors send them),
// so it shows a distributed observatory as well as the embedded one, and never commands anything.
//
// ObservatoryView::ingest(reply) folds one reply in; unknown actors and keywords are ignored (the
// view never fails on a reply), a malformed keyword is counted in `ignored_keywords`. Positions
// are those the actors last reported: the view shows what the bus says, nothing else.
// Units: arcsec for guide and acquisition errors and corrections (RA as on the sky, E and N
// positive), degrees for PA, DT for focus, arcsec for FWHM, camera pixels (0-based) for sources,
// seconds of the actors' clock (Unix time) for `t`.
// Bounds: the last `max_guide_points` guide frames, `max_events` events per view.
// Threads: not synchronized; one writer, or a lock around it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "actor/json.hpp"
#include "actor/message.hpp"

namespace lvmagp::view {

// One guide (or acquisition-mode) frame of the guider's measured_pointing, with the correction
// sent after it when there was one.
struct GuidePoint {
  std::int64_t frameno = 0;
  double t = 0.0;  // Unix s of the reply
  bool measured = false;
  std::string mode;                       // "guide" or "acquisition"
  double ra_arcsec = 0.0;                 // radec_offset E (target - measured)
  double dec_arcsec = 0.0;                // radec_offset N
  double pa_deg = 0.0;                    // pa_offset
  std::optional<double> corr_ra_arcsec;   // correction_applied.radec_applied
  std::optional<double> corr_dec_arcsec;  //
  std::optional<double> corr_pa_deg;      // correction_applied.rot_applied
  std::int64_t n_sources = 0;             // the frame keyword of the same frame number
  std::optional<double> fwhm_arcsec;
};

struct AcquisitionStep {
  int iteration = 0;
  double t = 0.0;
  bool solved = false;
  double error_arcsec = 0.0;
  double pa_error_deg = 0.0;
};

struct FocusPoint {
  double focus_dt = 0.0;
  std::optional<double> fwhm_arcsec;
  double fwhm_error_arcsec = 0.0;
  int sweep = 1;
};

// The guider's best_focus with the fitted curve sampled over the sweep (focus_curve keyword).
struct FocusFit {
  double focus_dt = 0.0;
  double focus_error_dt = 0.0;
  double fwhm_arcsec = 0.0;
  double r2 = 0.0;
  std::string method;
  std::vector<std::pair<double, double>> curve;  // (DT, arcsec)
};

struct Source {
  double x = 0.0;
  double y = 0.0;
  double flux = 0.0;
  bool used = false;  // matched to the catalogue and used in the fit
};

// The latest frame of one camera: lvmcam's filename, the guider's sources on it and where the IFU
// (or the fibre in use) falls in its pixels, when it does.
struct CameraFrame {
  std::string camera;
  std::int64_t frameno = 0;
  std::string filename;
  double t = 0.0;
  int width = 0;  // of the frame the sources refer to; 0 when not known
  int height = 0;
  std::vector<Source> sources;
  std::optional<std::pair<double, double>> ifu_xy;
};

struct DeviceState {
  std::map<std::string, double> values;  // e.g. "ra_h", "dec_deg", "alt_deg", "position"
  std::map<std::string, std::string> labels;
  double t = 0.0;
};

struct Event {
  double t = 0.0;
  std::string actor;
  char code = 'i';
  std::string text;
};

struct TelescopeView {
  std::string name;
  std::vector<std::string> status_labels;  // the guider's status_labels
  std::string activity;                    // the command the guider runs: focus, acquire, guide
  std::deque<GuidePoint> guide;
  std::vector<AcquisitionStep> acquisition;
  std::vector<FocusPoint> focus_points;
  std::optional<FocusFit> focus_fit;
  std::map<std::string, CameraFrame> frames;   // by camera name
  std::map<std::string, DeviceState> devices;  // "mount", "kmirror", "focuser", "fibsel"
  std::optional<actor::Json> guide_summary;    // the guide command's final guide_summary
  std::optional<actor::Json> acquisition_result;
  std::uint64_t revision = 0;  // bumped by every change
};

struct ViewOptions {
  std::size_t max_guide_points = 2000;
  std::size_t max_events = 500;
};

class ObservatoryView {
 public:
  explicit ObservatoryView(ViewOptions options = {}) : options_(options) {}

  // Folds one reply in; returns the telescope it changed ("" for none or for the event log only).
  std::string ingest(const actor::Reply& reply);

  const std::map<std::string, TelescopeView>& telescopes() const { return telescopes_; }
  const TelescopeView* telescope(const std::string& name) const;
  const std::deque<Event>& events() const { return events_; }
  std::uint64_t ignored_keywords() const { return ignored_; }
  std::uint64_t revision() const { return revision_; }
  // Events ever logged (events() keeps the last max_events of them).
  std::uint64_t events_total() const { return events_total_; }

 private:
  TelescopeView& tel(const std::string& name);
  void event(const actor::Reply& r, std::string text);
  ViewOptions options_;
  std::map<std::string, TelescopeView> telescopes_;
  std::deque<Event> events_;
  std::uint64_t ignored_ = 0;
  std::uint64_t revision_ = 0;
  std::uint64_t events_total_ = 0;
};

// The JSON the web page and /api/state read (docs/web.md lists its fields); the second form keeps
// only the last `last_guide_points` guide points.
actor::Json to_json(const TelescopeView& t);
actor::Json to_json(const TelescopeView& t, std::size_t last_guide_points);
actor::Json to_json(const Event& e);
actor::Json to_json(const ObservatoryView& v);

// "lvm.sci.guider" -> {"sci", "guider"}; nullopt for another naming.
std::optional<std::pair<std::string, std::string>> split_actor(const std::string& actor);

}  // namespace lvmagp::view
