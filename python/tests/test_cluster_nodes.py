"""A real two-node Ray cluster on the loopback address (``ray start --head`` and a second
``ray start --address`` node, one CPU each), driven by ``python -m m4diffuser.cluster`` as a
user would: per-seed records against ``m4d eval``, and a driver killed mid-sweep that
resumes without redoing anything.

Ray gives a node the address of the interface of the default route, even when told
127.0.0.1, and refuses a multi-node cluster that it keeps on loopback. The cluster therefore
runs in a network namespace made for the test, whose only interface is loopback: there the
nodes, the workers and the drivers reach each other on 127.0.0.1 and nothing else. Token
authentication (Ray's default for ``ray start``) is kept, with a token made for the test.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from cluster_support import ROOT, SWEEP, deterministic, log_lines, m4d_eval

RAY = Path(sys.executable).parent / "ray"
PORT = 6379


class Namespace:
    """A network namespace with loopback up, and the environment its Ray processes share."""

    def __init__(self) -> None:
        self.name = f"m4d-ray-{os.getpid()}"
        # Ray's sessions, sockets and current-cluster file, apart from any other Ray here
        self.temp_dir = Path(tempfile.gettempdir()) / self.name
        for command in (["ip", "netns", "add", self.name], ["ip", "netns", "exec", self.name, "ip", "link", "set", "lo", "up"]):
            done = subprocess.run(command, capture_output=True, text=True, timeout=30)
            assert done.returncode == 0, f"{' '.join(command)}: {done.stderr.strip()} (the test needs root and iproute2)"
        self.env = {
            **os.environ,
            "RAY_USAGE_STATS_ENABLED": "0",
            "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "1",
            "RAY_AUTH_MODE": "token",
            "RAY_AUTH_TOKEN": secrets.token_hex(32),
        }

    def command(self, *args: str) -> list[str]:
        return ["ip", "netns", "exec", self.name, *args]

    def delete(self) -> None:
        subprocess.run(["ip", "netns", "delete", self.name], capture_output=True, timeout=30)
        shutil.rmtree(self.temp_dir, ignore_errors=True)


def nodes_alive(ns: Namespace, address: str) -> int:
    script = f"import ray; ray.init(address={address!r}, log_to_driver=False); print(sum(n['Alive'] for n in ray.nodes()))"
    done = subprocess.run(ns.command(sys.executable, "-c", script), capture_output=True, text=True, timeout=120, env=ns.env)
    return int(done.stdout.strip().splitlines()[-1]) if done.returncode == 0 else 0


@pytest.fixture(scope="module")
def two_nodes():
    """The namespace and the head's address, with a second node joined; both nodes are
    stopped and the namespace deleted at the end."""
    ns = Namespace()
    address = f"127.0.0.1:{PORT}"
    nodes: list[subprocess.Popen] = []

    def start_node(*args: str) -> None:
        # --block keeps the node in this process's session: stopping it stops that node alone
        ray = [str(RAY), "start", "--node-ip-address", "127.0.0.1", "--num-cpus", "1", "--disable-usage-stats", *args, "--block"]
        nodes.append(
            subprocess.Popen(
                ns.command(*ray), env=ns.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
            )
        )

    try:
        deadline = time.monotonic() + 180
        start_node("--head", "--port", str(PORT), "--include-dashboard", "false", "--temp-dir", str(ns.temp_dir))
        while nodes_alive(ns, address) < 1:
            assert time.monotonic() < deadline and nodes[0].poll() is None, "the head node did not start"
            time.sleep(1)
        start_node("--address", address)
        while nodes_alive(ns, address) < 2:
            assert time.monotonic() < deadline and nodes[1].poll() is None, "the second node did not join"
            time.sleep(1)
        yield ns, address
    finally:
        for node in reversed(nodes):
            os.killpg(node.pid, signal.SIGTERM)
            try:
                node.wait(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(node.pid, signal.SIGKILL)
        ns.delete()


def driver(cluster: tuple[Namespace, str], out: Path, *extra: str) -> subprocess.Popen:
    ns, address = cluster
    args = ["eval", "--address", address, "--tasks", ",".join(SWEEP["tasks"]), "--agents", ",".join(SWEEP["agents"])]
    args += ["--trials", str(SWEEP["trials"]), "--out", str(out), *extra]
    return subprocess.Popen(
        ns.command(sys.executable, "-m", "m4diffuser.cluster", *args),
        cwd=ROOT,
        env=ns.env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def test_two_nodes_give_m4d_evals_records(two_nodes, tmp_path):
    assert nodes_alive(*two_nodes) == 2
    expected = m4d_eval(tmp_path / "m4d", **SWEEP)
    run = driver(two_nodes, tmp_path / "ray")
    stdout, stderr = run.communicate(timeout=600)
    assert run.returncode == 0, stderr
    assert "| Reaching (easy) | 100.0 | 0.0 |" in stdout and "6 episodes" in stdout
    assert deterministic(json.loads((tmp_path / "ray" / "results.json").read_text())) == deterministic(expected)


def test_a_killed_driver_resumes_without_redoing_finished_episodes(two_nodes, tmp_path):
    expected = m4d_eval(tmp_path / "m4d", **SWEEP)
    out = tmp_path / "ray"
    first = driver(two_nodes, out)
    deadline = time.monotonic() + 300
    while len(log_lines(out)) < 2 and first.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(first.pid, signal.SIGKILL)
    first.wait(timeout=60)
    before = log_lines(out)
    assert 2 <= len(before) < 6, f"the driver was to be killed mid-sweep; the log had {len(before)} records"
    # without --resume the folder is refused and left as it was
    refused = driver(two_nodes, out)
    _, stderr = refused.communicate(timeout=300)
    assert refused.returncode == 2 and "--resume" in stderr
    assert log_lines(out) == before
    second = driver(two_nodes, out, "--resume")
    _, stderr = second.communicate(timeout=600)
    assert second.returncode == 0, stderr
    after = log_lines(out)
    assert after[: len(before)] == before, "records finished before the kill were changed"
    keys = [(r["task"], r["agent"], r["trial"]) for r in map(json.loads, after)]
    assert len(keys) == len(set(keys)) == 6, keys
    assert deterministic(json.loads((out / "results.json").read_text())) == deterministic(expected)
