# demhom: the main job, the tests, the benchmarks, the lint.
# Every target builds what it needs with cargo; nothing else must be installed
# (the plot font is embedded in the binary).

CARGO ?= cargo
OUT ?= reports

SUITES ?= paper arrays random arrays3d spheres

PYTHON ?= python3
# The folder cargo builds into (CARGO_TARGET_DIR and cargo's configuration included),
# and the command line built there; evaluated only by the targets that run it.
TARGET_DIR = $(shell $(CARGO) metadata --format-version 1 --no-deps | $(PYTHON) -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')
DEMHOM_BIN ?= $(TARGET_DIR)/release/demhom

# The virtual environment of the Python tests (made afresh by every `make test-python`).
PYENV ?= target/pyenv

.PHONY: reproduce-tables reproduce-extended reproduce-quick benchmark test test-rust test-python test-full snapshot bench lint clean-reports

## The full reproduction (the paper's resolutions) into reports/, then the band check.
reproduce-tables:
	$(CARGO) run --release -- reproduce --out $(OUT)
	$(CARGO) run --release -- check --against references $(OUT)

## The full reproduction with the extended studies (the DEM convergence studies up to
## N = 50000 particles; several times longer than reproduce-tables) into $(OUT).
reproduce-extended:
	$(CARGO) run --release -- reproduce --extended --out $(OUT)
	$(CARGO) run --release -- check --against references $(OUT)

## The CI profile of the same harness (small discretizations, quick bands).
reproduce-quick:
	$(CARGO) run --release -- reproduce --quick --out target/reports-quick
	$(CARGO) run --release -- check --against references target/reports-quick

## Every bundled benchmark suite (full profile) into reports/benchmark/<suite>; each
## writes its REPORT.md and checks its bands (`demhom suites` lists them).
benchmark:
	$(CARGO) build --release --bin demhom
	@bin="$(DEMHOM_BIN)"; status=0; for s in $(SUITES); do \
		echo "== suite $$s"; \
		"$$bin" reproduce --suite $$s --out reports/benchmark/$$s || status=1; \
		if [ $$s = paper ]; then \
			"$$bin" check --against references reports/benchmark/paper || status=1; \
		fi; \
	done; exit $$status

## The test suite (the README's test command; CI runs it): the cargo tests, then the
## Python package built into a fresh virtual environment and its pytest tests.
test: test-rust test-python

test-rust:
	$(CARGO) test --release

## Builds and installs the Python package (pip runs maturin; numpy and pytest come from
## PyPI) into a fresh $(PYENV), then runs python/tests against $(DEMHOM_BIN) (the release
## binary wherever cargo builds it).
test-python:
	rm -rf $(PYENV)
	$(PYTHON) -m venv $(PYENV)
	$(PYENV)/bin/python -m pip install --quiet --disable-pip-version-check "./python[test]"
	$(CARGO) build --release --bin demhom
	DEMHOM_BIN="$(DEMHOM_BIN)" $(PYENV)/bin/python -m pytest -q python/tests

## The ignored tests: the paper's resolutions and seed studies (many minutes; not part of
## reproduce-tables or test).
test-full:
	$(CARGO) test --release -- --ignored

## Rewrite tests/snapshots/quick/ from a fresh quick run (after a deliberate change of the
## numbers; commit the diff with the reason).
snapshot:
	DEMHOM_UPDATE_SNAPSHOT=1 $(CARGO) test --release --test harness quick_profile

## Benchmarks: cost versus problem size of every stage (plain tables on stdout).
bench:
	$(CARGO) bench

## Formatting and clippy with warnings as errors.
lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --release --all-targets -- -D warnings
	$(CARGO) clippy --release -p demhom-python -- -D warnings

clean-reports:
	rm -rf $(OUT)/cases
