"""The guider's sequence on INDI's simulators, driven as an operator would (tests/indi_sequence).

run.sh starts the broker, indiserver and the actors; this script sets the simulators up (INDI's
own properties, through indi_setprop), then sends lvm.ind.guider `focus` and `guide --slew`,
and checks each against the simulators' truth, which the guider never sees:
  - focus: the CCD simulator's best focus is SIM_FOCUS_POSITION (steps; 500 per DT), its stars'
    FWHM there SIM_SEEING;
  - pointing: each frame's header RA/DEC is the mount's place as INDI converts it, and the CCD
    simulator draws that place at the chip centre; the guider solves the frames, so the header is
    truth it does not use (the hint only);
  - mid-guide the mount jumps 1.2" north (a guide pulse sent behind the guider's back, as a gust
    would push it): the guider must take it out while guiding.
"""

import argparse
import glob
import json
import math
import os
import subprocess
import sys
import threading
import time

SITE_LON_DEG = -70.70056  # LCO, as the config's site
SITE_LAT_DEG = -29.01091
BEST_FOCUS_STEPS = 51250  # 102.5 DT: 2.5 DT from the focuser's start (50000 steps)
STEPS_PER_DT = 500.0
SEEING_ARCSEC = 2.0
JUMP_MS = 160  # a 160 ms north pulse at 0.5 x sidereal: 1.2", below the 2" revert threshold
FOCAL_LENGTH_MM = 1839.8
PIXEL_UM = 9.0


def print_target():
    jd = time.time() / 86400.0 + 2440587.5
    gmst = (280.46061837 + 360.98564736629 * (jd - 2451545.0)) % 360.0
    lst = (gmst + SITE_LON_DEG) % 360.0
    print(f"{(lst + 15.0) % 360.0:.5f} {SITE_LAT_DEG + 5.0:.5f}")


