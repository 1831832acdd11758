# The two commands of the README: `make demo` and `make test`. Both run scripts/setup.sh first,
# which installs whatever is missing (idempotent).
SHELL := /bin/bash
M4D := target/release/m4d
DEMO_OUT := out/demo
# where `make wheel` puts the Python package's wheel
WHEEL_DIR ?= target/wheels

.PHONY: setup demo test test-rust test-python lint bench bench-train wheel fmt clean

setup:
	bash scripts/setup.sh

demo: setup
	scripts/demo.sh $(M4D) $(DEMO_OUT)

test: setup test-rust test-python

test-rust:
	cargo test --release --workspace --exclude m4d-python

test-python:
	.venv/bin/python -m pytest python/tests -q

# rustfmt and clippy (warnings are errors) on every crate and target, ruff's lint and format
# check on the Python package, and the extension's type stubs against the built module
lint: setup
	cargo fmt --all -- --check
	cargo clippy --release --workspace --all-targets -- -D warnings
	.venv/bin/ruff check python
	.venv/bin/ruff format --check python
	cd python && ../.venv/bin/python -m mypy.stubtest m4diffuser._core

bench: setup
	$(M4D) bench --out out/bench.json
	.venv/bin/python python/bench/step_overhead.py --out out/python_bench.json
	.venv/bin/python python/bench/render_vs_mujoco.py --out out/render_bench.json
	cargo bench -p m4d-env -p m4d-controllers

# candle's training throughput against a PyTorch reference of the same networks (installs torch
# into .venv-bench on first use; a large download)
bench-train: setup
	scripts/setup_bench.sh
	.venv-bench/bin/python python/bench/train_vs_torch.py

# The Python package as a wheel that installs anywhere: it depends on the mujoco wheel whose
# libmujoco it links and carries no path of this machine (no auditwheel repair, which would copy
# libmujoco into it: a process importing mujoco too would then hold two copies).
wheel: setup
	cd python && ../.venv/bin/maturin build --release --auditwheel skip --compatibility linux --out "$(abspath $(WHEEL_DIR))"

fmt:
	cargo fmt --all
	.venv/bin/ruff format python

clean:
	cargo clean
	rm -rf out
