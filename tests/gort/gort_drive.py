#!/usr/bin/python3
"""Drives lvmagp's actors the way lvmgort does, without lvmgort (docs/lvmgort.md, part b).

  gort_drive.py --broker URL [--telescopes sci,skye,skyw,spec] [--guard S]

Every command string is built from the actor's own `get-command-model` reply with unclick's
rules (unclick_rules.py), as gort/remote.py does; the guider's `status` keyword is parsed with a
strict enum.Flag (unknown bits are an error, as on the Python 3.13 gort runs on); time-outs are
gort's (etc/lvmgort.yml); where gort sets none the driver waits --guard seconds and says so.
Per telescope, in parallel (one AMQP connection each): init, home, focuser, fibsel by steps and
by name (spec), AG expose, guider focus, goto with K-mirror, guide with reference pixel and PA,
wait until guiding, stop, park, in gort's order of calls. Prints one PASS/FAIL line per step
(with the failing command and its reply's error) and exits 1 if any step failed.
"""
import argparse
import datetime
import enum
import json
import math
import re
import sys
import threading
import time
import uuid

import pika

import unclick_rules

# etc/lvmgort.yml telescopes.timeouts; None: gort gives no time-out.
TIMEOUTS = {
    "pwi": {"gotoRaDecJ2000": 60, "gotoAltAzJ2000": 60},
    "km": {"slewStart": 60, "slewStop": 30, "moveAbsolute": 60, "moveToHome": 60, "stop": 30},
    "foc": {"moveAbsolute": 60, "moveToHome": 60},
    "fibsel": {"moveAbsolute": 60, "moveRelative": 30, "moveToHome": 60},
}
KM_SEG_TIME, KM_SEG_MIN_NUM, SCI_STOP_DEGS_BEFORE = 1, 3, 1.5
PARK = (-60, 90)  # named_positions.park: alt, az (YAML ints, as gort sends them)
ZENITH = (90, 0)
GUIDE_TOLERANCE = {"sci": 2, "spec": 3, "skye": 3, "skyw": 3}
ACQUISITION_TIMEOUT = 180
FOCUS = {"step_size": 0.2, "steps": 7, "exposure_time": 5.0}  # guiders.focus
MASK = {"P1-2": 215}  # telescopes.mask_positions (one of them)
SPEC_PIXEL = {"P1-1": [2658.7, 1570.6]}  # guiders.devices.spec.named_pixels
CENTRE_PIXEL = (2500.0, 1000.0)
TILE_PA = 10.0  # sci; gort guides with pa=-PA and slews the K-mirror to -PA - 1.5
LCO_LON = -70.70166667
PRINT = threading.Lock()


class GuiderStatus(enum.Flag, boundary=enum.STRICT):
    """gort/enums.py's GuiderStatus, strict on every Python version."""
    IDLE = 1 << 0
    ACQUIRING = 1 << 1
    GUIDING = 1 << 2
    EXPOSING = 1 << 3
    PROCESSING = 1 << 4
    CORRECTING = 1 << 5
    STOPPING = 1 << 6
    FAILED = 1 << 7
    WAITING = 1 << 8
    DRIFTING = 1 << 9
    NON_IDLE = (ACQUIRING | GUIDING | EXPOSING | PROCESSING | CORRECTING | STOPPING | WAITING
                | DRIFTING)


class StepError(Exception):
    pass


class Command:
    def __init__(self, actor, string, timeout, guard=False):
        self.actor, self.string, self.id = actor, string, str(uuid.uuid4())
        self.deadline = None if timeout is None else time.time() + timeout
        self.timeout, self.guard = timeout, guard  # guard: the driver's limit, not gort's
        self.replies, self.code = [], None  # code: ':', 'f', '!', 'T' (timed out)

    def bodies(self):
        return [b for _, b in self.replies if b]

    def get(self, key, default=None):
        return next((b[key] for b in self.bodies() if key in b), default)

    def flatten(self):
        out = {}
        for b in self.bodies():
            out.update(b)
        return out

    def error(self):
        if self.code == "T":
            return "no reply within %g s (%s)" % (self.timeout, "the driver's guard: gort sets "
                                                  "no time-out" if self.guard else "gort's time-out")
        err = self.get("error", self.get("text", ""))
        return err if isinstance(err, str) else json.dumps(err)


