# Thin entry points; CMake does the building.
BUILD_DIR ?= build
BUILD_TYPE ?= Release
JOBS ?= $(shell nproc)
MAKEFLAGS += --no-print-directory
HOST ?= 127.0.0.1
PORT ?= 8080
SCENARIO ?= scenarios/corridor.json
DATA_DIR ?= data

.PHONY: all deps configure build test run bench format clean

all: build

deps:
	@bash scripts/install-deps.sh

configure: deps
	@cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) >/dev/null

build: configure
	@cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	@ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS)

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
	@$(BUILD_DIR)/safeflight bench cycle
	@$(BUILD_DIR)/safeflight bench chat-latency
	@$(BUILD_DIR)/safeflight bench voice

format:
	@clang-format -i $$(git ls-files '*.cpp' '*.hpp')

clean:
	@rm -rf $(BUILD_DIR)
