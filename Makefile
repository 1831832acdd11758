# The two commands of the README: `make demo` and `make test`. Both run scripts/setup.sh first,
# which installs whatever is missing (idempotent).
SHELL := /bin/bash
M4D := target/release/m4d
DEMO_OUT := out/demo

.PHONY: setup demo test test-rust test-python bench fmt clean

setup:
	bash scripts/setup.sh

demo: setup
	$(M4D) wbc-bench --controllers rem-qp --seeds 1 --frames-every 100 --out $(DEMO_OUT)
	@echo "demo: ReM-QP moved the banana from Table A to Table B; see $(DEMO_OUT)/table1.md, $(DEMO_OUT)/trajectories.png, $(DEMO_OUT)/frames/rem-qp/contact_sheet.png"

test: setup test-rust test-python

test-rust:
	cargo test --release --workspace --exclude m4d-python

test-python:
	.venv/bin/python -m pytest python/tests -q

bench: setup
	$(M4D) bench --out out/bench.json
	.venv/bin/python python/bench/step_overhead.py --out out/python_bench.json
	cargo bench -p m4d-env -p m4d-controllers

fmt:
	cargo fmt --all

clean:
	cargo clean
	rm -rf out
