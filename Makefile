# The README's two commands. Both install what is missing (deploy/install_deps.sh), configure and build first.
#   make demo   runs the main job
#   make test   builds and passes every ctest (labels unit, integration, eval, e2e)
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
CMAKE_GENERATOR ?= Ninja
# ccache keys use paths relative to the clone, so a fresh clone elsewhere still hits the cache.
export CCACHE_BASEDIR := $(CURDIR)
export CCACHE_NOHASHDIR := true

.PHONY: all deps configure build test demo clean

all: build

deps:
	bash deploy/install_deps.sh

configure: deps
	cmake -S . -B $(BUILD_DIR) -G $(CMAKE_GENERATOR) -DCMAKE_BUILD_TYPE=Release

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS)

demo: build
	bash deploy/demo.sh $(BUILD_DIR)

clean:
	rm -rf $(BUILD_DIR) out
