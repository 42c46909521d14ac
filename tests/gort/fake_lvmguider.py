#!/usr/bin/python3
"""A stand-in for lvmguider, to check gort_drive.py itself: an actor that behaves as lvmguider
0.8.2a1 does towards gort (its command model from reference_models.py, version, hex status on
every change, focus-info dicts with nulls, a guide loop that reaches GUIDING below the guide
tolerance and ends with ':' when stopped, a stop that returns once the loop has ended). It
moves nothing and takes no frames.

  fake_lvmguider.py URL TELESCOPE [LIFETIME_S]

  GORT_LOG_DIR=/tmp/x tests/gort/run.sh build/dev/apps/lvmagp  # with GORT_FAKE_GUIDER=1
"""
import datetime
import json
import shlex
import sys
import time

import pika

from reference_models import LVMGUIDER

IDLE, ACQUIRING, GUIDING, EXPOSING = 1, 2, 4, 8
NAMES = {1: "IDLE", 2: "ACQUIRING", 4: "GUIDING", 8: "EXPOSING"}


def now_iso():
    return datetime.datetime.now(datetime.timezone.utc).isoformat()


class Guider:
    def __init__(self, url, tel):
        self.name = "lvm.%s.guider" % tel
        self.conn = pika.BlockingConnection(pika.URLParameters(url))
        self.ch = self.conn.channel()
        self.ch.exchange_declare("sdss_exchange", exchange_type="topic", durable=False,
                                 auto_delete=True)
        q = self.name + "_commands"
        self.ch.queue_declare(q, exclusive=True)
        self.ch.queue_bind(q, "sdss_exchange", routing_key="command." + self.name + ".#")
        self.ch.basic_consume(q, self.on_command, auto_ack=True)
        self.status, self.guide, self.stops, self.frameno, self.ref = IDLE, None, [], 100, None

    def write(self, h, code, body):
        commander, cid = (h or {}).get("commander_id"), (h or {}).get("command_id")
        headers = {"message_code": code, "commander_id": commander, "command_id": cid,
                   "sender": self.name, "internal": False}
        props = pika.BasicProperties(content_type="text/json", correlation_id=cid,
                                     headers=headers, timestamp=int(time.time()))
        key = "reply." + commander if commander else "reply.broadcast"
        self.ch.basic_publish("sdss_exchange", key, json.dumps(body), props)

    def set_status(self, value):
        if value != self.status:
            self.status = value
            labels = ",".join(n for b, n in NAMES.items() if value & b)
            self.write(None, "d", {"status": "0x%x" % value, "status_labels": labels})

    def on_command(self, _ch, _method, props, body):
        h = props.headers or {}
        words = shlex.split(json.loads(body)["command_string"])
        self.write(h, ">", {})
        cmd, rest = words[0], words[1:]
        if cmd == "get-command-model":
            self.write(h, ":", {"command_model": {"name": "lvmguider", "commands": LVMGUIDER}})
        elif cmd == "version":
            self.write(h, ":", {"version": "0.8.2a1"})
        elif cmd == "status":
            self.write(h, ":", {"status": "0x%x" % self.status, "status_labels": ""})
        elif cmd == "focus-info":
            ref = self.ref or {"focus": None, "fwhm": None, "temperature": None, "timestamp": None}
            self.write(h, "i", {"reference_focus": ref})
            self.write(h, "i", {"current_focus": {"focus": 40.0, "temperature": 10.0,
                                                  "delta_temperature": None,
                                                  "timestamp": now_iso()}})
            self.write(h, ":", {})
        elif cmd == "focus":
            self.ref = {"focus": 40.0, "fwhm": 1.5, "temperature": 10.0, "timestamp": now_iso()}
            self.write(h, "i", {"best_focus": {"focus": 40.0, "fwhm": 1.5, "r2": 0.97}})
            self.write(h, ":", {})
        elif cmd == "guide":
            if self.status != IDLE:
                return self.write(h, ":", {"text": "Guider is not idle. Stop the guide loop."})
            tol = float(rest[rest.index("--guide-tolerance") + 1]) if "--guide-tolerance" in \
                rest else 1.0
            self.guide = {"h": h, "tol": tol, "sep": 20.0, "next": time.time() + 1}
            self.set_status(ACQUIRING | EXPOSING)
        elif cmd == "stop":
            if self.guide is None:
                self.set_status(IDLE)
                return self.write(h, ":", {"text": "Guider is not active."})
            self.stops.append(h)
        elif cmd in ("corrections", "set-pixel", "reset-pixel") and self.guide is None:
            self.write(h, "f", {"error": "Guider is not active."})
        elif cmd in ("corrections", "set-pixel", "reset-pixel", "adjust-focus", "expose"):
            self.write(h, ":", {})
        else:
            self.write(h, "f", {"error": "Command %r does not exist or cannot be parsed." % cmd})

    def tick(self):
        g = self.guide
        if g is None or time.time() < g["next"]:
            return
        if self.stops:  # the loop ends first, then the guide and the stops finish
            self.guide = None
            self.set_status(IDLE)
            self.write(g["h"], ":", {"text": "The guide loop has finished."})
            for h in self.stops:
                self.write(h, ":", {"text": "Guider has been stopped."})
            self.stops = []
            return
        self.frameno += 1
        g["sep"] = max(0.3, g["sep"] / 3)
        self.write(g["h"], "i", {"frame": {"seqno": self.frameno, "filenames": [],
                                           "flavour": "object", "n_sources": 20,
                                           "focus_position": 40.0, "fwhm": 1.5}})
        self.write(g["h"], "i", {"measured_pointing": {
            "frameno": self.frameno, "ra": 0.0, "dec": 0.0, "radec_offset": [g["sep"], 0.0],
            "motax_offset": [g["sep"], 0.0], "separation": g["sep"], "pa": 0.0,
            "pa_offset": 0.0, "zero_point": 0.0,
            "mode": "guide" if self.status & GUIDING else "acquisition"}})
        if g["sep"] < g["tol"]:
            self.set_status(GUIDING | EXPOSING)
        g["next"] = time.time() + 1

    def run(self, lifetime):
        end = time.time() + lifetime
        while time.time() < end:
            self.conn.process_data_events(time_limit=0.1)
            self.tick()


if __name__ == "__main__":
    Guider(sys.argv[1], sys.argv[2]).run(float(sys.argv[3]) if len(sys.argv) > 3 else 3600)