class Rig:
    def __init__(self, args):
        self.args = args
        self.failures = []
        self.details = []

    def check(self, ok, what):
        print(("PASS " if ok else "FAIL ") + what, flush=True)
        if not ok:
            self.failures.append(what)

    def detail(self, line):
        # Printed after every check, so that the checks lead a log cut short.
        self.details.append(line)

    def setprop(self, spec):
        subprocess.run(["/usr/bin/indi_setprop", "-p", str(self.args.indi_port), spec], check=True)

    def getprop(self, spec):
        out = subprocess.run(["/usr/bin/indi_getprop", "-1", "-t", "3", "-p",
                              str(self.args.indi_port), spec],
                             capture_output=True, text=True).stdout.strip()
        return out

    def wait_prop(self, spec, limit_s=30.0):
        end = time.time() + limit_s
        while time.time() < end:
            v = self.getprop(spec)
            if v:
                return v
            time.sleep(0.5)
        raise RuntimeError(f"INDI property {spec} never appeared")

    def send(self, actor, command, timeout_s):
        """lvmagp send --json: (exit code, replies)."""
        p = subprocess.run([self.args.lvmagp, "send", actor, command, "--amqp", self.args.amqp,
                            "--timeout", str(timeout_s), "--json"],
                           capture_output=True, text=True)
        replies = [json.loads(line) for line in p.stdout.splitlines() if line.startswith("{")]
        return p.returncode, replies

    def wait_for_actors(self, limit_s=120.0):
        """Each actor answers `status` (they connect to the broker and INDI on their own time)."""
        for actor in ("lvm.ind.pwi", "lvm.ind.foc", "lvm.ind.km", "lvm.ind.agcam",
                      "lvm.ind.guider"):
            end = time.time() + limit_s
            while True:
                rc, _ = self.send(actor, "status", 10)
                if rc == 0:
                    break
                if time.time() > end:
                    raise RuntimeError(f"{actor} does not answer status (last exit {rc})")
                time.sleep(1.0)

    def set_up_simulators(self):
        for dev in ("Telescope Simulator", "CCD Simulator", "Focuser Simulator",
                    "Rotator Simulator"):
            self.wait_prop(f"{dev}.CONNECTION.CONNECT")
            self.setprop(f"{dev}.CONNECTION.CONNECT=On")
        self.wait_prop("CCD Simulator.SIMULATOR_SETTINGS.SIM_XSIZE")
        self.setprop(f"CCD Simulator.SIMULATOR_SETTINGS.SIM_XSIZE;SIM_YSIZE={PIXEL_UM};{PIXEL_UM}")
        self.setprop(f"CCD Simulator.SCOPE_INFO.FOCAL_LENGTH;APERTURE={FOCAL_LENGTH_MM};160")
        self.setprop("CCD Simulator.SIM_FOCUSING.SIM_FOCUS_POSITION;SIM_FOCUS_MAX;SIM_SEEING="
                     f"{BEST_FOCUS_STEPS};10000;{SEEING_ARCSEC}")
        time.sleep(1.0)

    def frames(self):
        return sorted(glob.glob(os.path.join(self.args.data_dir, "*", "*.fits")))

    @staticmethod
    def header(path):
        from astropy.io import fits
        h = fits.getheader(path, 0)
        return h if "RA" in h else fits.getheader(path, 1)

    def true_error_arcsec(self, path):
        """The chip centre's sky (the header's RA/DEC) less the target: (east, north) arcsec."""
        h = self.header(path)
        ra, dec = float(h["RA"]), float(h["DEC"])
        t_ra, t_dec = self.args.target
        d_ra = (ra - t_ra + 180.0) % 360.0 - 180.0
        return d_ra * math.cos(math.radians(t_dec)) * 3600.0, (dec - t_dec) * 3600.0

    def focus(self):
        rc, replies = self.send("lvm.ind.guider", "focus -t 3", 900)
        best = next((r["keywords"]["best_focus"] for r in replies
                     if r["code"] == ":" and "best_focus" in r["keywords"]), None)
        self.check(rc == 0 and best is not None, f"focus finished ':' (exit {rc})")
        if best is None:
            for r in replies[-5:]:
                self.detail("    " + json.dumps(r["keywords"])[:300])
            return
        true_dt = BEST_FOCUS_STEPS / STEPS_PER_DT
        print(f"    best focus {best['focus']:.3f} DT (true {true_dt:.3f}), FWHM "
              f"{best['fwhm']:.2f}\" (true {SEEING_ARCSEC}), {best['sweeps']} sweeps", flush=True)
        self.check(abs(best["focus"] - true_dt) < 0.25, "focus within 0.25 DT of the true focus")
        # The simulator's FWHM grows as 0.5625 (20 (x - x0) / 10000)^2: 0.25 DT is +0.006".
        self.check(abs(best["fwhm"] - SEEING_ARCSEC) < 0.3 * SEEING_ARCSEC,
                   "FWHM at best focus within 30 % of the simulator's seeing")
        pos = float(self.getprop("Focuser Simulator.ABS_FOCUS_POSITION.FOCUS_ABSOLUTE_POSITION"))
        self.check(abs(pos / STEPS_PER_DT - best["focus"]) < 0.01,
                   f"the focuser stands at the best focus ({pos:.0f} steps)")

    def guide(self):
        t_ra, t_dec = self.args.target
        before = set(self.frames())
        stepped = {}

        def step_later():
            # Once guiding has held for a while (GUIDING without ACQUIRING), the field jumps
            # north on the chip.
            end = time.time() + 400
            while time.time() < end:
                _, status = self.send("lvm.ind.guider", "status", 20)
                labels = [r["keywords"].get("status_labels", "") for r in status]
                if any("GUIDING" in x and "ACQUIRING" not in x for x in labels):
                    stepped["guiding"] = time.time()
                    break
                time.sleep(2.0)
            else:
                return
            time.sleep(40.0)
            self.setprop("Telescope Simulator.TELESCOPE_TIMED_GUIDE_NS.TIMED_GUIDE_N;TIMED_GUIDE_S="
                         f"{JUMP_MS};0")
            stepped["at"] = time.time()

        stepper = threading.Thread(target=step_later, daemon=True)
        stepper.start()
        rc, replies = self.send("lvm.ind.guider",
                                f"guide {t_ra} {t_dec} --slew --duration 240", 600)
        summary = next((r["keywords"]["guide_summary"] for r in replies
                        if r["code"] == ":" and "guide_summary" in r["keywords"]), None)
        self.check(rc == 0 and summary is not None, f"guide finished ':' (exit {rc})")
        for r in replies:
            k = r["keywords"]
            for key in ("acquisition_step", "acquisition", "measured_pointing",
                        "correction_applied", "error", "text"):
                if key in k:
                    self.detail(f"    {r['code']} {key} {json.dumps(k[key])[:260]}")
        if summary is None:
            return
        print("    guide_summary", json.dumps(summary), flush=True)
        self.check(summary["iterations"] >= 8, "at least 8 guide iterations")
        self.check(summary["measured"] >= 0.9 * summary["iterations"],
                   "at least 90 % of guide frames measured")
        self.check("at" in stepped, "the mount was pushed while guiding")
        new = [f for f in self.frames() if f not in before]
        self.check(len(new) >= 10, f"{len(new)} frames written during acquisition and guiding")
        if "at" not in stepped or not new:
            return
        # INDI's telescope publishes a new RA only past 0.1 s of time (1.4" on the sky here) and
        # a new Dec past 0.1" (inditelescope.cpp, EQ_NOTIFY_THRESHOLD), and the CCD simulator
        # draws the place it was last sent: in RA the simulated sky moves in such steps, so
        # corrections below one step show nothing until they add up to one, and the loop swings
        # a few arcsec in RA. Dec, published at 0.1", is held to the guider's own precision.
        errors = []
        for f in new:
            east, north = self.true_error_arcsec(f)
            errors.append((os.path.getmtime(f) - stepped["at"], east, north))
        for (dt, east, north), f in zip(errors, new):
            self.detail(f"    frame at {dt:+7.1f} s from the push: true error east {east:+7.2f}\" "
                        f"north {north:+6.2f}\", rotator {self.header(f).get('ROTATANG')}")
        before = [(e, n) for dt, e, n in errors if -40.0 < dt < 0.0]
        # The push shows on the first frames exposed after it, whatever the machine's load
        # makes of the cadence; the guider takes it out within a few.
        pushed = [n for dt, e, n in sorted(errors) if dt > 0.0][:3]
        settled = [(e, n) for dt, e, n in errors if dt > 25.0]
        rms = lambda v: math.sqrt(sum(e * e + n * n for e, n in v) / len(v)) if v else math.inf
        self.check(bool(before) and max(abs(n) for e, n in before) < 0.5 and
                   max(abs(e) for e, n in before) < 6.0,
                   "guiding held the target before the push (north < 0.5\", east < 6\")")
        self.check(bool(pushed) and max(pushed) > 0.8, "the push moved the pointing north")
        self.check(bool(settled) and max(abs(n) for e, n in settled) < 0.5 and
                   max(abs(e) for e, n in settled) < 6.0 and rms(settled) < 1.5,
                   "the push taken out from 25 s after it (north < 0.5\", east < 6\", "
                   "rms < 1.5\")")
        angle = float(self.getprop("Rotator Simulator.ABS_ROTATOR_ANGLE.ANGLE"))
        # The CCD simulator's field is square to RA/Dec at 90 (mod 180) deg; the rotator was
        # believed aligned at 85.
        self.check(abs((angle % 180.0) - 90.0) < 0.1,
                   f"the rotator turned the field square to RA/Dec ({angle:.3f} deg)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--print-target", action="store_true")
    ap.add_argument("--lvmagp")
    ap.add_argument("--amqp")
    ap.add_argument("--indi-port", type=int)
    ap.add_argument("--target", type=float, nargs=2)
    ap.add_argument("--data-dir")
    args = ap.parse_args()
    if args.print_target:
        print_target()
        return 0
    rig = Rig(args)
    rig.set_up_simulators()
    rig.wait_for_actors()
    rig.focus()
    rig.guide()
    if rig.failures:
        print(f"{len(rig.failures)} check(s) failed: " + "; ".join(rig.failures), flush=True)
    print("\n".join(["details:"] + rig.details), flush=True)
    return 1 if rig.failures else 0


if __name__ == "__main__":
    sys.exit(main())
