# Thin wrapper over CMake. `make run` and `make test` work on a fresh Debian 12 machine as root.
BUILD    ?= build
JOBS     ?= $(shell nproc)
CMAKE_FLAGS ?=

# Debian packages the build needs (apt names). GeographicLib is a test oracle and benchmark peer only.
DEB_PACKAGES := build-essential cmake libeigen3-dev nlohmann-json3-dev libcli11-dev libfmt-dev \
                libfast-float-dev libgtest-dev libgmock-dev libbenchmark-dev libgeographiclib-dev \
                python3-dev pybind11-dev python3-pybind11 python3-numpy python3-pytest python3-matplotlib
# Extra tools for the CI lanes and fuzzing (not needed to build, run or test).
DEV_PACKAGES := clang clang-format clang-tidy libclang-rt-dev

.PHONY: all deps deps-dev install-packages configure build run test bench fuzz images clean

all: build

deps:
	@$(MAKE) --no-print-directory install-packages PACKAGES="$(DEB_PACKAGES)"

deps-dev: deps
	@$(MAKE) --no-print-directory install-packages PACKAGES="$(DEV_PACKAGES)"

install-packages:
	@missing=""; for p in $(PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q 'install ok installed' || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "Installing missing Debian packages:$$missing"; \
	  if [ "$$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi

configure: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

build: configure
	cmake --build $(BUILD) -j $(JOBS)

run: build
	./$(BUILD)/apps/maghead/maghead example

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

bench: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DMAGHEAD_BUILD_BENCHMARKS=ON $(CMAKE_FLAGS)
	cmake --build $(BUILD) -j $(JOBS)

# libFuzzer targets (clang), each run for FUZZ_SECONDS.
FUZZ_SECONDS ?= 60
fuzz: deps-dev
	tools/fuzz.sh $(FUZZ_SECONDS)

# The pictures of docs/images/ from ../shared's recordings (skipped when absent) and the examples.
images: build
	PYTHONPATH=$(BUILD)/python MPLBACKEND=Agg /usr/bin/python3 tools/images/make_images.py

clean:
	rm -rf $(BUILD)