class Clu:
    """A CLU client as clu's AMQPClient: commands on sdss_exchange, every reply.# to us."""

    def __init__(self, url, name):
        self.name = name
        self.conn = pika.BlockingConnection(pika.URLParameters(url))
        self.ch = self.conn.channel()
        self.ch.exchange_declare("sdss_exchange", exchange_type="topic", durable=False,
                                 auto_delete=True)
        self.ch.confirm_delivery()
        self.queue = "%s_%s_replies" % (name, uuid.uuid4().hex[:8])
        self.ch.queue_declare(self.queue, exclusive=True, auto_delete=True)
        self.ch.queue_bind(self.queue, "sdss_exchange", routing_key="reply.#")
        self.ch.basic_consume(self.queue, self._on_message, auto_ack=True)
        self.pending, self.callbacks = {}, []

    def _on_message(self, _ch, _method, props, body):
        h = props.headers or {}
        try:
            body = json.loads(body) if body else {}
        except ValueError:
            body = {"unparsable": body[:200].decode(errors="replace")}
        for cb in self.callbacks:
            cb(h.get("sender"), body)
        cmd = self.pending.get(props.correlation_id)
        if cmd is not None:
            cmd.replies.append((h.get("message_code"), body))
            if h.get("message_code") in (":", "f", "!"):
                cmd.code = h["message_code"]
                del self.pending[cmd.id]

    def start(self, actor, string, timeout, guard=False):
        cmd = Command(actor, string, timeout, guard)
        props = pika.BasicProperties(
            content_type="text/json", correlation_id=cmd.id, reply_to=self.queue,
            headers={"command_id": cmd.id, "commander_id": "%s.%s" % (self.name, actor),
                     "internal": False, "write_to_log": True})
        self.pending[cmd.id] = cmd
        try:
            self.ch.basic_publish("sdss_exchange", "command." + actor,
                                  json.dumps({"command_string": string}), props, mandatory=True)
        except pika.exceptions.UnroutableError:
            del self.pending[cmd.id]
            cmd.code, cmd.replies = "!", [("!", {"error": "actor %s is not running" % actor})]
        return cmd

    def pump(self, seconds):
        end = time.time() + seconds
        while True:
            self.conn.process_data_events(time_limit=max(0.0, min(0.1, end - time.time())))
            now = time.time()
            for cmd in list(self.pending.values()):
                if cmd.deadline is not None and now > cmd.deadline:
                    cmd.code = "T"
                    del self.pending[cmd.id]
            if now >= end:
                return

    def wait(self, *cmds):
        while any(c.code is None for c in cmds):
            self.pump(0.1)
        return cmds[-1]


class Remote:
    """gort's RemoteActor: commands from the actor's command model, built with unclick."""

    def __init__(self, clu, name, guard):
        self.clu, self.name, self.guard, self.models, self.model_error = clu, name, guard, {}, ""
        kind = name.split(".")[-1]
        self.timeouts = TIMEOUTS.get(kind, {})

    def init(self, wait_s=0):
        end = time.time() + wait_s
        while True:
            cmd = self.clu.wait(self.clu.start(self.name, "get-command-model", 30))
            if cmd.code == ":" and cmd.get("command_model"):
                self.models = {unclick_rules.valid_name(c["name"]): c
                               for c in cmd.get("command_model")["commands"].values()}
                return self
            self.model_error = "get-command-model: %s" % cmd.error()
            if time.time() > end:
                return self
            self.clu.pump(1)

    def string(self, command, *args, **kwargs):
        if not self.models:
            raise StepError("%s: no command model (%s)" % (self.name, self.model_error))
        model = self.models.get(unclick_rules.valid_name(command))
        if model is None:
            raise StepError("%s has no command %r" % (self.name, command))
        try:
            return unclick_rules.build(model, *args, **kwargs)
        except unclick_rules.UnclickError as err:
            raise StepError("%s %s(%s): refused by unclick before sending: %s" % (
                self.name, command, ", ".join([repr(a) for a in args] +
                                              ["%s=%r" % kv for kv in kwargs.items()]), err))

    def start(self, command, *args, timeout=..., **kwargs):
        if timeout is ...:
            timeout = self.timeouts.get(command, None)
        return self.clu.start(self.name, self.string(command, *args, **kwargs),
                              self.guard if timeout is None else timeout, timeout is None)

    def __call__(self, command, *args, retries=1, timeout=..., **kwargs):
        for attempt in range(retries):
            cmd = self.clu.wait(self.start(command, *args, timeout=timeout, **kwargs))
            if cmd.code == ":":
                return cmd
            if cmd.code in ("T", "!") or "cannot be parsed" in cmd.error():
                break
            self.clu.pump(attempt + 1)
        raise StepError(describe(cmd))


