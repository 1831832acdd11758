"""Candle's training throughput against the PyTorch reference (``train_reference.py``) on the
same configs, batch sizes and thread counts, measured alternately in one run, as ratios.

    .venv-bench/bin/python python/bench/train_vs_torch.py [--configs A.json,B.json] [--rounds 2]

Prints a Markdown table and writes it with the raw figures to ``out/bench_train.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_CONFIGS = "configs/m4diffuser-pick-place.json,configs/dp-multi-remqp.json"


def run(command: list[str], threads: int) -> float:
    """Samples per second reported by one benchmark process pinned to ``threads`` threads."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads), OMP_NUM_THREADS=str(threads))
    done = subprocess.run(command, cwd=ROOT, env=env, check=True, capture_output=True, text=True)
    return float(json.loads(done.stdout.strip().splitlines()[-1])["samples_per_second"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--configs", default=DEFAULT_CONFIGS, help="comma-separated policy configs")
    parser.add_argument("--batches", default="32,256")
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--steps", type=int, default=15)
    parser.add_argument("--rounds", type=int, default=2, help="alternating measurements of each engine per cell")
    parser.add_argument("--m4d", default=str(ROOT / "target/release/m4d"))
    parser.add_argument("--out", type=Path, default=ROOT / "out/bench_train.json")
    args = parser.parse_args()
    rows = []
    for config in args.configs.split(","):
        for batch in map(int, args.batches.split(",")):
            for threads in map(int, args.threads.split(",")):
                candle, torch = [], []
                shape = ["--config", config, "--batch", str(batch), "--steps", str(args.steps)]
                reference = [sys.executable, "python/bench/train_reference.py", *shape, "--threads", str(threads)]
                for _ in range(args.rounds):
                    candle.append(run([args.m4d, "bench-train", *shape], threads))
                    torch.append(run(reference, threads))
                row = {
                    "config": Path(config).stem,
                    "batch": batch,
                    "threads": threads,
                    "candle": statistics.median(candle),
                    "pytorch": statistics.median(torch),
                    "candle_runs": candle,
                    "pytorch_runs": torch,
                }
                row["ratio"] = row["candle"] / row["pytorch"]
                rows.append(row)
                rates = f"candle {row['candle']:.0f}, PyTorch {row['pytorch']:.0f} samples/s"
                print(f"{row['config']} batch {batch} threads {threads}: {rates}", file=sys.stderr)
    table = [
        "| config | threads | batch | candle (samples/s) | PyTorch eager (samples/s) | candle / PyTorch |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        table.append(
            f"| {r['config']} | {r['threads']} | {r['batch']} | {r['candle']:.0f} | {r['pytorch']:.0f} | {r['ratio']:.2f} |"
        )
    print("\n".join(table))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"rows": rows, "table": table}, indent=2))


if __name__ == "__main__":
    main()
