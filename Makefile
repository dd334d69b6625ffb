# Quick start on a fresh Debian 12 machine (as root):  make demo  and  make test.
# Each target installs what is missing: the system libraries for headless OpenGL and a
# virtual screen (apt-get), and the Python packages into .venv (pip install -e ".[all]").

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# chromium and chromium-driver: headless Chromium, in which the test of the course's grade report opens it
APT_PACKAGES := libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 xvfb xauth xdotool chromium chromium-driver

.PHONY: demo test fuzz bench warmup warm system-deps venv clean

system-deps:
	@if ! dpkg -s $(APT_PACKAGES) >/dev/null 2>&1; then \
	  echo "installing system packages: $(APT_PACKAGES)"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(APT_PACKAGES) >/dev/null; \
	fi

$(STAMP): pyproject.toml
	@if [ ! -x $(PY) ]; then \
	  $(PYTHON) -m venv $(VENV) 2>/dev/null || { \
	    echo "installing python3-venv"; apt-get update -qq && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv >/dev/null && \
	    rm -rf $(VENV) && $(PYTHON) -m venv $(VENV); }; \
	fi
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[all]"
	@# compile every kernel into the user's kernel cache now, so that no command waits for a compile
	$(PY) -m softrender_tools.cli warmup
	@touch $(STAMP)

venv: $(STAMP)

# The kernel cache is kept per state of the sources (softrender.kernel_cache_dir): after the sources
# change, the next make demo / make test compiles every kernel again, before anything waits for one.
warm: $(STAMP)
	@$(PY) -c 'import os, softrender, sys; sys.exit(not os.path.exists(os.path.join(softrender.kernel_cache_dir(), "warm")))' \
	  || $(PY) -m softrender_tools.cli warmup

# Render the default scene both ways into out/ (soft, gl, side by side, diff);
# with a display, open the viewer on it.
demo: system-deps $(STAMP) warm
	$(PY) -m softrender_tools.cli compare scenes/default.toml --out out --side-by-side
	@if [ -n "$$DISPLAY$$WAYLAND_DISPLAY" ]; then $(PY) -m softrender_tools.cli view scenes/default.toml; \
	else echo "no display: see out/side_by_side.png and out/diff.png (the viewer runs under xvfb-run too)"; fi

test: system-deps $(STAMP) warm
	$(PY) -m ruff check .
	$(PY) -m pytest

# The fuzz suite's long profile (make test runs its short one): FUZZ_EXAMPLES generated inputs per test;
# failing examples are kept in .hypothesis-fuzz/ and replayed first on the next run.
FUZZ_EXAMPLES ?= 2000
fuzz: system-deps $(STAMP)
	SOFTRENDER_FUZZ=long SOFTRENDER_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(PY) -m pytest -q tests/test_fuzz.py

# after changing the sources: compile the kernels again (the install step does it once)
warmup: system-deps $(STAMP)
	$(PY) -m softrender_tools.cli warmup

bench: system-deps $(STAMP)
	$(PY) -m softrender_tools.cli bench

clean:
	rm -rf out test-output .pytest_cache
