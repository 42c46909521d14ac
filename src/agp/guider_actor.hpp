// agp/guider_actor.hpp: the guider actor lvm.<tel>.guider (lvmguider's command set and keywords,
// reference/lvm-software.md §3.2, §3.4, docs/lvmgort.md) driving one TelescopeUnit.
//
// Commands: guide RA DEC [PA] (lvmguider's options, --reference-pixel a click Tuple; it starts
// from where the mount points, as under lvmgort, unless --slew; --guide-tolerance is the
// separation at which guiding starts; plus --mode paper|full, --fiber, --no-acquire, --duration),
// acquire RA DEC [PA] (slews first), offset (--ra/--dec/--pa arcsec, --dx/--dy px),
// stop [--soft] [--now] (finishes when the loop has ended), expose, focus (--step-size, --steps,
// --fit-method, --guess), adjust-focus, focus-info, set-pixel, reset-pixel,
// corrections enable|disable, calibrate-ifu, status. Keywords (draft-07 schema: guider_schema()):
// frame (seqno: the AG frame number; the cameras' files; the focuser position),
// measured_pointing, correction_applied (frameno = that seqno), focus_point, best_focus,
// reference_focus (always a dict), current_focus, acquisition, guide_summary, status (lvmguider's
// ten GuiderStatus bits only, as lvmgort's strict Flag reads it; this project's FOCUSING, SLEWING
// and PAUSED are mapped onto them) and status_labels (every label); every status change of the
// unit is broadcast as `d` {status, status_labels}. Angles in degrees (RA, Dec, PA), offsets in
// arcsec, pixels in FITS full-frame pixels. Bad input (Dec outside [-90, 90], a target below the
// altitude limit, offsets beyond limits, a guide tolerance <= 0, a sequence while another runs,
// focus without stars) fails with `f` naming the problem, devices untouched (the unit checks
// before it moves anything). When products_dir is set, each guide iteration appends a row to
// <products_dir>/lvm.<tel>.guider_<date>.csv, writes lvmguider's guider frame
// <products_dir>/lvm.<tel>.guider_<seqno:08d>.fits and updates the PROC HDU of every camera frame
// the iteration names (agp/guider_products.hpp); a product that cannot be written is a `w` reply,
// never a failed guide. Threads: the unit's
// executor thread. Errors of create(): core::Error; nothing throws.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <asio/awaitable.hpp>

#include "actor/actor.hpp"
#include "actor/json.hpp"
#include "actor/transport.hpp"
#include "agp/autofocus.hpp"
#include "agp/telescope_unit.hpp"
#include "control/focus_temperature.hpp"
#include "core/result.hpp"

namespace lvmagp::agp {

struct GuiderActorOptions {
  // Actor name; empty: "lvm.<tel>.guider". Default empty.
  std::string name;
  // The lvmguider release whose commands and keywords this actor serves, PEP 440 (lvmgort sends
  // guide's PA only to a guider >= 0.4.0), with this project's local label.
  std::string version = "0.8.2+lvmagp";
  // Defaults of the focus command (its options override steps, step, exptime, method).
  AutofocusOptions focus;
  // The prior temperature model (lvmguider's focus.model a, b): focus = offset + slope T.
  // Default slope 0 and offset 40 DT (lvmguider's guess) until the first sweep anchors it.
  control::FocusTemperatureModel focus_model{40.0, 0.0};
  // Directory for the per-night guide CSV and the guider frames; empty: no products (and the
  // agcam frames' PROC HDUs are left as written). Default empty.
  std::string products_dir;

  core::Status validate() const;
};

// The keyword schema (draft-07, root object with properties).
actor::Json guider_schema();

class GuiderActor {
 public:
  // `unit` and `transport` are not owned and must outlive the actor.
  static core::Result<std::unique_ptr<GuiderActor>> create(TelescopeUnit& unit,
                                                           actor::Transport& transport,
                                                           GuiderActorOptions options = {});
  ~GuiderActor();
  GuiderActor(const GuiderActor&) = delete;
  GuiderActor& operator=(const GuiderActor&) = delete;

  // Binds the actor's queues (actor::Actor::start).
  asio::awaitable<core::Status> start(double time_limit_s = 10.0);

  actor::Actor& actor();
  TelescopeUnit& unit();
  // Results of the night so far (for the report and the temperature refit).
  const std::vector<AutofocusResult>& focus_results() const;
  const control::FocusTemperatureModel& focus_model() const;
  // The last guide summary / acquisition, if any.
  const std::optional<GuideSummary>& last_guide() const;
  const std::optional<AcquisitionResult>& last_acquisition() const;

  struct Impl;

 private:
  explicit GuiderActor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace lvmagp::agp
