"""Python overhead and native batching, measured against baselines in the same run.

1. ``M4DEnv.step`` (and through ``gymnasium.make``'s wrappers) against the Rust ``Env::step``
   that ``m4d bench`` times, both without rendering.
2. ``m4diffuser.make_vec`` (Rust threads, GIL released) against ``SyncVectorEnv`` with the same
   number of copies, with and without camera images.

Usage: .venv/bin/python python/bench/step_overhead.py [--out out/python_bench.json]
"""

import argparse
import functools
import json
import subprocess
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import m4diffuser

ROOT = Path(__file__).resolve().parents[2]


def median_step_us(step, steps=100, rounds=9):
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(steps):
            step()
        times.append((time.perf_counter() - start) / steps * 1e6)
    return float(np.median(times))


def rust_step_us():
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.json"
        subprocess.run(
            [str(ROOT / "target/release/m4d"), "bench", "--quick", "--sizes", "64", "--out", str(out)],
            check=True,
            capture_output=True,
        )
        return json.loads(out.read_text())["env_step"]["env_step_us_median"]


def python_step_us(wrapped):
    env = (
        gym.make("m4diffuser/TwoTable-v0", render=False, max_episode_steps=10**9) if wrapped else m4diffuser.M4DEnv(render=False)
    )
    env.reset(seed=0)
    action = np.zeros(12)
    action[10] = 1.0
    us = median_step_us(lambda: env.step(action))
    env.close()
    return us


def batched_steps_per_second(vec, steps=30):
    vec.reset(seed=0)
    actions = np.zeros((vec.num_envs, 12))
    actions[:, 10] = 1.0
    start = time.perf_counter()
    for _ in range(steps):
        vec.step(actions)
    rate = steps * vec.num_envs / (time.perf_counter() - start)
    vec.close()
    return rate


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "out/python_bench.json"))
    args = parser.parse_args()
    rust = rust_step_us()
    raw, wrapped = python_step_us(False), python_step_us(True)
    report = {
        "rust_env_step_us": rust,
        "python_env_step_us": raw,
        "python_gym_make_step_us": wrapped,
        "overhead_percent": (raw / rust - 1) * 100,
        "overhead_with_gym_wrappers_percent": (wrapped / rust - 1) * 100,
        "batched": [],
    }
    print(
        f"Env::step in Rust {rust:.1f} us; M4DEnv.step {raw:.1f} us ({report['overhead_percent']:+.1f} %); "
        f"through gym.make {wrapped:.1f} us ({report['overhead_with_gym_wrappers_percent']:+.1f} %)"
    )
    for render in (False, True):
        for n in (2, 4, 8):
            kwargs = {"render": render, "image_size": 64, "max_episode_steps": 10**9}
            native = batched_steps_per_second(m4diffuser.make_vec("m4diffuser/TwoTable-v0", n, **kwargs))
            make_one = functools.partial(gym.make, "m4diffuser/TwoTable-v0", **kwargs)
            sync = batched_steps_per_second(gym.vector.SyncVectorEnv([make_one] * n))
            report["batched"].append(
                {"num_envs": n, "render": render, "native_steps_per_s": native, "sync_steps_per_s": sync, "ratio": native / sync}
            )
            print(
                f"{n} envs, images {'on ' if render else 'off'}: native {native:7.1f} env steps/s, "
                f"SyncVectorEnv {sync:7.1f}: {native / sync:.2f}x"
            )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2))
    print(args.out)


if __name__ == "__main__":
    main()
