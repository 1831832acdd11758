"""What the cluster tests share: the reference runs of the ``m4d`` binary and comparisons."""

from __future__ import annotations

import json
import os
import signal
import subprocess
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
M4D = ROOT / "target" / "release" / "m4d"

#: A sweep small enough for two cores: two built-in agents, three trials of the easy reach.
SWEEP = {"tasks": ["reach-easy"], "agents": ["expert", "planner"], "trials": 3}


def m4d(*args: str) -> str:
    """Runs the ``m4d`` binary that ``make test`` builds; fails the test on an error."""
    done = subprocess.run([str(M4D), *args], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"m4d {' '.join(args)} failed:\n{done.stderr}"
    return done.stdout


def m4d_eval(out: Path, tasks: list[str], agents: list[str], trials: int, jobs: int = 2) -> list[dict[str, Any]]:
    """The records of ``m4d eval`` for the sweep, from its ``results.json``."""
    m4d(
        "eval",
        "--tasks",
        ",".join(tasks),
        "--agents",
        ",".join(agents),
        "--trials",
        str(trials),
        "--jobs",
        str(jobs),
        "--out",
        str(out),
    )
    return json.loads((out / "results.json").read_text())


def deterministic(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The records without the wall-clock time, which no two runs share."""
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in records]


def log_lines(folder: Path) -> list[str]:
    """The lines of a sweep folder's ``results.jsonl``."""
    path = folder / "results.jsonl"
    return path.read_text().splitlines() if path.exists() else []


def actor_pids(class_name: str, running: bool) -> list[int]:
    """The processes of Ray actors of ``class_name`` (their titles are ``ray::NAME`` when idle
    and ``ray::NAME.method`` while they run a method), only the running ones if asked."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            title = (entry / "cmdline").read_bytes().split(b"\0")[0].decode(errors="replace")
        except OSError:
            continue
        if title.startswith(f"ray::{class_name}") and (not running or title.startswith(f"ray::{class_name}.")):
            pids.append(int(entry.name))
    return pids


def kill(pid: int) -> None:
    """kill -9."""
    os.kill(pid, signal.SIGKILL)
