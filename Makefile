# Thin wrapper: install Debian packages, configure, build, test, demo.
#   make demo        set up and run the pipeline on the bundled sample capture (into demo_ws/)
#   make test        set up and run the whole test suite (ctest)
#   make ASAN=1 test the same under address + undefined-behaviour sanitizers (build-asan/)
#   make bench       benchmarks (not part of the tests)
ASAN ?= 0
JOBS ?= 2
ifeq ($(ASAN),1)
BUILD ?= build-asan
else
BUILD ?= build
endif

.PHONY: all deps build test demo bench clean
all: build

deps:
	@bash scripts/deps.sh

build: deps
	@cmake -S . -B $(BUILD) -G Ninja -DJM_ASAN=$(if $(filter 1,$(ASAN)),ON,OFF) >/dev/null
	@cmake --build $(BUILD) -j $(JOBS)

test: build
	@cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

demo: build
	@bash scripts/demo.sh $(BUILD)

bench: build
	@$(BUILD)/bench_detect
	@$(BUILD)/bench_quadrics

clean:
	rm -rf build build-asan demo_ws
