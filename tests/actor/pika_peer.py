#!/usr/bin/python3
"""An independent AMQP peer (Debian python3-pika) for the wire-format tests of AmqpTransport.

  pika_peer.py URL consume BINDING_KEY TIMEOUT_S
      Declares sdss_exchange with CLU's flags (topic, durable=False, auto_delete=True), an
      exclusive queue bound to BINDING_KEY, prints READY, waits for one message and prints one
      JSON line: routing_key, exchange, properties, body, and every header with the AMQP
      field-type letter pika read off the wire ('S', 't', 'V', 'l', 'd', 'F', ...).
  pika_peer.py URL publish ROUTING_KEY
      Publishes a CLU-style command (mandatory, publisher confirms) with headers of every kind
      pika writes: str 'S', bool 't', None 'V', small int 'I', big int 'l', dict 'F', bytes 'x';
      prints ROUTED or UNROUTABLE.
Exit status 0 on success, 3 on time-out.
"""
import json
import struct
import sys

import pika
import pika.data as pdata

KINDS = []  # one {key: kind} per decoded table, innermost first


def _decode_table(encoded, offset):
    result, kinds = {}, {}
    size = struct.unpack_from(">I", encoded, offset)[0]
    offset += 4
    limit = offset + size
    while offset < limit:
        key, offset = pdata.decode_short_string(encoded, offset)
        start = offset
        value, offset = pdata.decode_value(encoded, offset)
        # The type letter and the value's raw bytes (after the letter), as on the wire.
        kinds[key] = (encoded[start:start + 1].decode(), encoded[start + 1:offset].hex())
        result[key] = value
    KINDS.append(kinds)
    return result, offset


pdata.decode_table = _decode_table  # pika.spec and nested tables call it through the module


def jsonable(v):
    if isinstance(v, bytes):
        return {"bytes": v.decode("latin-1")}
    if isinstance(v, dict):
        return {k: jsonable(x) for k, x in v.items()}
    if isinstance(v, list):
        return [jsonable(x) for x in v]
    return v


def channel_for(url):
    conn = pika.BlockingConnection(pika.URLParameters(url))
    ch = conn.channel()
    ch.exchange_declare("sdss_exchange", exchange_type="topic", durable=False, auto_delete=True)
    return conn, ch


def consume(url, key, timeout_s):
    conn, ch = channel_for(url)
    q = ch.queue_declare("pika_peer_consumer", exclusive=True).method.queue
    ch.queue_bind(q, "sdss_exchange", routing_key=key)
    print("READY", flush=True)
    for method, props, body in ch.consume(q, auto_ack=True, inactivity_timeout=timeout_s):
        if method is None:
            print("TIMEOUT", flush=True)
            return 3
        kinds = KINDS[-1] if props.headers is not None else {}
        # Note: pika 1.2 decodes 'd' through long() (2.75 -> 2) and 'l' as unsigned; the raw
        # bytes printed next to each value are the independent truth.
        out = {
            "routing_key": method.routing_key,
            "exchange": method.exchange,
            "content_type": props.content_type,
            "correlation_id": props.correlation_id,
            "reply_to": props.reply_to,
            "message_id": props.message_id,
            "timestamp": props.timestamp,
            "headers": [[k, kinds.get(k, ("?", ""))[0], jsonable(v), kinds.get(k, ("?", ""))[1]]
                        for k, v in (props.headers or {}).items()],
            "body": body.decode("utf-8", "replace"),
        }
        print(json.dumps(out), flush=True)
        break
    conn.close()
    return 0


def publish(url, key):
    conn, ch = channel_for(url)
    ch.confirm_delivery()
    props = pika.BasicProperties(
        content_type="text/json", correlation_id="4b2f-cid", reply_to="pika.client_replies",
        headers={"command_id": "4b2f-cid", "commander_id": "pika.client.lvm.test",
                 "internal": False, "write_to_log": True, "nothing": None, "small": 7,
                 "big": 2 ** 40, "neg": -5, "nested": {"a": "b", "t": True}, "raw": b"\x01\x02"})
    try:
        ch.basic_publish("sdss_exchange", key, b'{"command_string": "ping"}', props, mandatory=True)
        print("ROUTED", flush=True)
    except pika.exceptions.UnroutableError:
        print("UNROUTABLE", flush=True)
    conn.close()
    return 0


if __name__ == "__main__":
    url, mode = sys.argv[1], sys.argv[2]
    if mode == "consume":
        sys.exit(consume(url, sys.argv[3], float(sys.argv[4])))
    if mode == "publish":
        sys.exit(publish(url, sys.argv[3]))
    sys.exit(2)
