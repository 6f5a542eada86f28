# Two entry points: `make run` (set up and run the rig) and `make test`.
# The distribution's interpreter, where it is 3.11 or newer and can make a venv (the README's fresh machine's):
# Debian's and Ubuntu's are built with profile-guided and link-time optimisation, and start a command about
# 0.1 s sooner than a plain source build (pyenv's default, first on many a PATH). `make PYTHON=...` picks another.
ifeq ($(origin PYTHON),undefined)
PYTHON := $(shell /usr/bin/python3 -c 'import sys, ensurepip, venv; sys.exit(sys.version_info < (3, 11))' \
            2>/dev/null && echo /usr/bin/python3 || echo python3)
endif
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test bench lint fixtures clean compiled

$(BIN)/python:
	@$(PYTHON) -m venv $(VENV) 2>/dev/null || { \
	  echo "python3 -m venv failed; installing python3-venv"; \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq python3-venv; \
	  else sudo apt-get update -qq && sudo apt-get install -y -qq python3-venv; fi; \
	  rm -rf $(VENV); $(PYTHON) -m venv $(VENV); }

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]'
	@touch $(STAMP)

# The editable install leaves the project's own modules uncompiled; compiling them (what has changed since),
# as pip does for what it installs, spares every process (and the test VM's, 13x slower) compiling them at
# each start where PYTHONDONTWRITEBYTECODE keeps Python from caching them itself.
compiled: $(STAMP)
	@$(BIN)/python -m compileall -q -j 0 cranehil dbc gateway firmware_sim rig tools tests bench

run: compiled
	$(BIN)/cranehil run rectangle

# The bundled fault suite runs through `cranehil test` (JUnit in out/fault-suite.xml). The SocketCAN tests need
# vcan0/vcan1: run directly where the kernel has them, else in a small VM (numba's kernels compiled for it
# first, on the host: tests/vcan/warm.py). There a test
# that hangs is stopped after 15 min with its stack (the longest takes 6), so the
# ones after it still run and the guest's own limit is not what ends the suite.
test: compiled
	$(BIN)/python -m pytest -q
	$(BIN)/cranehil test --junit out/fault-suite.xml
	@if [ -e /sys/class/net/vcan0 ] && [ -e /sys/class/net/vcan1 ]; then \
	  echo "vcan0/vcan1 present: the SocketCAN tests ran above"; \
	else \
	  NUMBA_CPU_NAME=generic $(BIN)/python -m tests.vcan.warm && \
	  $(BIN)/python -m tests.vcan.vm --timeout 2400 -- \
	    $(BIN)/python -m pytest -q -p no:cacheprovider --color=no --timeout 900 -m vcan tests/vcan; \
	fi

bench: compiled
	$(BIN)/python -m bench

# Re-record the re-simulation fixtures after a deliberate change of the controller, the valves or the plant.
FIXTURES := tests/tools/fixtures
fixtures: $(STAMP)
	$(BIN)/cranehil run line --set 'path.legs_m=[[0.2,0.0]]' --set lead_in_s=0.5 --set settle_s=0.5 \
	  --out $(FIXTURES)/line-short.mcap
	$(BIN)/cranehil run manual-shoulder --set path.hold_s=1.5 --set lead_in_s=0.5 --set settle_s=0.5 \
	  --set gain_scheduling=true --out $(FIXTURES)/manual-shoulder-short.mcap

lint: $(STAMP)
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) build *.egg-info
