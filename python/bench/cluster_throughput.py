"""Episodes per minute of one sweep run four ways in one process's lifetime: ``m4d eval`` on 1
and 2 threads, and ``m4diffuser.cluster.evaluate`` on a one-machine Ray cluster with 1 and 2
workers (actor start-up and env building included; Ray's own start is not, it happens once).

    .venv/bin/python python/bench/cluster_throughput.py --trials 10 --out out/cluster_bench.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# keep the one-machine cluster on the loopback address (see python/tests/conftest.py)
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")

import ray  # noqa: E402

from m4diffuser import cluster  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", default="reach-easy,pick-place-easy")
    parser.add_argument("--agents", default="expert,planner")
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    tasks, agents = args.tasks.split(","), args.agents.split(",")
    episodes = len(tasks) * len(agents) * args.trials
    rows = []
    with tempfile.TemporaryDirectory(prefix="m4d-cluster-bench-") as scratch:
        for jobs in (1, 2):
            out = Path(scratch) / f"m4d-{jobs}"
            started = time.monotonic()
            command = [str(ROOT / "target/release/m4d"), "eval", "--tasks", args.tasks, "--agents", args.agents]
            command += ["--trials", str(args.trials), "--jobs", str(jobs), "--out", str(out)]
            subprocess.run(command, check=True, capture_output=True, cwd=ROOT)
            rows.append(("m4d eval", jobs, time.monotonic() - started))
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        for workers in (1, 2):
            out = Path(scratch) / f"ray-{workers}"
            started = time.monotonic()
            cluster.evaluate(tasks, agents, args.trials, out=out, workers=workers)
            rows.append(("Ray cluster", workers, time.monotonic() - started))
        ray.shutdown()
    result = [
        {
            "runner": runner,
            "workers": n,
            "episodes": episodes,
            "wall_s": round(wall, 2),
            "episodes_per_min": round(60 * episodes / wall, 1),
        }
        for runner, n, wall in rows
    ]
    print("| runner | workers | episodes | wall (s) | episodes/min |\n|---|---:|---:|---:|---:|")
    for r in result:
        print(f"| {r['runner']} | {r['workers']} | {r['episodes']} | {r['wall_s']} | {r['episodes_per_min']} |")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
