# The two entry points of README.md: `make demo` (the main job) and `make test` (every test).
# Both install the Debian packages first (scripts/setup.sh is idempotent).
.PHONY: setup build demo test asan fuzz bench format

OUT ?= out
# ccache hits across clones and build folders (CI builds in a fresh clone elsewhere).
export CCACHE_BASEDIR := $(CURDIR)
export CCACHE_NOHASHDIR := 1

setup:
	bash scripts/setup.sh

build: setup
	cmake --preset dev >/dev/null
	cmake --build --preset dev

# The main job: the embedded simulated observatory (in-process bus, virtual clock), four telescopes
# focusing, acquiring and guiding at once; the table on stdout, products under $(OUT).
demo: build
	mkdir -p $(OUT)
	build/dev/apps/lvmagp demo --out $(OUT)

test: build
	ctest --preset dev -j2

asan: setup
	cmake --preset asan >/dev/null
	cmake --build --preset asan
	ctest --preset asan -j2

# The libFuzzer targets (clang; tests/fuzz), FUZZ_SECONDS each from astropy-written seeds.
FUZZ_SECONDS ?= 20
fuzz: setup
	cmake --preset fuzz >/dev/null
	cmake --build --preset fuzz
	bash tests/fuzz/run.sh build/fuzz/tests/fuzz $(FUZZ_SECONDS)

bench: build
	bash bench/run.sh

format:
	find src apps tests bench -name '*.cpp' -o -name '*.hpp' | xargs clang-format -i