def describe(cmd):
    return "%s %s: %s" % (cmd.actor, cmd.string, cmd.error() or "failed")


def separation(lon1, lat1, lon2, lat2):
    l1, b1, l2, b2 = map(math.radians, (lon1, lat1, lon2, lat2))
    c = math.sin(b1) * math.sin(b2) + math.cos(b1) * math.cos(b2) * math.cos(l1 - l2)
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def lst_deg(t):
    jd = t / 86400.0 + 2440587.5
    return (280.46061837 + 360.98564736629 * (jd - 2451545.0) + LCO_LON) % 360.0


def field_now():
    """RA, Dec (deg) of a field half an hour east of the meridian at Dec -25, LCO, now."""
    return (lst_deg(time.time()) + 7.5) % 360.0, -25.0


class Telescope:
    """One telescope's devices as gort's Telescope, KMirror, Focuser, FibSel, AG, Guider."""

    def __init__(self, url, tel, guard, field):
        self.tel, self.guard, self.failed, self.field = tel, guard, 0, field
        self.clu = Clu(url, "gort_drive_" + tel)
        self.pwi = Remote(self.clu, "lvm.%s.pwi" % tel, guard)
        self.km = Remote(self.clu, "lvm.%s.km" % tel, guard) if tel != "spec" else None
        self.foc = Remote(self.clu, "lvm.%s.foc" % tel, guard)
        self.fibsel = Remote(self.clu, "lvm.spec.fibsel", guard) if tel == "spec" else None
        self.ag = Remote(self.clu, "lvm.%s.agcam" % tel, guard)
        self.guider = Remote(self.clu, "lvm.%s.guider" % tel, guard)
        self.status, self.separation, self.status_errors = GuiderStatus.IDLE, None, []
        self.clu.callbacks.append(self._guider_reply)
        self.is_homed, self.guider_version, self.guide_cmd = False, "0.99.0", None

    def _guider_reply(self, sender, body):
        """gort/devices/guider.py _status_cb: status first; a bad one aborts the callback."""
        if sender != self.guider.name:
            return
        if "status" in body:
            try:
                self.status = GuiderStatus(int(body["status"], 16))
            except (ValueError, TypeError) as err:
                self.status_errors.append("guider status %r: %s" % (body["status"], err))
                return
        if "measured_pointing" in body:
            self.separation = body["measured_pointing"]["separation"]

    def step(self, name, fn):
        t0, n_errors = time.time(), len(self.status_errors)
        try:
            detail, ok = fn() or "", True
        except StepError as err:
            detail, ok = str(err), False
        except Exception as err:  # noqa: BLE001 - a driver bug or an unexpected reply layout
            detail, ok = "%s: %s" % (type(err).__name__, err), False
        if ok and len(self.status_errors) > n_errors:
            ok, detail = False, "; ".join(sorted(set(self.status_errors[n_errors:])))
        self.failed += not ok
        with PRINT:
            print("%s %-5s %-13s %5.1f s  %s" % ("PASS" if ok else "FAIL", self.tel, name,
                                                time.time() - t0, detail), flush=True)

    # --- MoTAN devices (gort/devices/telescope.py MoTanDevice) ---------------------------
    def motan(self, dev, command, *args, **kwargs):
        return dev(command, *args, retries=3, **kwargs)

    def check_reachable(self, dev):
        if not self.motan(dev, "isReachable").get("Reachable"):
            raise StepError("MoTAN device %s is not reachable." % dev.name)

    def stop_motan(self, dev, force=False):
        if self.motan(dev, "isMoving").get("Moving") or force:
            if dev is self.km:
                self.motan(dev, "slewStop", timeout=TIMEOUTS["km"]["slewStop"])
            self.motan(dev, "stop", timeout=TIMEOUTS["km"]["slewStop"] if dev is self.km else None)
            self.clu.pump(1)
            if self.motan(dev, "isMoving").get("Moving"):
                raise StepError("Failed to stop the %s." % dev.name)

    def home_motan(self, dev):
        self.check_reachable(dev)
        self.stop_motan(dev, force=True)
        self.motan(dev, "moveToHome")

    def focuser_move(self, dts):
        self.check_reachable(self.foc)
        self.stop_motan(self.foc)
        self.motan(self.foc, "moveAbsolute", dts, "DT")

    def fibsel_move(self, command, steps):
        """FibSel._move: on any failure, home and try once more (reporting the first error)."""
        self.check_reachable(self.fibsel)
        try:
            self.stop_motan(self.fibsel)
            self.motan(self.fibsel, command, steps)
            return ""
        except StepError as first:
            self.home_motan(self.fibsel)
            try:
                self.stop_motan(self.fibsel)
                self.motan(self.fibsel, command, steps)
            except StepError as second:
                raise StepError("%s; after rehoming: %s" % (first, second))
            return "rehomed after: %s" % first

    # --- mount (gort/devices/telescope.py Telescope) -------------------------------------
    def is_ready(self):
        s = self.pwi("status").flatten()
        return s.get("is_connected", False) and s.get("is_enabled", False)

    def initialise(self):
        if not self.is_ready():
            self.pwi("setConnected", True)
            self.pwi("setEnabled", True)

    def goto(self, ra=None, dec=None, pa=0.0, alt=None, az=None, kmirror=True, stop_before=0.0,
             altaz_tracking=False, retry=True):
        km_cmd = None
        if kmirror and self.km and ra is not None:
            self.check_reachable(self.km)
            self.stop_motan(self.km)
            offset = pa % 360
            offset = offset - 360 if offset > 180 else offset
            km_cmd = self.km.start("slewStart", ra / 15.0, dec, seg_time=KM_SEG_TIME,
                                   seg_min_num=KM_SEG_MIN_NUM,
                                   offset_angle=offset - abs(stop_before))
        self.initialise()
        if not self.is_homed:
            self.home()
        if ra is not None:
            ra, dec = min(max(ra, 0.0), 360.0), min(max(dec, -90.0), 90.0)
            self.pwi("gotoRaDecJ2000", ra / 15.0, dec)
            s = self.pwi("status").flatten()
            sep = separation(ra, dec, s["ra_j2000_hours"] * 15, s["dec_j2000_degs"])
        else:
            self.pwi("gotoAltAzJ2000", alt, az)
            s = self.pwi("status").flatten()
            sep = separation(az, alt, s["azimuth_degs"], s["altitude_degs"])
        if sep > 0.5:
            if km_cmd is not None:
                self.clu.wait(km_cmd)
            if retry:
                self.clu.pump(3)
                return self.goto(ra, dec, pa, alt, az, kmirror, stop_before, altaz_tracking, False)
            self.pwi("setEnabled", False)
            raise StepError("Telescope failed to reach desired position (%.3f deg off)." % sep)
        if alt is not None and altaz_tracking:
            self.pwi("setTracking", enable=True)
        if km_cmd is not None and self.clu.wait(km_cmd).code != ":":
            raise StepError(describe(km_cmd))
        return "reached within %.4f deg" % sep

    # --- the steps ------------------------------------------------------------------------
    def init(self):
        for dev in filter(None, (self.pwi, self.km, self.foc, self.fibsel, self.ag)):
            dev.init(wait_s=60)
        self.guider.init(wait_s=30)
        notes = []
        for dev in filter(None, (self.pwi, self.km, self.foc, self.fibsel, self.ag, self.guider)):
            if not dev.models:
                raise StepError("%s: no command model (%s)" % (dev.name, dev.model_error))
            if "version" in dev.models:
                v = dev("version").get("version")
                if dev is self.guider and v is not None:
                    self.guider_version = v
                notes.append("%s %s" % (dev.name.split(".")[-1], v))
        self.is_homed = self.is_ready()
        self.initialise()
        return ", ".join(notes)

    def home(self):
        for dev in filter(None, (self.km, self.fibsel)):
            self.home_motan(dev)
        self.check_reachable(self.foc)
        self.stop_motan(self.foc, force=True)
        position = self.motan(self.foc, "status").get("Position")
        self.motan(self.foc, "moveToHome")
        if position is not None and not math.isnan(position):
            self.focuser_move(position)
        if not self.is_ready():
            self.pwi("setConnected", True)
            self.pwi("setEnabled", True)
        self.pwi("findHome")
        self.clu.pump(15)  # gort: "findHome does not block, so wait a reasonable amount of time."
        self.is_homed = True

    def focuser(self):
        position = self.motan(self.foc, "status").get("Position")
        self.focuser_move(position + 0.3)
        self.focuser_move(position)
        return "%.3f -> %.3f -> %.3f DT" % (position, position + 0.3, position)

    def fibsel_steps(self):
        return self.fibsel_move("moveRelative", 500)

    def fibsel_name(self):
        name, steps = next(iter(MASK.items()))
        return ("%s = %d steps " % (name, steps)) + self.fibsel_move("moveAbsolute", steps)

    def ag_expose(self):
        for reply in self.ag("status").bodies():
            if reply["status"]["camera_state"] != "idle":
                raise StepError("%s camera %s is %s, not idle" % (
                    self.ag.name, reply["status"].get("camera"), reply["status"]["camera_state"]))
        for reply in self.ag("reconnect").bodies():
            if "error" in reply:
                raise StepError("%s reconnect: %s" % (self.ag.name, reply["error"]))
        self.ag("expose", exptime=5.0, object=True)

    def update_status(self):
        return self.guider("status").flatten()

    def guider_focus(self):
        self.update_status()
        if self.status & GuiderStatus.NON_IDLE:
            self.guider("stop")
        self.goto(alt=ZENITH[0], az=ZENITH[1], altaz_tracking=True)
        best = self.guider("focus", guess=None, **FOCUS).get("best_focus")
        if best is None:
            raise StepError("best_focus keyword was not emitted.")
        if best["focus"] < 0.5 or best["r2"] < 0.5:
            raise StepError("Estimated focus does not seem to be correct: %r" % (best,))
        info = self.focus_info()
        return "best focus %.2f DT, fwhm %.2f\", r2 %.3f; %s" % (best["focus"], best["fwhm"],
                                                                 best["r2"], info)

    def focus_info(self):
        """Guider.get_focus_info: both dicts, their ISO timestamps, the reference's age."""
        info = self.guider("focus-info").flatten()
        stamps = {}
        for key in ("reference_focus", "current_focus"):
            if not isinstance(info.get(key), dict):
                raise StepError("focus-info's %s is %s, not a dict: gort's info[%r]['timestamp']"
                                " fails" % (key, json.dumps(info.get(key)), key))
            ts = info[key]["timestamp"]
            if ts is not None:
                tail = ts.split("T")[1]
                if not ts.endswith("Z") and "+" not in tail and "-" not in tail:
                    ts += "Z"
                stamps[key] = datetime.datetime.fromisoformat(ts.replace("Z", "+00:00"))
        if len(stamps) == 2:
            age = (stamps["current_focus"] - stamps["reference_focus"]).total_seconds()
            return "reference focus %s DT, %.0f s old" % (info["reference_focus"]["focus"], age)
        return "no reference focus yet"

    def target(self):
        ra, dec = self.field
        pa = -TILE_PA if self.tel == "sci" else -0.0
        pixel = SPEC_PIXEL["P1-1"] if self.tel == "spec" else CENTRE_PIXEL
        return ra, dec, pa, pixel

    def goto_field(self):
        """GortObserver.slew: stop the guider, then goto (the K-mirror slews with the mount)."""
        note = ""
        if self.guider.models:
            self.guider("stop")
        else:
            note = " (no guider to stop first)"
        ra, dec, pa, _ = self.target()
        return self.goto(ra, dec, pa=pa, stop_before=SCI_STOP_DEGS_BEFORE if self.tel == "sci"
                         else 0.0) + note

    def guide(self):
        ra, dec, pa, pixel = self.target()
        kwargs = {"pa": pa, "guide_tolerance": GUIDE_TOLERANCE[self.tel]}
        note = ""
        if self.guider_version == "0.99.0" or _version(self.guider_version) < (0, 4, 0):
            kwargs.pop("pa")
            note = "gort drops the PA: guider version %s < 0.4.0a0" % self.guider_version
        self.separation = None
        self.update_status()
        if self.status & GuiderStatus.NON_IDLE:
            raise StepError("Guider is not IDLE (%r)." % self.status)
        self.guide_cmd = self.guider.start("guide", ra=ra, dec=dec, exposure_time=5.0,
                                           reference_pixel=pixel, timeout=None, **kwargs)
        self.guide_cmd.deadline = None  # gort waits for it for as long as it guides
        self.clu.pump(2)
        if self.guide_cmd.code is not None:
            raise StepError("guide ended at once: " + describe(self.guide_cmd))
        if note:
            raise StepError(note + " (sent: %s)" % self.guide_cmd.string)
        return self.guide_cmd.string

    def wait_guiding(self):
        if self.guide_cmd is None:
            raise StepError("no guide command running")
        self.clu.pump(1)
        for _ in range(ACQUISITION_TIMEOUT):
            if (self.separation is not None and self.status & GuiderStatus.GUIDING and
                    not self.status & GuiderStatus.DRIFTING):
                if self.tel == "spec":  # GortObserver.acquire: spec guides, then drifts
                    self.guider("corrections", mode="disable")
                return "GUIDING, separation %.2f\"" % self.separation
            if self.guide_cmd.code is not None:
                raise StepError("guide ended while acquiring: " + describe(self.guide_cmd))
            self.clu.pump(1)
        raise StepError("not guiding after %d s (status %r, separation %s)" % (
            ACQUISITION_TIMEOUT, self.status, self.separation))

    def stop(self):
        running = self.guide_cmd is not None and self.guide_cmd.code is None
        self.guider("stop")
        self.status = GuiderStatus.IDLE
        after = self.update_status()
        if self.status & GuiderStatus.NON_IDLE:
            raise StepError("stop returned before the loop ended: status %s (%s); gort's next "
                            "guide would fail 'Guider is not IDLE'" % (
                                after.get("status"), after.get("status_labels")))
        if not running:
            return "no guide was running" if self.guide_cmd is None else "guide had ended before"
        if self.guide_cmd is not None:
            self.guide_cmd.deadline = time.time() + 30
            self.clu.wait(self.guide_cmd)
            if self.guide_cmd.code == "T":
                raise StepError("guide still running 30 s after stop finished")
            if self.guide_cmd.code != ":" and "has been cancelled" not in self.guide_cmd.error():
                raise StepError("the stopped guide failed (gort re-raises): " +
                                describe(self.guide_cmd))

    def park(self):
        self.initialise()
        self.goto(alt=PARK[0], az=PARK[1], kmirror=False)
        self.pwi("setEnabled", False)
        self.is_homed = False

    def km_park(self):
        """KMirror.park, the last part of Telescope.park (run here even if the mount failed)."""
        self.check_reachable(self.km)
        self.stop_motan(self.km)
        self.motan(self.km, "moveAbsolute", 90, "deg")

    def run(self):
        steps = [("init", self.init), ("home", self.home), ("focuser", self.focuser)]
        if self.fibsel:
            steps += [("fibsel-steps", self.fibsel_steps), ("fibsel-name", self.fibsel_name)]
        steps += [("ag-expose", self.ag_expose), ("focus-info", self.focus_info),
                  ("guider-focus", self.guider_focus),
                  ("goto", self.goto_field), ("guide", self.guide),
                  ("wait-guiding", self.wait_guiding), ("stop", self.stop), ("park", self.park)]
        if self.km:
            steps.append(("km-park", self.km_park))
        for name, fn in steps:
            self.step(name, fn)


