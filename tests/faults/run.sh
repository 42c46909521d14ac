#!/bin/bash
# tests/faults/run.sh LVMAGP [FAULTS.yaml]: guiding through injected faults under `lvmagp run`.
# Starts a private RabbitMQ node (tests/support/rabbitmq.sh) and `lvmagp run` on a deployment of
# one simulated telescope (sci: `lvmagp sim`, world lco, real time) and its guider, with
# broker_control pointing at that node, and --faults (default: a guider pause, frames that cannot
# be written, a broker restart and a guider crash, one after another once guiding has begun).
# drive.py guides through them as an overseer would and prints, per fault, the seconds from its
# end to the next guide correction; exit 1 when one was never followed by a correction. Exit 77
# (CTest's skip) when rabbitmq-server or python3-pika is missing. FAULTS_LOG_DIR keeps the logs.
set -u
LVMAGP=$(readlink -f "$1")
HERE=$(dirname "$(readlink -f "$0")")
RMQ=$HERE/../support/rabbitmq.sh
if ! "$RMQ" available || ! /usr/bin/python3 -c "import pika" 2>/dev/null; then
  echo "SKIP: rabbitmq-server, epmd or python3-pika is not installed"
  exit 77
fi
WORK=$(mktemp -d /tmp/lvmagp-faults.XXXXXX)
RUN_PID=
cleanup() {
  [ -n "$RUN_PID" ] && kill -TERM "$RUN_PID" 2>/dev/null && wait "$RUN_PID" 2>/dev/null
  "$RMQ" stop "$WORK/broker" >/dev/null 2>&1
  "$RMQ" stop-epmd "$WORK/broker" >/dev/null 2>&1
  if [ -n "${FAULTS_LOG_DIR:-}" ]; then
    mkdir -p "$FAULTS_LOG_DIR" && cp -r "$WORK"/logs "$WORK"/*.json "$WORK"/*.yaml "$FAULTS_LOG_DIR"/
  fi
  rm -rf "$WORK"
}
trap cleanup EXIT
trap 'exit 130' INT TERM
read -r AMQP DIST EPMD < <("$RMQ" free-ports)
"$RMQ" start "$WORK/broker" "$AMQP" "$DIST" "$EPMD" $$ || exit 1
URL=amqp://guest:guest@127.0.0.1:$AMQP/
# A field half an hour east of the meridian at Dec -25 and the simulated sky's survey around it.
mapfile -t CONES < <(/usr/bin/python3 "$HERE/../gort/gort_drive.py" --print-cones)
FIELD=${CONES[0]%,*}
"$LVMAGP" catalog simulate --cone "${CONES[0]}" -o "$WORK/sky.fits" > "$WORK/catalog.log" 2>&1 ||
  { echo "lvmagp catalog simulate failed:"; cat "$WORK/catalog.log"; exit 1; }
cat > "$WORK/deploy.yaml" <<EOF
broker: $URL
log_dir: $WORK/logs
restart: {initial_s: 1, max_s: 8, factor: 2, reset_after_s: 60, give_up_after: 3}
broker_control:
  stop: ['$RMQ', stop, '$WORK/broker']
  start: ['$RMQ', start, '$WORK/broker', '$AMQP', '$DIST', '$EPMD', '$$']
processes:
  - {kind: sim, telescopes: [sci], speed: 1, world: lco, seed: 3, data_dir: '$WORK/agcam'}
  - {kind: guider, telescope: sci, args: [--catalog, '$WORK/sky.fits']}
EOF
if [ -n "${2:-}" ]; then
  cp "$2" "$WORK/faults.yaml"
else
  cat > "$WORK/faults.yaml" <<'EOF'
- {at_s: 120, kind: guider-pause, target: sci, duration_s: 15}
- {at_s: 165, kind: disk-full, target: sci, duration_s: 15}
- {at_s: 210, kind: broker-restart, target: broker, duration_s: 5}
- {at_s: 260, kind: actor-crash, target: lvm.sci.guider, duration_s: 3}
EOF
fi
"$LVMAGP" run "$WORK/deploy.yaml" --faults "$WORK/faults.yaml" --report "$WORK/report.json" \
  > "$WORK/run.log" 2>&1 &
RUN_PID=$!
/usr/bin/python3 "$HERE/drive.py" --broker "$URL" --field "$FIELD" --report "$WORK/report.json" \
  --limit 600 | tee "$WORK/drive.json"
status=${PIPESTATUS[0]}
echo "--- lvmagp run"
cat "$WORK/run.log"
if [ "$status" != 0 ]; then
  echo "--- guider log (tail)"
  tail -40 "$WORK/logs/lvm.sci.guider.log"
fi
exit "$status"
