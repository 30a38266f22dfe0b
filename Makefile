# Thin wrapper: install Debian packages, configure, build, test, demo.
#   make demo        set up and run the pipeline on the bundled sample capture (into demo_ws/)
#   make test        set up and run the whole test suite (ctest)
#   make ASAN=1 test the same under address + undefined-behaviour sanitizers (build-asan/)
#   make bench       benchmarks (not part of the tests)
#   make valgrind    the OpenCV-free tests under valgrind memcheck
#   make fuzz        libFuzzer harnesses of our parsers (FUZZ_SECONDS=15 each)
ASAN ?= 0
JOBS ?= 2
ifeq ($(ASAN),1)
BUILD ?= build-asan
else
BUILD ?= build
endif

.PHONY: all deps build test demo bench valgrind fuzz clean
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
MEMCHECK_TESTS = test_fs test_modules test_colmap_run test_config test_runner test_conic test_quadric test_camera test_plane \
                 test_colmap_model test_tracks test_state test_diffuse test_glow test_refine test_segment test_exr
valgrind: build
	@cd $(BUILD) && for t in $(MEMCHECK_TESTS); do \
	  valgrind -q --error-exitcode=9 --leak-check=full --errors-for-leak-kinds=definite,indirect ./$$t > $$t.valgrind.log 2>&1 \
	    || { cat $$t.valgrind.log; echo "valgrind: $$t FAILED"; exit 1; }; \
	  echo "valgrind: $$t: no errors, no leaks"; done

# libFuzzer harnesses (clang, ASan+UBSan) over the committed seed corpora, FUZZ_SECONDS each
FUZZ_SECONDS ?= 15
FUZZERS = colmap_text colmap_bin config json batchlist rle png
fuzz: deps
	@CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DJM_FUZZ=ON >/dev/null
	@cmake --build build-fuzz -j $(JOBS) $(addprefix --target fuzz_,$(FUZZERS))
	@for f in $(FUZZERS); do rm -rf build-fuzz/corpus_$$f && cp -r tests/fuzz/corpus/$$f build-fuzz/corpus_$$f && \
	  build-fuzz/fuzz_$$f -max_total_time=$(FUZZ_SECONDS) -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
	    build-fuzz/corpus_$$f > build-fuzz/fuzz_$$f.log 2>&1 || { tail -60 build-fuzz/fuzz_$$f.log; echo "fuzz_$$f: FAILED"; exit 1; }; \
	  echo "fuzz_$$f: $$(grep -h number_of_executed_units build-fuzz/fuzz_$$f.log | awk '{print $$2}') inputs in $(FUZZ_SECONDS) s, no crash"; done

bench: build
	@$(BUILD)/bench_detect
	@$(BUILD)/bench_quadrics
	@$(BUILD)/bench_diffuse
	@$(BUILD)/bench_synth
	@$(BUILD)/bench_pipeline

clean:
	rm -rf build build-asan build-fuzz demo_ws