def _version(text):
    """The release numbers of a PEP 440 version (pre-release tags dropped: 0.4.0a0 -> 0.4.0)."""
    m = re.match(r"(\d+)(?:\.(\d+))?(?:\.(\d+))?", text or "")
    return tuple(int(g or 0) for g in m.groups()) if m else (0, 0, 0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--broker")
    ap.add_argument("--telescopes", default="sci,skye,skyw,spec")
    ap.add_argument("--guard", type=float, default=600,
                    help="seconds to wait where gort sets no time-out")
    ap.add_argument("--field", help="RA,DEC (deg) to guide on (default: half an hour east of "
                    "the meridian at Dec -25 now)")
    ap.add_argument("--print-cones", action="store_true",
                    help="print RA,DEC,RADIUS of the default field and of the zenith for the "
                    "next 15 minutes (for `lvmagp catalog simulate --cone`) and exit")
    args = ap.parse_args()
    if args.print_cones:
        ra, dec = field_now()
        print("%.4f,%.4f,3" % (ra, dec))
        print("%.4f,%.4f,4" % ((lst_deg(time.time() + 450)) % 360.0, -29.0))
        return 0
    if not args.broker:
        ap.error("--broker is required")
    field = tuple(map(float, args.field.split(","))) if args.field else field_now()
    tels = [Telescope(args.broker, t, args.guard, field) for t in args.telescopes.split(",")]
    threads = [threading.Thread(target=t.run) for t in tels]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    failed = sum(t.failed for t in tels)
    print("%s: %d step(s) failed" % ("FAIL" if failed else "PASS", failed), flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
