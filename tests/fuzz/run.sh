#!/usr/bin/env bash
# Runs each libFuzzer target of tests/fuzz (built by the `fuzz` preset) for SECONDS (default 20)
# from a seed corpus written here: command strings for the parser, reply and command bodies for
# the JSON decoders, and FITS files written by astropy (a writer independent of lvmagp's). A
# crash, an abort, a leak or an input that runs past 10 s fails the run; the input is kept under
# OUT (default BIN_DIR/artifacts) for `BIN_DIR/fuzz_NAME OUT/NAME-crash-...` to replay.
#   bash tests/fuzz/run.sh build/fuzz/tests/fuzz [SECONDS] [OUT]
set -euo pipefail
bin=${1:?usage: run.sh BIN_DIR [SECONDS] [OUT]}
secs=${2:-20}
out=${3:-$bin/artifacts}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/parser" "$work/json" "$work/fits" "$out"

i=0
for c in 'ping' 'help expose' 'expose 5 --count 2 --flat' 'expose -0.5 --dark -c 3' \
  "expose 1.5 --ref 1.0 2 --pix 3 4 --on yes -t a -t b -vvv" 'copy "a b" c' 'expose 5 --binning 2X2'; do
  printf '%s' "$c" > "$work/parser/$((i += 1))"
done
printf '%s' '{"command_string": "expose 5", "keywords": {"a": [1, 2.5, "x", null, true]}}' > "$work/json/1"
printf '%s' '{"text": "caf\u00e9", "n": -1e10, "nested": {"b": {"c": []}}}' > "$work/json/2"
printf '%s' '"ping"' > "$work/json/3"

/usr/bin/python3 - "$work/fits" <<'PY'
import sys
import numpy as np
from astropy.io import fits
d = sys.argv[1]
h = fits.Header()
for k, v in [("CTYPE1", "RA---TAN"), ("CTYPE2", "DEC--TAN"), ("CRVAL1", 150.0), ("CRVAL2", -30.0),
             ("CRPIX1", 4.0), ("CRPIX2", 4.0), ("CD1_1", 1e-4), ("CD2_2", 1e-4),
             ("DATE-OBS", "2026-12-13T04:00:00"), ("EXPTIME", 5.0)]:
    h[k] = v
fits.PrimaryHDU(np.arange(64, dtype=np.uint16).reshape(8, 8), header=h).writeto(f"{d}/u16.fits")
fits.PrimaryHDU(np.ones((6, 5), dtype=np.float32)).writeto(f"{d}/f32.fits")
fits.PrimaryHDU(np.zeros((3, 4), dtype=np.int32)).writeto(f"{d}/i32.fits")
fits.HDUList([fits.PrimaryHDU(), fits.ImageHDU(np.ones((4, 4), dtype=np.int16), name="RAW"),
              fits.ImageHDU(name="PROC")]).writeto(f"{d}/ext.fits")
PY

export ASAN_OPTIONS=allocator_may_return_null=1:detect_leaks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
for t in parser json fits; do
  echo "fuzz_$t: ${secs} s"
  rc=0
  "$bin/fuzz_$t" -max_total_time="$secs" -max_len=20000 -rss_limit_mb=2048 -timeout=10 \
    -print_final_stats=1 -artifact_prefix="$out/$t-" "$work/$t" > "$work/$t.log" 2>&1 || rc=$?
  if [ "$rc" -ne 0 ]; then
    grep -v -E '^#[0-9]+' "$work/$t.log" | tail -n 40
    echo "fuzz_$t failed (exit $rc); its input is under $out"
    exit 1
  fi
  grep -E '^(Done|stat::peak_rss_mb)' "$work/$t.log"
done
echo "fuzz: every target ran ${secs} s without a crash"
