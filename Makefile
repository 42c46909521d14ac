# The two entry points of README.md: `make demo` (the main job) and `make test` (every test).
# Both install the Debian packages first (scripts/setup.sh is idempotent).
.PHONY: setup build demo test asan bench format

OUT ?= out
# ccache hits across clones and build folders (CI builds in a fresh clone elsewhere).
export CCACHE_BASEDIR := $(CURDIR)
export CCACHE_NOHASHDIR := 1

setup:
	bash scripts/setup.sh

build: setup
	cmake --preset dev >/dev/null
	cmake --build --preset dev

# The embedded observatory's `lvmagp demo` (issue 7) runs but does not yet meet its bounds, so the main
# job is the chain that does: render an LVM guide frame, find its stars, plate-solve it.
demo: build
	mkdir -p $(OUT)
	build/dev/apps/lvmagp render --ra 83.822 --dec -5.391 --pa 0 --exptime 5 --seeing 1.5 \
	  -o $(OUT)/render.fits --truth $(OUT)/render_truth.csv
	build/dev/apps/lvmagp detect $(OUT)/render.fits --json > $(OUT)/detect.json
	build/dev/apps/lvmagp solve $(OUT)/render.fits --ra 83.9 --dec -5.3 --json | tee $(OUT)/solve.json

test: build
	ctest --preset dev -j2

asan: setup
	cmake --preset asan >/dev/null
	cmake --build --preset asan
	ctest --preset asan -j2

bench: build
	bash bench/run.sh

format:
	find src apps tests bench -name '*.cpp' -o -name '*.hpp' | xargs clang-format -i
