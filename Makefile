# Shortcuts; the README gives the same commands spelled out.
PY := .venv/bin/python

.PHONY: setup house test golden golden-check acceptance bench clean

.venv/bin/render: pyproject.toml
	python3 -m venv .venv
	.venv/bin/pip install -q -e '.[test]'
	touch $@

setup: .venv/bin/render

house: setup
	.venv/bin/render house -o house.png

test: setup
	$(PY) -m pytest -q

golden: setup
	$(PY) -m pytest -q tests/test_golden.py --golden-update

golden-check: setup
	.venv/bin/render batch golden/manifest.toml --check golden --junit build/golden-junit.xml \
	    --check-report build/golden-report.html

acceptance: setup
	$(PY) ../shared/acceptance/check.py --render .venv/bin/render

bench:
	bash bench/setup-peers.sh
	$(PY) bench/run.py

clean:
	rm -rf build dist *.egg-info .pytest_cache .hypothesis

.PHONY: bench-hsr
bench-hsr:
	$(PY) bench/hsr.py

.PHONY: bench-batch
bench-batch:
	$(PY) bench/batch.py

.PHONY: bench-scaling
bench-scaling:
	bash bench/setup-peers.sh
	$(PY) bench/scaling.py --before ../main/.venv/bin/python
