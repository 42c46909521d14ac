#!/bin/bash
# tests/indi_sequence/run.sh LVMAGP: the guider's whole sequence on INDI's simulators, end to end.
# A private RabbitMQ node (tests/support/rabbitmq.sh); indiserver with INDI's telescope, CCD,
# focuser and rotator simulators, the CCD simulator drawing its stars through scripts/gsc (the
# simulated sky, as `lvmagp catalog cone` lists it); lvm.ind.pwi, .foc, .km and .agcam as
# `lvmagp actor KIND --driver indi`; `lvmagp actor guider --telescope ind` with indi.yaml; then
# drive.py sends focus, guide --slew and stop as an operator would and checks them against the
# simulators' own truth (the focus they were given, the pointing in each frame's header).
# Exit 77 (CTest's skip) without indiserver, rabbitmq-server or python3 with astropy.
# Logs are kept in $INDI_SEQUENCE_LOG_DIR if set.
set -u
LVMAGP=$(readlink -f "$1")
HERE=$(dirname "$(readlink -f "$0")")
ROOT=$(readlink -f "$HERE/../..")
RMQ=$ROOT/tests/support/rabbitmq.sh
if [ ! -x /usr/bin/indiserver ] || [ ! -x /usr/bin/indi_simulator_ccd ] || ! "$RMQ" available ||
   ! /usr/bin/python3 -c "import astropy.io.fits" 2>/dev/null; then
  echo "SKIP: indi-bin, rabbitmq-server or python3-astropy is not installed"
  exit 77
fi
WORK=$(mktemp -d /tmp/lvmagp-indi-seq.XXXXXX)
PIDS=()
cleanup() {
  [ -n "${INDI_PID:-}" ] && kill -- -"$INDI_PID" 2>/dev/null
  for pid in "${PIDS[@]}"; do kill "$pid" 2>/dev/null; done
  for pid in "${PIDS[@]}"; do wait "$pid" 2>/dev/null; done
  "$RMQ" stop "$WORK/broker" >/dev/null 2>&1
  if [ -n "${INDI_SEQUENCE_LOG_DIR:-}" ]; then
    mkdir -p "$INDI_SEQUENCE_LOG_DIR" && cp "$WORK"/*.log "$INDI_SEQUENCE_LOG_DIR"/
  fi
  rm -rf "$WORK"
}
trap cleanup EXIT
trap 'exit 130' INT TERM
read -r AMQP DIST EPMD INDI < <(/usr/bin/python3 -c '
import socket
socks = [socket.socket() for _ in range(4)]
for s in socks: s.bind(("127.0.0.1", 0))
print(*[s.getsockname()[1] for s in socks])')
"$RMQ" start "$WORK/broker" "$AMQP" "$DIST" "$EPMD" $$ || exit 1
URL=amqp://guest:guest@127.0.0.1:$AMQP/

# indiserver: its own home (the drivers keep settings there) and scripts/ first on its PATH, so
# the CCD simulator's `gsc` is lvmagp's.
mkdir -p "$WORK/home"
# In a session of its own, so the cleanup ends its drivers (and their gsc) with it.
setsid env HOME="$WORK/home" PATH="$ROOT/scripts:$PATH" LVMAGP="$LVMAGP" \
  /usr/bin/indiserver -p "$INDI" -u "$WORK/indi.sock" -r 0 \
  indi_simulator_telescope indi_simulator_ccd indi_simulator_focus indi_simulator_rotator \
  > "$WORK/indiserver.log" 2>&1 &
INDI_PID=$!
PIDS+=($INDI_PID)

# The target: an hour east of the meridian at LCO (altitude ~75 deg) now; its sky for the guider.
read -r RA DEC < <(/usr/bin/python3 "$HERE/drive.py" --print-target)
"$LVMAGP" catalog simulate --cone "$RA,$DEC,1.0" -o "$WORK/sky.fits" > "$WORK/catalog.log" 2>&1 ||
  { echo "FAIL: lvmagp catalog simulate"; cat "$WORK/catalog.log"; exit 1; }

INDI_ADDR=127.0.0.1:$INDI
start() {  # start NAME ARGS...: one actor process, its log WORK/NAME.log
  local name=$1; shift
  "$LVMAGP" "$@" --amqp "$URL" > "$WORK/$name.log" 2>&1 &
  PIDS+=($!)
}
start pwi actor pwi --driver indi --telescope ind --indi "$INDI_ADDR" --device "Telescope Simulator" \
  --config "$HERE/indi.yaml"
start foc actor foc --driver indi --telescope ind --indi "$INDI_ADDR" --device "Focuser Simulator"
# The CCD simulator turns its field by 270 deg + the rotator's angle, so north is along +y at 90
# deg; the rotator as believed is 5 deg off that, which the guider's PA corrections take out.
start km actor km --driver indi --telescope ind --indi "$INDI_ADDR" --device "Rotator Simulator" \
  --rotator-zero-deg 85 --rotator-sense 1
start agcam actor agcam --driver indi --telescope ind --indi "$INDI_ADDR" \
  --camera east="CCD Simulator" --data-dir "$WORK/agcam"
start guider actor guider --telescope ind --config "$HERE/indi.yaml" --catalog "$WORK/sky.fits"

if [ -n "${INDI_SEQUENCE_HOLD:-}" ]; then  # for a look by hand: the rig stays up until killed
  echo "URL=$URL INDI_PORT=$INDI RA=$RA DEC=$DEC WORK=$WORK" > "$INDI_SEQUENCE_HOLD"
  sleep 100000 & PIDS+=($!); wait $!
fi
/usr/bin/python3 "$HERE/drive.py" --lvmagp "$LVMAGP" --amqp "$URL" --indi-port "$INDI" \
  --target "$RA" "$DEC" --data-dir "$WORK/agcam"
status=$?
if [ $status -ne 0 ]; then
  for f in "$WORK"/*.log; do echo "--- $(basename "$f") (last 30 lines)"; tail -30 "$f"; done
fi
exit $status
