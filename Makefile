# pmilc — the two commands a newcomer needs are `make run` and `make test`.
# Everything else here is for developers.
.PHONY: setup configure build run spy test bench asan sanitize fuzz clean help results soak robust-box

BUILD      ?= build
BUILD_TYPE ?= Release
JOBS       ?= $(shell nproc)
VENV       := .venv
PY         := $(VENV)/bin/python
SITE        = $(shell $(PY) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
CMAKE_ARGS ?=
# make test also runs the sanitizer passes (TSan of the threaded parts, ASan+UBSan of every C++
# unit and integration test) and the fuzz pass of issue 7 (docs/safety.md), each in its own build
# directory; SAFETY=0 skips them (a quick local run).
SAFETY     ?= 1

help:
	@echo "make run    - set up if needed, build, run the main job (simulated plant)"
	@echo "make spy    - lcm-spy with every pmilc LCM type (the jar), on pmilcd's URL (joins make run's namespace)"
	@echo "make test   - set up if needed, build, run every test through ctest"
	@echo "make bench  - build and run the benchmarks (JSON in $(BUILD)/bench/)"
	@echo "make asan   - Debug + AddressSanitizer/UBSan build and tests in build-asan/"
	@echo "make sanitize - ASan+UBSan of every C++ test and TSan of the threaded parts, in build-san/"
	@echo "make fuzz   - libFuzzer targets (clang), 12 s each (5 targets) from test/fuzz/corpus, in build-fuzz/"
	@echo "make results - build pmilc-sim, regenerate docs/results/ and the tables of docs/results.md"
	@echo "make soak   - 60 min of pmilcd --realtime (sim) with a subscriber and lcm-logger; RSS/fds flat, replay bit-exact (SOAK_S=…)"
	@echo "make robust-box - issue 14's robustness box, shipped law and option (pmilc-sweep, 3 loads x 62 plants x 3 seeds), 500-trial drift check, docs/results-robust.md + heat map"

setup:
	@scripts/setup.sh

$(BUILD)/build.ninja: | setup
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) -DPMILC_WERROR=ON \
	  -Dlcm_DIR=$(SITE)/lib/lcm/cmake -DPMILC_PYTHON=$(CURDIR)/$(PY) $(CMAKE_ARGS)

configure: setup $(BUILD)/build.ninja

build: configure
	cmake --build $(BUILD) -j $(JOBS)

# run builds only its own targets (pmilc_run: the daemon and what it links), not every test.
run: configure
	cmake --build $(BUILD) -j $(JOBS) --target pmilc_run
	scripts/run-main.sh $(BUILD)

spy: configure
	cmake --build $(BUILD) --target pmilc_lcm_jar
	PMILC_BUILD_DIR=$(CURDIR)/$(BUILD) scripts/pmilc-spy.sh

# PMILC_SETUP_TEST: setup also installs the JDK and Xvfb of the Java/lcm-spy tests; cmake re-run so
# that a JDK installed just now (after make run configured without one) builds the jar.
test: export PMILC_SETUP_TEST := 1
test: configure
	cmake $(BUILD) >/dev/null
	cmake --build $(BUILD) -j $(JOBS)
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) --timeout 600
ifeq ($(SAFETY),1)
	JOBS=$(JOBS) scripts/sanitize.sh ci
	JOBS=$(JOBS) scripts/fuzz.sh
endif

sanitize: setup
	JOBS=$(JOBS) scripts/sanitize.sh all

fuzz: setup
	JOBS=$(JOBS) scripts/fuzz.sh

bench: build
	scripts/run-bench.sh $(BUILD)

asan:
	$(MAKE) test BUILD=build-asan BUILD_TYPE=Debug CMAKE_ARGS=-DPMILC_SANITIZE=address,undefined SAFETY=0

results: configure
	cmake --build $(BUILD) -j $(JOBS) --target pmilc-sim
	scripts/study-all.sh $(BUILD)

# Not in CI (issue 17): SOAK_S seconds (default 3600), figures in $(BUILD)/soak/soak.json (docs/performance.md).
SOAK_S ?= 3600
soak: configure
	cmake --build $(BUILD) -j $(JOBS) --target pmilcd pmilc-replay
	scripts/stress-soak.sh $(BUILD) $(SOAK_S)

robust-box: configure
	cmake --build $(BUILD) -j $(JOBS) --target pmilc-sweep
	BUILD=$(BUILD) scripts/robust-box.sh

clean:
	rm -rf $(BUILD) build-asan build-san build-fuzz
