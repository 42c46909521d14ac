#!/usr/bin/python3
"""An independent CLU client (Debian python3-pika) that checks a C++ actor's wire format.

  pika_clu_client.py URL ACTOR

Sends CLU-style commands to ACTOR exactly as clu's AMQPClient does (routing key command.ACTOR,
body {"command_string": ...}, correlation_id, reply_to, headers command_id/commander_id/internal/
write_to_log as str/bool, mandatory publish) and asserts, for every reply: the routing key
reply.<commander_id>, the header names and their AMQP field types ('S' long string, 't' bool),
correlation_id == command_id header, content_type text/json, a timestamp, and the codes:
  ping            -> '>' {} internal, ':' {"text": "Pong."}
  nan             -> '>', ':' {"value": NaN}   (bare NaN token, as Python's json writes it)
  fly             -> '>', 'w' {"help": [...]}, 'f' "... does not exist or cannot be parsed."
  non-JSON body   -> 'f' "Could not parse the following as a command: ..."
and bad input on the wire, after which the actor must keep serving:
  non-JSON body, no headers  -> a logged drop: no reply at all
  no headers (valid body)    -> '>', ':' on reply.broadcast with void ('V') ids, as CLU
  internal header as string  -> 'f' naming the header and its type
  10 MB command string       -> '>', 'f' "Command string of 10485760 bytes exceeds the limit ..."
  10 MB command, bad header  -> 'f' quoting at most a few hundred bytes of it
  unknown actor              -> the mandatory publish comes back unroutable (basic.return)
  wait abc (not a float)     -> '>', 'w' help, 'f' "Command 'wait abc' does not exist ..."
Prints one line per check and "OK" at the end; exit 1 with the failed assertion otherwise,
3 on time-out.
"""
import json
import math
import struct
import sys
import time
import uuid

import pika
import pika.data as pdata

KINDS = []  # {header: AMQP type letter} per decoded table, as pika read it off the wire


def _decode_table(encoded, offset):
    result, kinds = {}, {}
    size = struct.unpack_from(">I", encoded, offset)[0]
    offset += 4
    limit = offset + size
    while offset < limit:
        key, offset = pdata.decode_short_string(encoded, offset)
        kinds[key] = encoded[offset:offset + 1].decode()
        value, offset = pdata.decode_value(encoded, offset)
        result[key] = value
    KINDS.append(kinds)
    return result, offset


pdata.decode_table = _decode_table

CLIENT = "pytest"


def fail(msg):
    print("FAIL: " + msg, flush=True)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


class Peer:
    def __init__(self, url):
        self.conn = pika.BlockingConnection(pika.URLParameters(url))
        self.ch = self.conn.channel()
        self.ch.exchange_declare("sdss_exchange", exchange_type="topic", durable=False,
                                 auto_delete=True)
        self.ch.confirm_delivery()
        q = CLIENT + "_replies"
        self.ch.queue_declare(q, exclusive=True)
        self.ch.queue_bind(q, "sdss_exchange", routing_key="reply.#")
        self.queue = q

    def send(self, actor, body, command_id, headers=None):
        """Publishes a command as CLU does; `headers` replaces CLU's headers (None: CLU's);
        command_id None sends no correlation id."""
        if headers is None:
            headers = {"command_id": command_id, "commander_id": CLIENT + "." + actor,
                       "internal": False, "write_to_log": True}
        props = pika.BasicProperties(content_type="text/json", correlation_id=command_id,
                                     reply_to=self.queue, headers=headers)
        self.ch.basic_publish("sdss_exchange", "command." + actor, body, props, mandatory=True)

    def replies(self, match, timeout_s=20):
        """Every reply for which match(method, props) holds, up to the first ':' 'f' or '!'.
        `match` may be a correlation id. Also returns the other messages seen meanwhile."""
        if isinstance(match, str):
            cid = match
            match = lambda method, props: props.correlation_id == cid
        out, others = [], []
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            method, props, body = self.ch.basic_get(self.queue, auto_ack=True)
            if method is None:
                self.conn.sleep(0.01)
                continue
            kinds = KINDS[-1] if KINDS else {}
            if not match(method, props):
                others.append((method, props, kinds, body))
                continue
            out.append((method, props, kinds, body))
            if props.headers.get("message_code") in (":", "f", "!"):
                self.others = others
                return out
        print("TIMEOUT waiting for replies", flush=True)
        sys.exit(3)


