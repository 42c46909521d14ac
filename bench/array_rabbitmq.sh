#!/bin/bash
# bench/array_rabbitmq.sh N [SIMS] [WINDOW_S]: N telescopes of the sci kind guided in real time
# over RabbitMQ, one process per guider, under `lvmagp run` (docs/performance.md, "Scale").
# A private RabbitMQ node (tests/support/rabbitmq.sh); `lvmagp demo --array N --write-array` for
# the array's observatory YAML and targets (every other one on a Galactic-plane field, as
# `demo --array`); each guider's catalog, the simulated sky's survey around its target
# (`lvmagp catalog simulate`); SIMS `lvmagp sim` processes (default 2, one per core) sharing the
# telescopes; N `lvmagp actor guider`. array_rabbitmq.py sends each guider `guide RA DEC --slew`,
# waits until they guide and measures, over WINDOW_S (default 120) seconds: each guider's guide
# frames and their interval, and the CPU of every process of the run. Prints one JSON object.
# Run from anywhere, after `make build`; LVMAGP overrides the binary (default build/dev).
set -u
N=${1:?usage: array_rabbitmq.sh N [SIMS] [WINDOW_S]}
SIMS=${2:-2}
WINDOW=${3:-120}
HERE=$(dirname "$(readlink -f "$0")")
LVMAGP=$(readlink -f "${LVMAGP:-$HERE/../build/dev/apps/lvmagp}")
RMQ=$HERE/../tests/support/rabbitmq.sh
"$RMQ" available || { echo "rabbitmq-server is not installed"; exit 2; }
WORK=$(mktemp -d /tmp/lvmagp-array.XXXXXX)
RUN_PID=
cleanup() {
  [ -n "$RUN_PID" ] && kill -TERM "$RUN_PID" 2>/dev/null && wait "$RUN_PID" 2>/dev/null
  "$RMQ" stop "$WORK/broker" >/dev/null 2>&1
  "$RMQ" stop-epmd "$WORK/broker" >/dev/null 2>&1
  [ -n "${ARRAY_KEEP:-}" ] || rm -rf "$WORK"
}
trap cleanup EXIT
trap 'exit 130' INT TERM
read -r AMQP DIST EPMD < <("$RMQ" free-ports)
"$RMQ" start "$WORK/broker" "$AMQP" "$DIST" "$EPMD" $$ >/dev/null || exit 1
URL=amqp://guest:guest@127.0.0.1:$AMQP/
"$LVMAGP" demo --array "$N" --write-array "$WORK" --start "$(date -u +%Y-%m-%dT%H:%M:%SZ)" \
  > /dev/null || exit 1
mapfile -t TARGETS < <(/usr/bin/python3 -c '
import json, sys
for t in json.load(open(sys.argv[1])):
    print(t["name"], "%.6f,%.6f" % (t["ra"], t["dec"]))' "$WORK/targets.json")
# The catalogs, two at a time.
for t in "${TARGETS[@]}"; do
  read -r name cone <<< "$t"
  "$LVMAGP" catalog simulate --cone "$cone,1.5" -o "$WORK/$name.fits" > /dev/null 2>&1 &
  while [ "$(jobs -rp | wc -l)" -ge 2 ]; do wait -n; done
done
wait
{
  echo "broker: $URL"
  echo "config: $WORK/array.yaml"
  echo "log_dir: $WORK/logs"
  echo "processes:"
  for ((s = 0; s < SIMS; s++)); do
    tels=()
    for ((i = s; i < N; i += SIMS)); do tels+=("${TARGETS[$i]%% *}"); done
    [ ${#tels[@]} -gt 0 ] || continue
    echo "  - {kind: sim, telescopes: [$(IFS=,; echo "${tels[*]}")], speed: 1, world: lco, seed: 1, data_dir: '$WORK/agcam'}"
  done
  for t in "${TARGETS[@]}"; do
    name=${t%% *}
    echo "  - {kind: guider, telescope: $name, args: [--catalog, '$WORK/$name.fits']}"
  done
} > "$WORK/deploy.yaml"
"$LVMAGP" run "$WORK/deploy.yaml" > "$WORK/run.log" 2>&1 &
RUN_PID=$!
/usr/bin/python3 "$HERE/array_rabbitmq.py" --broker "$URL" --targets "$WORK/targets.json" \
  --supervisor "$RUN_PID" --window "$WINDOW" --sims "$SIMS" \
  --broker-pid "$(cat "$WORK/broker/server.pid")"
