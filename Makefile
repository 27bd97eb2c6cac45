# The two commands of the README: `make demo` and `make test`.
# Both build .venv on a fresh machine (only Python 3.11 and make needed).
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
RUNTIME := $(VENV)/.installed-runtime
TESTDEPS := $(VENV)/.installed-test

.PHONY: demo test lint clean browser speech firefox

$(RUNTIME): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -e .
	touch $(RUNTIME)

$(TESTDEPS): $(RUNTIME)
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(TESTDEPS)

# Debian's Chromium for the labelling-tool browser test; best effort (the test skips
# with a reason when it is missing, and CI turns that skip into a failure).
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing Debian's chromium for the browser tests (apt-get, as root)..."; \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
	      || echo "warning: could not install chromium; browser tests will skip"; \
	  else echo "note: chromium not installed; browser tests will skip"; fi; }

# Debian's espeak-ng for the offline speech cues (bvs.guide.speech); best effort (the speech
# tests skip with a reason when it is missing, and fail when BVS_REQUIRE_SPEECH=1).
speech:
	@command -v espeak-ng >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing espeak-ng (Debian package) for the offline speech cues"; \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq espeak-ng >/dev/null) \
	      || echo "warning: could not install espeak-ng; speech tests will skip"; \
	  else echo "note: espeak-ng not installed; speech tests will skip (apt-get install espeak-ng)"; fi; }

# Debian's firefox-esr for the GUI's second-engine test (over Marionette); best effort
# (the test skips with a reason when it is missing, and fails when BVS_REQUIRE_FIREFOX=1).
firefox:
	@command -v firefox-esr >/dev/null 2>&1 || command -v firefox >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing Debian's firefox-esr for the GUI's Firefox test (apt-get, as root)..."; \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq firefox-esr >/dev/null) \
	      || echo "warning: could not install firefox-esr; the Firefox test will skip"; \
	  else echo "note: firefox-esr not installed; the Firefox test will skip (apt-get install firefox-esr)"; fi; }

test: $(TESTDEPS) browser speech firefox
	$(PY) -m ruff check src tests benchmarks
	$(PY) -m pytest

demo: $(RUNTIME)
	$(PY) -m bvs.demo

lint: $(TESTDEPS)
	$(PY) -m ruff check src tests benchmarks

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info
