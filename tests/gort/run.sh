#!/bin/bash
# tests/gort/run.sh LVMAGP [TELESCOPES]: lvmgort's calls against lvmagp's actors, end to end.
# Starts a private RabbitMQ node (tests/support/rabbitmq.sh), `lvmagp sim --amqp URL --speed 1
# --world lco` (LCO's K-mirror speeds, the instrument as built off the believed one)
# and one `lvmagp actor guider --telescope T --amqp URL` per telescope (when that subcommand
# exists), runs gort_drive.py against them and tears everything down on exit. Exit 77 (CTest's
# skip) when rabbitmq-server or python3-pika is missing. Logs are kept in $GORT_LOG_DIR if set;
# GORT_FAKE_GUIDER=1 runs fake_lvmguider.py in place of the guiders (to check the driver).
set -u
LVMAGP=$(readlink -f "$1")
TELESCOPES=${2:-sci,skye,skyw,spec}
HERE=$(dirname "$(readlink -f "$0")")
RMQ=$HERE/../support/rabbitmq.sh
if ! "$RMQ" available || ! /usr/bin/python3 -c "import pika" 2>/dev/null; then
  echo "SKIP: rabbitmq-server, epmd or python3-pika is not installed (tests/support/rabbitmq.sh available failed)"
  exit 77
fi
WORK=$(mktemp -d /tmp/lvmagp-gort.XXXXXX)
PIDS=()
cleanup() {
  for pid in "${PIDS[@]}"; do kill "$pid" 2>/dev/null; done
  for pid in "${PIDS[@]}"; do wait "$pid" 2>/dev/null; done
  "$RMQ" stop "$WORK/broker" >/dev/null 2>&1
  if [ -n "${GORT_LOG_DIR:-}" ]; then mkdir -p "$GORT_LOG_DIR" && cp "$WORK"/*.log "$GORT_LOG_DIR"/; fi
  rm -rf "$WORK"
}
trap cleanup EXIT
trap 'exit 130' INT TERM
read -r AMQP DIST EPMD < <("$RMQ" free-ports)
"$RMQ" start "$WORK/broker" "$AMQP" "$DIST" "$EPMD" $$ || exit 1
URL=amqp://guest:guest@127.0.0.1:$AMQP/
"$LVMAGP" sim --amqp "$URL" --speed 1 --world lco --telescopes "$TELESCOPES" --data-dir "$WORK/agcam" \
  > "$WORK/sim.log" 2>&1 &
PIDS+=($!)
# The guiders solve against the simulated sky's own survey around the field and the zenith.
mapfile -t CONES < <(/usr/bin/python3 "$HERE/gort_drive.py" --print-cones)
FIELD=${CONES[0]%,*}
if [ -n "${GORT_FAKE_GUIDER:-}" ]; then  # the driver's own check: lvmguider-like stand-ins
  for t in ${TELESCOPES//,/ }; do
    /usr/bin/python3 "$HERE/fake_lvmguider.py" "$URL" "$t" > "$WORK/guider-$t.log" 2>&1 &
    PIDS+=($!)
  done
elif "$LVMAGP" actor guider --help > /dev/null 2>&1; then
  CATALOG=()
  if "$LVMAGP" catalog simulate --cone "${CONES[0]}" --cone "${CONES[1]}" \
       -o "$WORK/sky.fits" > "$WORK/catalog.log" 2>&1; then
    CATALOG=(--catalog "$WORK/sky.fits")
  else
    echo "note: lvmagp catalog simulate failed (see catalog.log): guiders use their default catalogs"
  fi
  for t in ${TELESCOPES//,/ }; do
    "$LVMAGP" actor guider --telescope "$t" --amqp "$URL" "${CATALOG[@]}" \
      --products-dir "$WORK/guider" ${GORT_GUIDER_ARGS:-} \
      > "$WORK/guider-$t.log" 2>&1 &
    PIDS+=($!)
  done
else
  echo "note: this lvmagp has no 'actor guider': the guider steps will fail"
fi
/usr/bin/python3 "$HERE/gort_drive.py" --broker "$URL" --telescopes "$TELESCOPES" --field "$FIELD"
status=$?
if [ -z "${GORT_FAKE_GUIDER:-}" ] && [ -d "$WORK/guider" ]; then
  # lvmguider's products of the guide: a guider frame per iteration naming its agcam files, whose
  # PROC HDU the guider updated with its solution.
  /usr/bin/python3 - "$WORK/guider" <<'PY' || status=1
import glob, sys
from astropy.io import fits
frames = sorted(glob.glob(sys.argv[1] + "/lvm.*.guider_*.fits"))
if not frames:
    sys.exit("FAIL products: no lvm.<tel>.guider_<seqno>.fits written")
solved = 0
for path in frames:
    row = fits.getdata(path, "GUIDERDATA")[0]
    for name in ("file_east", "file_west"):
        agcam = str(row[name]).strip()
        if agcam and fits.getheader(agcam, "PROC").get("SOLVED"):
            solved += 1
if solved == 0:
    sys.exit(f"FAIL products: no agcam frame's PROC HDU says SOLVED ({len(frames)} guider frames)")
print(f"PASS products: {len(frames)} guider frames, {solved} agcam frames with the guider's PROC")
PY
fi
exit $status
