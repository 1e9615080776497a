# Thin entry points; CMake does the building.
BUILD_DIR ?= build
BUILD_TYPE ?= Release
JOBS ?= $(shell nproc)
MAKEFLAGS += --no-print-directory
HOST ?= 127.0.0.1
PORT ?= 8080
SCENARIO ?= scenarios/corridor.json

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
	@$(BUILD_DIR)/safeflight serve --host $(HOST) --port $(PORT) --scenario $(SCENARIO)

bench: build
	@$(BUILD_DIR)/safeflight bench render

format:
	@clang-format -i $$(git ls-files '*.cpp' '*.hpp')

clean:
	@rm -rf $(BUILD_DIR)