def check_reply(actor, method, props, kinds, command_id):
    commander = CLIENT + "." + actor
    check(method.routing_key == "reply." + commander,
          "routing key %r, want %r" % (method.routing_key, "reply." + commander))
    check(method.exchange == "sdss_exchange", "exchange %r" % method.exchange)
    h = props.headers
    check(set(h) == {"message_code", "commander_id", "command_id", "sender", "internal"},
          "header names %r" % sorted(h))
    for name in ("message_code", "commander_id", "command_id", "sender"):
        check(kinds.get(name) == "S", "header %s has AMQP type %r, want 'S'" % (name, kinds.get(name)))
    check(kinds.get("internal") == "t", "internal has AMQP type %r, want 't'" % kinds.get("internal"))
    check(h["command_id"] == command_id and props.correlation_id == command_id,
          "command_id %r / correlation_id %r, want %r" % (h["command_id"], props.correlation_id,
                                                         command_id))
    check(h["commander_id"] == commander, "commander_id %r" % h["commander_id"])
    check(h["sender"] == actor, "sender %r" % h["sender"])
    check(props.content_type == "text/json", "content_type %r" % props.content_type)
    check(props.timestamp is not None and abs(props.timestamp - time.time()) < 120,
          "timestamp %r" % props.timestamp)


def run(peer, actor, body):
    cid = str(uuid.uuid4())
    peer.send(actor, body, cid)
    got = peer.replies(cid)
    for method, props, kinds, _ in got:
        check_reply(actor, method, props, kinds, cid)
    return [(p.headers["message_code"], p.headers["internal"], json.loads(b)) for _, p, _, b in got]


def codes(replies):
    return [c for c, _, _ in replies]


