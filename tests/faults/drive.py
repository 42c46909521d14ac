#!/usr/bin/python3
"""Guides one telescope through the faults `lvmagp run --faults` injects, over RabbitMQ.

  drive.py --broker URL --telescope sci --field RA,DEC --report REPORT.json [--limit S]

Waits for lvm.TEL.guider to answer ping, sends `guide RA DEC 0 --slew` and listens to every
reply on the exchange, as an overseer does. The connection is made again whenever it drops (a
broker restart). When the guide ends or is lost (its guider crashed: no final reply will come),
the guide is sent again once the guider answers, as lvmgort would (without --slew: the mount
still points at the field). The supervisor's report
(REPORT.json, rewritten as the faults go) says when each fault began and ended. Per fault, and
per device fault given to the simulator, the driver measures `resumed_after_s`: from the fault's
end to the first guide correction of a measured frame (a `correction_applied` after a
`measured_pointing` with `measured` true), the definition of docs/faults.md. It stops the guide
once every fault has ended and resumed or --limit seconds have passed, prints one JSON object
and exits 1 when a fault was never followed by a guide correction, or no guide ran.
"""
import argparse
import json
import sys
import time
import uuid

import pika


class Bus:
    """A CLU client that connects again whenever the connection drops."""

    def __init__(self, url, name, on_reply):
        self.url, self.name, self.on_reply = url, name, on_reply
        self.conn = self.ch = None
        self.pending = {}  # command id -> [code or None, replies]
        self.reconnects = -1

    def _connect(self):
        while True:
            try:
                self.conn = pika.BlockingConnection(pika.URLParameters(self.url))
                self.ch = self.conn.channel()
                self.ch.exchange_declare("sdss_exchange", exchange_type="topic", durable=False,
                                         auto_delete=True)
                q = "%s_%s_replies" % (self.name, uuid.uuid4().hex[:8])
                self.ch.queue_declare(q, exclusive=True, auto_delete=True)
                self.ch.queue_bind(q, "sdss_exchange", routing_key="reply.#")
                self.ch.basic_consume(q, self._message, auto_ack=True)
                self.queue = q
                self.reconnects += 1
                return
            except pika.exceptions.AMQPError:
                time.sleep(0.5)

    def _message(self, _ch, _method, props, body):
        h = props.headers or {}
        try:
            body = json.loads(body) if body else {}
        except ValueError:
            body = {}
        code = h.get("message_code")
        self.on_reply(h.get("sender"), code, body)
        cmd = self.pending.get(props.correlation_id)
        if cmd is not None:
            cmd[1].append(body)
            if code in (":", "f", "!"):
                cmd[0] = code

    def send(self, actor, string):
        if self.conn is None:
            self._connect()
        cid = str(uuid.uuid4())
        self.pending[cid] = [None, []]
        props = pika.BasicProperties(
            content_type="text/json", correlation_id=cid, reply_to=self.queue,
            headers={"command_id": cid, "commander_id": "%s.%s" % (self.name, actor),
                     "internal": False, "write_to_log": True})
        try:
            self.ch.basic_publish("sdss_exchange", "command." + actor,
                                  json.dumps({"command_string": string}), props)
        except pika.exceptions.AMQPError:
            self.conn = None
        return cid

    def pump(self, seconds):
        end = time.time() + seconds
        while time.time() < end:
            if self.conn is None:
                self._connect()
            try:
                self.conn.process_data_events(time_limit=max(0.0, min(0.1, end - time.time())))
            except pika.exceptions.AMQPError:
                self.conn = None  # the broker went away: connect again on the next pump
                time.sleep(0.2)

    def call(self, actor, string, timeout):
        cid = self.send(actor, string)
        end = time.time() + timeout
        while self.pending[cid][0] is None and time.time() < end:
            self.pump(0.1)
        return self.pending.pop(cid)[0]


def read_report(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--broker", required=True)
    ap.add_argument("--telescope", default="sci")
    ap.add_argument("--field", required=True, help="RA,DEC deg")
    ap.add_argument("--report", required=True)
    ap.add_argument("--limit", type=float, default=600.0)
    args = ap.parse_args()
    tel, guider = args.telescope, "lvm.%s.guider" % args.telescope
    ra, dec = map(float, args.field.split(","))
    corrections = []  # unix times of the guide corrections of measured frames
    state = {"measured": False, "frames": 0, "measured_frames": 0}

    def on_reply(sender, _code, body):
        if sender != guider:
            return
        mp = body.get("measured_pointing")
        if isinstance(mp, dict) and mp.get("mode") == "guide":
            state["frames"] += 1
            state["measured"] = bool(mp.get("measured"))
            state["measured_frames"] += state["measured"]
        if "correction_applied" in body and state["measured"]:
            corrections.append(time.time())
            state["measured"] = False

    bus = Bus(args.broker, "faults_drive_" + tel, on_reply)
    t0 = time.time()
    while bus.call(guider, "ping", 5) != ":":
        if time.time() - t0 > 120:
            print(json.dumps({"error": "%s does not answer ping" % guider}))
            return 1
        bus.pump(1)
    guide = "guide %.6f %.6f 0" % (ra, dec)
    cid, guides = bus.send(guider, guide + " --slew"), 1
    restarts_seen = 0
    while time.time() - t0 < args.limit:
        bus.pump(1)
        report = read_report(args.report) or {}
        faults = report.get("faults", [])
        # A guide lost with its guider (restarted since) or ended: sent again once it answers.
        restarted = sum(1 for f in faults if f.get("kind") == "actor-crash" and
                        f.get("target") == guider and f.get("restarted_after_s") is not None)
        if bus.pending.get(cid, [None])[0] is not None or restarted > restarts_seen:
            if bus.call(guider, "ping", 3) == ":":
                restarts_seen = restarted
                bus.pending.pop(cid, None)
                cid, guides = bus.send(guider, guide), guides + 1
        start = report.get("start_unix_s")
        every = faults + report.get("device_faults", [])
        if start is None or not every:
            continue
        ended = [start + f["at_s"] + f["duration_s"] for f in every]
        if all(any(c > e for c in corrections) for e in ended) and \
                all(f.get("done") for f in faults):
            break
    bus.call(guider, "stop", 60)
    report = read_report(args.report) or {}
    start = report.get("start_unix_s", t0)
    out, failed = [], 0
    for f in report.get("faults", []) + report.get("device_faults", []):
        end = start + f["at_s"] + f["duration_s"]
        after = [c - end for c in corrections if c > end]
        resumed = round(after[0], 1) if after else None
        failed += resumed is None
        out.append({"kind": f["kind"], "target": f["target"], "at_s": f["at_s"],
                    "duration_s": f["duration_s"], "resumed_after_s": resumed})
    summary = {"telescope": tel, "guides_sent": guides, "frames": state["frames"],
               "measured_frames": state["measured_frames"], "corrections": len(corrections),
               "reconnects": bus.reconnects, "faults": out}
    print(json.dumps(summary))
    return 1 if failed or not corrections else 0


if __name__ == "__main__":
    sys.exit(main())
