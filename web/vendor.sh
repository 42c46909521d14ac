#!/bin/sh
# Refreshes src/web/assets/vendor/ from the npm packages pinned in web/package-lock.json.
# Run from anywhere: sh web/vendor.sh. To move to another uPlot version, change the exact version
# in web/package.json, run `npm install` in web/ once (it rewrites package-lock.json), then this
# script, and update the version and integrity in src/web/assets/vendor/README.md.
set -eu
web=$(cd "$(dirname "$0")" && pwd)
vendor="$web/../src/web/assets/vendor"
cd "$web"
npm ci --no-audit --no-fund
mkdir -p "$vendor/uplot"
cp node_modules/uplot/dist/uPlot.iife.min.js node_modules/uplot/dist/uPlot.min.css \
   node_modules/uplot/LICENSE "$vendor/uplot/"
# The installed version, to compare with the README.
node -p "'uplot ' + require('./node_modules/uplot/package.json').version"
