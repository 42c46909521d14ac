#!/usr/bin/env bash
# Installs every Debian package lvmagp needs to build, test, benchmark and run its demo.
# Idempotent: a second run installs nothing. Needs root (or sudo) and Debian 12.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config clang-format git
  # the libFuzzer targets (tests/fuzz, `make fuzz`): clang and its fuzzer runtime
  clang libclang-rt-14-dev
  # core: astrometry of time and place, configuration, logging, CLI
  liberfa-dev libyaml-cpp-dev libspdlog-dev libfmt-dev libcli11-dev nlohmann-json3-dev
  rapidjson-dev libexpected-dev
  # image / astrometry: FITS, WCS, HEALPix, fitting, k-d trees, extraction
  libcfitsio-dev wcslib-dev libchealpix-dev libeigen3-dev libceres-dev libnanoflann-dev
  libsep-dev
  # real stars (Tycho-2 index files, 22'-30' scale: the densest of Debian's set) and the
  # astrometry.net backend
  astrometry.net libastrometry-dev astrometry-data-tycho2-07-littleendian
  # actors and devices
  librabbitmq-dev rabbitmq-server libasio-dev libcpp-httplib-dev
  # hardware: GigE Vision guide cameras (libaravis; aravis-0.8.pc needs libusb-1.0's .pc, which
  # Debian's libaravis-dev does not pull in), Aravis's fake GigE camera for the tests, arv-tool
  libaravis-dev libusb-1.0-0-dev aravis-tools aravis-tools-cli
  # INDI devices (libindi's client) and indiserver with INDI's simulators for the tests
  libindi-dev indi-bin
  # the operator's page: frames as PNG; its SVG plots read back in the tests; the page loaded
  # in a real browser (headless) in the tests
  libpng-dev libxml2-dev chromium fonts-dejavu-core
  # tests and benchmarks (python peers measured side by side)
  libgtest-dev libgmock-dev libbenchmark-dev python3 python3-numpy python3-pika
  python3-astropy python3-scipy python3-photutils python3-sep
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