def bad_input(peer, actor):
    # A non-JSON body without any ids cannot be answered to anybody: the actor drops it (and
    # logs it). Replies of one actor arrive in order, so any answer to it would come before the
    # ping's.
    peer.send(actor, b"\xff\x00 garbage", None, headers={})
    r = run(peer, actor, json.dumps({"command_string": "ping"}))
    check(codes(r) == [">", ":"], "ping after an id-less garbage body %r" % r)
    stray = [o for o in peer.others if o[1].headers and o[1].headers.get("sender") == actor]
    check(stray == [], "the id-less garbage body was answered: %r" % [o[3][:80] for o in stray])
    print("garbage without ids dropped OK", flush=True)

    # No headers at all but a valid body: CLU answers on reply.broadcast with None (void) ids.
    peer.send(actor, json.dumps({"command_string": "ping"}), None, headers={})
    got = peer.replies(lambda m, p: m.routing_key == "reply.broadcast" and p.headers and
                       p.headers.get("sender") == actor)
    check([p.headers["message_code"] for _, p, _, _ in got] == [">", ":"],
          "headerless ping codes %r" % [p.headers for _, p, _, _ in got])
    for _, p, kinds, _ in got:
        check(kinds.get("commander_id") == "V" and kinds.get("command_id") == "V",
              "headerless ids must be void: %r" % kinds)
        check(p.correlation_id is None, "headerless correlation_id %r" % p.correlation_id)
    print("no headers OK", flush=True)

    # A header of the wrong type: 'f' naming it, with the ids that were readable.
    cid = str(uuid.uuid4())
    peer.send(actor, json.dumps({"command_string": "ping"}), cid,
              headers={"command_id": cid, "commander_id": CLIENT + "." + actor,
                       "internal": "yes", "write_to_log": True})
    got = peer.replies(cid)
    for method, props, kinds, _ in got:
        check_reply(actor, method, props, kinds, cid)
    r = [(p.headers["message_code"], json.loads(b)) for _, p, _, b in got]
    check([c for c, _ in r] == ["f"], "wrong header type codes %r" % r)
    check("header internal has type string, expected bool" in r[0][1]["error"],
          "wrong header type error %r" % r[0][1])
    print("wrong header type OK", flush=True)

    # A 10 MB command: refused with a short 'f', not echoed.
    big = "echo " + "x" * (10 * 1024 * 1024 - 5)
    cid = str(uuid.uuid4())
    peer.send(actor, json.dumps({"command_string": big}), cid)
    got = peer.replies(cid, timeout_s=60)
    r = [(p.headers["message_code"], b) for _, p, _, b in got]
    check([c for c, _ in r] == [">", "f"], "10 MB command codes %r" % [c for c, _ in r])
    check(len(r[1][1]) < 1000, "10 MB command reply has %d bytes" % len(r[1][1]))
    check(json.loads(r[1][1])["error"] ==
          "Command string of 10485760 bytes exceeds the limit of 65536 bytes.",
          "10 MB command error %r" % r[1][1])
    # ... and with a bad header on top (a table for a bool), the decode failure quotes only
    # its start.
    cid = str(uuid.uuid4())
    peer.send(actor, json.dumps({"command_string": big}), cid,
              headers={"command_id": cid, "commander_id": CLIENT + "." + actor,
                       "internal": {"not": "a bool"}})
    got = peer.replies(cid, timeout_s=60)
    r = [(p.headers["message_code"], b) for _, p, _, b in got]
    check([c for c, _ in r] == ["f"], "10 MB bad-header codes %r" % [c for c, _ in r])
    check(len(r[0][1]) < 1000, "10 MB bad-header reply has %d bytes" % len(r[0][1]))
    err = json.loads(r[0][1])["error"]
    check(err.startswith("Could not parse the following as a command: '" + actor + " echo xxx")
          and "... (10485760 bytes)" in err and "expected bool" in err,
          "10 MB bad-header error %r" % err)
    print("10 MB command OK", flush=True)

    # An actor nobody runs: the mandatory publish is returned by the broker.
    try:
        peer.send(actor + ".nobody", json.dumps({"command_string": "ping"}), str(uuid.uuid4()))
        fail("a command to an actor that is not running was routed")
    except pika.exceptions.UnroutableError:
        pass
    print("unknown actor OK", flush=True)

    # A wrong argument type is a usage error, as click's.
    r = run(peer, actor, json.dumps({"command_string": "wait abc"}))
    check(codes(r) == [">", "w", "f"], "wrong argument type codes %r" % r)
    check(any("abc" in line for line in r[1][2]["help"]), "usage help %r" % r[1][2])
    check(r[2][2]["error"] == "Command 'wait abc' does not exist or cannot be parsed.",
          "wrong argument type error %r" % r[2][2])
    print("wrong argument type OK", flush=True)


def main():
    url, actor = sys.argv[1], sys.argv[2]
    peer = Peer(url)

    r = run(peer, actor, json.dumps({"command_string": "ping"}))
    check([c for c, _, _ in r] == [">", ":"], "ping codes %r" % r)
    check(r[0][1] is True and r[0][2] == {}, "'>' must be {} and internal: %r" % (r[0],))
    check(r[1][1] is False and r[1][2] == {"text": "Pong."}, "ping ':' %r" % (r[1],))
    print("ping OK", flush=True)

    r = run(peer, actor, json.dumps({"command_string": "nan"}))
    check([c for c, _, _ in r] == [">", ":"], "nan codes %r" % r)
    check(math.isnan(r[1][2]["value"]), "nan value %r" % r[1][2])
    print("nan OK", flush=True)

    r = run(peer, actor, json.dumps({"command_string": "fly"}))
    check([c for c, _, _ in r] == [">", "w", "f"], "unknown command codes %r" % r)
    check(isinstance(r[1][2]["help"], list), "help lines %r" % r[1][2])
    check(r[2][2]["error"] == "Command 'fly' does not exist or cannot be parsed.",
          "unknown command error %r" % r[2][2])
    print("unknown OK", flush=True)

    r = run(peer, actor, b"this is not json")
    check([c for c, _, _ in r] == ["f"], "non-JSON codes %r" % r)
    check(r[0][2]["error"].startswith("Could not parse the following as a command"),
          "non-JSON error %r" % r[0][2])
    print("non-json OK", flush=True)

    bad_input(peer, actor)

    r = run(peer, actor, json.dumps({"command_string": "ping"}))
    check([c for c, _, _ in r] == [">", ":"], "ping after bad input %r" % r)
    print("OK", flush=True)
    peer.conn.close()


if __name__ == "__main__":
    main()
