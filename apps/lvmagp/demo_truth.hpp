// apps/lvmagp/demo_truth.hpp: the simulator's truth that the `lvmagp demo` report prints, read
// in the process that owns the SimulatedObservatory: the demo itself (in-process bus) or
// `lvmagp sim --truth-actor`, which serves it as the actor lvm.sim for `lvmagp demo --amqp`.
//
// DESIGN.md "Truth stays in the simulator": these are for the report only; no guider, unit or
// device proxy ever asks lvm.sim. Units: DT (focuser), arcsec (FWHM), ICRS degrees. Threads:
// the observatory's (the executor's). Failures: core::Result.
//
// lvm.sim commands (each replies once with `:` and one keyword, or `f` with the reason):
//   clock            sim_clock {time_unix_ns (integer), speed, catalog, pid (the sim process),
//                    world (the preset name, sim::SimulatedObservatoryOptions::world)}
//   pointing TEL     pointing {telescope, ra_deg, dec_deg} (true ICRS of the beam)
//   focus TEL        focus_truth {telescope, true_dt, defocus_dt, seeing_arcsec,
//                    fwhm_min_true_arcsec, fwhm_true_at_final_arcsec} (null when not finite)
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "actor/executor.hpp"
#include "actor/json.hpp"
#include "actor/transport.hpp"
#include "core/angle.hpp"
#include "core/result.hpp"
#include "core/time.hpp"
#include "instruments/instrument_actor.hpp"
#include "sim/observatory.hpp"

namespace lvmagp::app::demo_truth {

inline constexpr const char* kTruthActor = "lvm.sim";

// The true focus of telescope `tel` at `t`: true_dt (best focus at the bench temperature),
// defocus_dt (true position minus it), seeing_arcsec, fwhm_min_true_arcsec (the true PSF's FWHM
// at best focus) and fwhm_true_at_final_arcsec (at the current position).
core::Result<actor::Json> focus(sim::SimulatedObservatory& obs, std::string_view tel,
                                core::TimePoint t);

// Where the beam of `tel` really points at `t` (ICRS through the real weather: the sky at the IFU
// centre as the cameras see it).
core::Result<core::SkyPosition> pointing(sim::SimulatedObservatory& obs, std::string_view tel,
                                         core::TimePoint t);

// The lvm.sim actor over `obs` (times from the executor's clock). `speed` and `catalog` are
// what `clock` reports (the demo builds its own clock and catalog from them).
core::Result<std::unique_ptr<instruments::InstrumentActor>> make_truth_actor(
    sim::SimulatedObservatory& obs, double speed, std::string catalog, actor::Transport& transport,
    actor::Executor& executor);

}  // namespace lvmagp::app::demo_truth
