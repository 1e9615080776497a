# Thin entry points; CMake does the building.
BUILD_DIR ?= build
BUILD_TYPE ?= Release
# The sanitizer build (clang, ASan + UBSan) with the libFuzzer targets.
SAN_DIR ?= build-asan
FUZZ_SECONDS ?= 60
FUZZ_TARGETS := fuzz_script fuzz_interpreter fuzz_scenario fuzz_request fuzz_wav
SAN_ENV := ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
  LSAN_OPTIONS=suppressions=$(CURDIR)/tests/sanitizers.supp \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
JOBS ?= $(shell nproc)
MAKEFLAGS += --no-print-directory
HOST ?= 127.0.0.1
PORT ?= 8080
SCENARIO ?= scenarios/corridor.json
DATA_DIR ?= data

.PHONY: all deps configure build test unit-tests sanitize sanitize-build fuzz run bench format clean

all: build

deps:
	@bash scripts/install-deps.sh

configure: deps
	@cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) >/dev/null

build: configure
	@cmake --build $(BUILD_DIR) -j $(JOBS)

# Every test in the release build (with the browser test), then the unit and
# integration tests again under ASan + UBSan with the fuzz corpora replayed.
test: unit-tests sanitize

unit-tests: build
	@ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS)

sanitize-build: deps
	@CC=clang CXX=clang++ cmake -S . -B $(SAN_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DSAFEFLIGHT_SANITIZE=ON -DSAFEFLIGHT_FUZZ=ON >/dev/null
	@cmake --build $(SAN_DIR) -j $(JOBS)

sanitize: sanitize-build
	@$(SAN_ENV) ctest --test-dir $(SAN_DIR) --output-on-failure -j $(JOBS) -LE 'browser|static'

# Each fuzz target for FUZZ_SECONDS from its corpus: executions and crashes.
fuzz: sanitize-build
	@for t in $(FUZZ_TARGETS); do \
	  extra=; [ $$t = fuzz_scenario ] && extra=scenarios; \
	  FUZZ_ARTIFACTS=$(CURDIR)/$(SAN_DIR)/fuzz-artifacts $(SAN_ENV) bash scripts/fuzz.sh \
	    --seconds $(FUZZ_SECONDS) --seed 1 $(SAN_DIR)/fuzz/$$t fuzz/corpus/$$t fuzz/regressions/$$t $$extra \
	    || exit 1; \
	done

run: build
	@$(BUILD_DIR)/safeflight serve --host $(HOST) --port $(PORT) --scenario $(SCENARIO) --data-dir $(DATA_DIR)

bench: build
	@$(BUILD_DIR)/safeflight bench render
	@$(BUILD_DIR)/safeflight bench tracking --trials 5
	@for f in eth_hotel eth_univ; do for n in 0 0.1; do \
	  echo "eval-predictor $$f noise $$n"; \
	  $(BUILD_DIR)/safeflight eval-predictor --tracks tests/data/pedestrians/$$f.csv --noise $$n; done; done
	@$(BUILD_DIR)/safeflight bench max-speed --plot $(BUILD_DIR)/max-speed.svg
	@$(BUILD_DIR)/safeflight bench scenes --plot $(BUILD_DIR)/scenes.svg
	@$(BUILD_DIR)/safeflight bench missions
	@$(BUILD_DIR)/safeflight bench cycle
	@$(BUILD_DIR)/safeflight bench chat-latency
	@$(BUILD_DIR)/safeflight bench voice
	@$(BUILD_DIR)/safeflight bench voice --varied
	@$(BUILD_DIR)/safeflight bench load

format:
	@clang-format -i $$(git ls-files '*.cpp' '*.hpp')

clean:
	@rm -rf $(BUILD_DIR) $(SAN_DIR)
