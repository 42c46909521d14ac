#!/usr/bin/python3
"""The measuring half of bench/array_rabbitmq.sh: guide every telescope of an array, then count.

  array_rabbitmq.py --broker URL --targets targets.json --supervisor PID --window S --sims K

Sends `guide RA DEC 0 --slew` to each lvm.<name>.guider (targets.json from `lvmagp demo --array N
--write-array`), waits until every guider has published a measured guide frame (at most 600 s),
then measures over --window seconds: per guider, the guide frames (measured_pointing in guide
mode) and the measured ones; the CPU (utime + stime) of every process under the supervisor.
Prints one JSON object: frame interval per guider (window / frames; median, p90, max), measured
fraction, CPU seconds per guide frame over the whole run (simulators, guiders, supervisor), the
broker's CPU apart (--broker-pid), and the guiders that never guided or whose guide ended.
"""
import argparse
import json
import os
import statistics
import sys
import time
import uuid

import pika

TICK = os.sysconf("SC_CLK_TCK")


def descendants(pid):
    """pid and every process below it, from /proc."""
    children = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open("/proc/%s/stat" % d) as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(d))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo.extend(children.get(p, []))
    return out


def cpu_s(pids):
    total = 0.0
    for p in pids:
        try:
            with open("/proc/%d/stat" % p) as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / TICK
        except (OSError, ValueError, IndexError):
            pass
    return total


def percentile(values, q):
    v = sorted(values)
    if not v:
        return None
    k = (len(v) - 1) * q
    lo = int(k)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--broker", required=True)
    ap.add_argument("--targets", required=True)
    ap.add_argument("--supervisor", type=int, required=True)
    ap.add_argument("--window", type=float, default=120.0)
    ap.add_argument("--sims", type=int, default=2)
    ap.add_argument("--broker-pid", type=int, default=0,
                    help="the broker's process (its tree's CPU is reported apart)")
    args = ap.parse_args()
    targets = json.load(open(args.targets))
    guiders = {"lvm.%s.guider" % t["name"]: t for t in targets}
    frames = {g: 0 for g in guiders}
    measured = {g: 0 for g in guiders}

    conn = None
    t0 = time.time()
    while conn is None:
        try:
            conn = pika.BlockingConnection(pika.URLParameters(args.broker))
        except pika.exceptions.AMQPError:
            if time.time() - t0 > 60:
                print(json.dumps({"error": "no broker"}))
                return 1
            time.sleep(0.5)
    ch = conn.channel()
    ch.exchange_declare("sdss_exchange", exchange_type="topic", durable=False, auto_delete=True)
    q = "array_bench_%s" % uuid.uuid4().hex[:8]
    ch.queue_declare(q, exclusive=True, auto_delete=True)
    ch.queue_bind(q, "sdss_exchange", routing_key="reply.#")
    answered = set()
    guide_ended = {}  # guider -> its guide's final reply (an early end is a failure)

    def on_message(_ch, _m, props, body):
        h = props.headers or {}
        sender = h.get("sender")
        if sender not in guiders:
            return
        if h.get("message_code") in (":", "f") and props.correlation_id == "ping-" + sender:
            answered.add(sender)
        try:
            b = json.loads(body)
        except ValueError:
            return
        if h.get("message_code") in (":", "f", "!") and props.correlation_id == "guide-" + sender:
            guide_ended[sender] = "%s %s" % (h.get("message_code"), json.dumps(b)[:300])
        mp = b.get("measured_pointing")
        if isinstance(mp, dict) and mp.get("mode") == "guide":
            frames[sender] += 1
            measured[sender] += bool(mp.get("measured"))

    ch.basic_consume(q, on_message, auto_ack=True)

    def send(actor, string, cid):
        props = pika.BasicProperties(content_type="text/json", correlation_id=cid, reply_to=q,
                                     headers={"command_id": cid,
                                              "commander_id": "array_bench." + actor})
        ch.basic_publish("sdss_exchange", "command." + actor,
                         json.dumps({"command_string": string}), props)

    # Every guider up (a ping answered), then every guide sent.
    while len(answered) < len(guiders) and time.time() - t0 < 300:
        for g in guiders:
            if g not in answered:
                send(g, "ping", "ping-" + g)
        conn.process_data_events(time_limit=2.0)
    up = time.time() - t0
    for g, t in guiders.items():
        send(g, "guide %.6f %.6f 0 --slew" % (t["ra"], t["dec"]), "guide-" + g)
    t1 = time.time()
    while any(m == 0 and g not in guide_ended for g, m in measured.items()) and \
            time.time() - t1 < 600:
        conn.process_data_events(time_limit=1.0)
    guiding_after = time.time() - t1
    never = sorted(g for g, m in measured.items() if m == 0)
    f0, m0 = dict(frames), dict(measured)
    pids = descendants(args.supervisor)
    bpids = descendants(args.broker_pid) if args.broker_pid else []
    c0, b0, w0 = cpu_s(pids), cpu_s(bpids), time.time()
    while time.time() - w0 < args.window:
        conn.process_data_events(time_limit=1.0)
    window = time.time() - w0
    pids = descendants(args.supervisor)
    cpu = cpu_s(pids) - c0
    bcpu = cpu_s(bpids) - b0
    n_frames = {g: frames[g] - f0[g] for g in guiders}
    n_measured = {g: measured[g] - m0[g] for g in guiders}
    intervals = [window / n for n in n_frames.values() if n > 0]
    total = sum(n_frames.values())
    out = {
        "telescopes": len(guiders),
        "sims": args.sims,
        "window_s": round(window, 1),
        "all_up_after_s": round(up, 1),
        "all_guiding_after_s": round(guiding_after, 1),
        "never_guided": never,
        "guides_ended": guide_ended,
        "frame_interval_s": {
            "median": round(statistics.median(intervals), 2) if intervals else None,
            "p90": round(percentile(intervals, 0.9), 2) if intervals else None,
            "max": round(max(intervals), 2) if intervals else None},
        "frames": total,
        "measured_fraction": round(sum(n_measured.values()) / total, 3) if total else None,
        "cpu_s": round(cpu, 1),
        "cores_busy": round(cpu / window, 2),
        "cpu_ms_per_frame": round(1000 * cpu / total, 1) if total else None,
        "processes": len(pids),
        "broker_cpu_s": round(bcpu, 1),
        "broker_cores_busy": round(bcpu / window, 2),
    }
    print(json.dumps(out))
    return 0 if not never and total else 1


if __name__ == "__main__":
    sys.exit(main())
