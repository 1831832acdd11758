# The two commands of the README: `make demo` and `make test`. Both run scripts/setup.sh first,
# which installs whatever is missing (idempotent).
SHELL := /bin/bash
M4D := target/release/m4d
DEMO_OUT := out/demo

.PHONY: setup demo test test-rust test-python bench fmt clean

setup:
	bash scripts/setup.sh

demo: setup
	$(M4D) info
	$(M4D) rollout --scene two_table --agent random --seed 0 --steps 40 --render --size 128 --out $(DEMO_OUT)
	@echo "demo: frames in $(DEMO_OUT)/frames, contact sheet $(DEMO_OUT)/contact_sheet.png"

test: setup test-rust test-python

test-rust:
	cargo test --release --workspace --exclude m4d-python

test-python:
	.venv/bin/python -m pytest python/tests -q

bench: setup
	$(M4D) bench --out out/bench.json
	cargo bench -p m4d-env

fmt:
	cargo fmt --all

clean:
	cargo clean
	rm -rf out
