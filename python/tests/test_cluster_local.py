"""Sweeps and collections on a one-machine Ray cluster started in this process
(``ray.init(num_cpus=2)``), against ``m4d eval`` and ``m4d collect`` on the same seeds."""

from __future__ import annotations

import functools
import json
import threading
import time

import pytest
import ray
from cluster_support import SWEEP, actor_pids, deterministic, kill, log_lines, m4d, m4d_eval

import m4diffuser
from m4diffuser import cluster


@pytest.fixture(scope="module")
def local_cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """``m4d eval``'s folder for the shared sweep."""
    out = tmp_path_factory.mktemp("m4d-eval")
    m4d_eval(out, **SWEEP)
    return out


def test_a_cluster_sweep_gives_m4d_evals_records_and_files(local_cluster, reference, tmp_path):
    records = cluster.evaluate(**SWEEP, out=tmp_path)
    assert deterministic(records) == deterministic(json.loads((reference / "results.json").read_text()))
    assert len(log_lines(tmp_path)) == 6
    assert (tmp_path / "table.md").read_text() == (reference / "table.md").read_text()
    assert (tmp_path / "success.png").read_bytes() == (reference / "success.png").read_bytes()
    # evaluate(cluster=...) is the same sweep; a finished folder resumed runs nothing
    again = m4diffuser.evaluate(**SWEEP, out=tmp_path, resume=True, cluster="local")
    assert deterministic(again) == deterministic(records)
    assert len(log_lines(tmp_path)) == 6


def test_a_worker_killed_mid_episode_loses_only_that_episode(local_cluster, reference, tmp_path):
    finished = []
    sweep = threading.Thread(
        target=lambda: finished.append(cluster.evaluate(**SWEEP, out=tmp_path, progress=lambda n, total: None)),
        daemon=True,
    )
    sweep.start()
    killed = None
    deadline = time.monotonic() + 300
    while killed is None and sweep.is_alive() and time.monotonic() < deadline:
        running = actor_pids("_SweepActor", running=True)
        if running and len(log_lines(tmp_path)) >= 1:
            killed = running[0]
            kill(killed)
        time.sleep(0.02)
    sweep.join(timeout=600)
    assert killed is not None, "no worker was caught running an episode"
    assert finished, "the sweep did not finish after its worker was killed"
    lines = log_lines(tmp_path)
    keys = [(r["task"], r["agent"], r["trial"]) for r in map(json.loads, lines)]
    assert len(keys) == len(set(keys)) == 6, keys
    assert deterministic(finished[0]) == deterministic(json.loads((reference / "results.json").read_text()))


def test_a_cluster_collection_writes_m4d_collects_episode_files(local_cluster, tmp_path):
    # seeds 4 to 6 of the easy reach: the expert fails seed 5, which is skipped, not written
    options = ["--task", "reach-easy", "--size", "32", "--cameras", "wrist,front"]
    m4d("collect", *options, "--episodes", "3", "--seed", "4", "--out", str(tmp_path / "m4d"))
    expected = json.loads((tmp_path / "m4d" / "index.json").read_text())
    assert [e["seed"] for e in expected["episodes"]] == [4, 6]
    collect = functools.partial(cluster.collect, "reach-easy", out=tmp_path / "ray", seed=4, size=32, cameras=("wrist", "front"))
    assert collect(2) == {"episodes": 1, "written": 1, "failed": 1, "kept": 0}
    # resumed with one more seed: seed 4 is kept, 5 is tried again (and fails again), 6 is new
    assert collect(3, resume=True) == {"episodes": 2, "written": 1, "failed": 1, "kept": 1}
    index = json.loads((tmp_path / "ray" / "index.json").read_text())
    assert index == expected
    for entry in index["episodes"]:
        assert (tmp_path / "ray" / entry["file"]).read_bytes() == (tmp_path / "m4d" / entry["file"]).read_bytes()
    assert "episodes 2 (2 successful" in m4d("dataset", "info", str(tmp_path / "ray"))


def test_bad_input_is_refused_before_anything_runs(local_cluster, tmp_path):
    with pytest.raises(m4diffuser.ConfigError, match="unknown agent 'nobody'"):
        cluster.evaluate(tasks=["reach-easy"], agents=["nobody"], trials=1, out=tmp_path / "a")
    with pytest.raises(m4diffuser.ConfigError, match="reach-hard"):
        cluster.evaluate(tasks=["reach-hard"], trials=1, out=tmp_path / "b")
    with pytest.raises(ValueError, match="output folder"):
        cluster.evaluate(tasks=["reach-easy"], trials=1)
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "notes.txt").write_text("mine")
    with pytest.raises(m4diffuser.ConfigError, match="not empty"):
        cluster.evaluate(tasks=["reach-easy"], trials=1, out=tmp_path / "c")
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == ["notes.txt"]
    with pytest.raises(m4diffuser.ConfigError, match="--size"):
        cluster.collect("reach-easy", 1, tmp_path / "d", size=0)
    with pytest.raises(ValueError, match="episodes"):
        cluster.collect("reach-easy", 0, tmp_path / "e")
