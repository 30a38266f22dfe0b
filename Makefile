# Thin wrapper: install Debian packages, configure, build, test, demo.
#   make demo        set up and run the pipeline on the bundled sample capture (into demo_ws/)
#   make test        set up and run the whole test suite (ctest)
#   make ASAN=1 test the same under address + undefined-behaviour sanitizers (build-asan/)
#   make bench       benchmarks (not part of the tests)
#   make valgrind    the OpenCV-free tests under valgrind memcheck
ASAN ?= 0
JOBS ?= 2
ifeq ($(ASAN),1)
BUILD ?= build-asan
else
BUILD ?= build
endif

.PHONY: all deps build test demo bench valgrind clean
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

# OpenCV-free tests (OpenCV-linked binaries cannot load under valgrind here: use ASAN=1 for those)
MEMCHECK_TESTS = test_fs test_config test_runner test_conic test_quadric test_camera test_plane \
                 test_colmap_model test_tracks test_refine test_exr
valgrind: build
	@cd $(BUILD) && for t in $(MEMCHECK_TESTS); do \
	  valgrind -q --error-exitcode=9 --leak-check=full --errors-for-leak-kinds=definite,indirect ./$$t > $$t.valgrind.log 2>&1 \
	    || { cat $$t.valgrind.log; echo "valgrind: $$t FAILED"; exit 1; }; \
	  echo "valgrind: $$t: no errors, no leaks"; done

bench: build
	@$(BUILD)/bench_detect
	@$(BUILD)/bench_quadrics

clean:
	rm -rf build build-asan demo_ws
