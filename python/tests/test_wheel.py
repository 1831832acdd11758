"""The wheel installs like one: built by `make wheel`'s command, installed into a fresh venv in
another folder with pip (which brings MuJoCo's own wheel as a dependency), it imports, resets,
steps and renders there with the checkout out of reach, loads the installed mujoco package's
libmujoco, and carries no absolute runpath. Policy names fail with a message that names where
they are looked up, and resolve through ``M4D_CHECKPOINTS``."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PYPROJECT = ROOT / "python" / "pyproject.toml"

SCRIPT = r"""
import json, os, sys
import gymnasium as gym
import numpy as np
import m4diffuser

env = gym.make("m4diffuser/PickPlaceEasy-v0", render_mode="rgb_array", image_size=32)
obs, info = env.reset(seed=3)
obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
frame = env.render()
env.close()
maps = [line.split()[-1] for line in open("/proc/self/maps") if "libmujoco" in line]
try:
    m4diffuser.PolicyAgent("m4diffuser")
    missing = None
except m4diffuser.ConfigError as e:
    missing = str(e)
print(json.dumps({
    "module": m4diffuser.__file__,
    "rgb": list(obs["rgb"]["wrist"].shape),
    "frame": list(frame.shape),
    "libmujoco": sorted(set(maps)),
    "missing": missing,
}))
"""


def build_wheel(out: Path) -> Path:
    """The wheel, built as `make wheel` builds it (cargo reuses the release build)."""
    maturin = ROOT / ".venv" / "bin" / "maturin"
    command = [str(maturin), "build", "--release", "--auditwheel", "skip", "--compatibility", "linux", "--out", str(out)]
    subprocess.run(command, cwd=ROOT / "python", check=True, capture_output=True)
    wheels = sorted(out.glob("m4diffuser-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A fresh venv elsewhere with the wheel installed by pip, and the wheel's path."""
    base = tmp_path_factory.mktemp("wheel")
    wheel = build_wheel(base / "dist")
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    subprocess.run([*pip, str(wheel)], check=True, capture_output=True)
    return venv, wheel


def run_in(venv: Path, cwd: Path, **env: str) -> dict:
    clean = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "M4D_CHECKPOINTS", "LD_LIBRARY_PATH")}
    clean.update(env)
    done = subprocess.run(
        [str(venv / "bin" / "python"), "-c", SCRIPT], cwd=cwd, env=clean, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_wheel_runs_in_a_fresh_venv_with_mujocos_own_library(installed, tmp_path):
    venv, _ = installed
    report = run_in(venv, tmp_path)
    site = venv / "lib"
    assert Path(report["module"]).is_relative_to(site), report["module"]
    assert report["rgb"] == [32, 32, 3] and report["frame"][2] == 3 and report["frame"][0] > 0
    # the one libmujoco in the process is the mujoco wheel's in that venv, not the checkout's
    assert len(report["libmujoco"]) == 1, report["libmujoco"]
    library = Path(report["libmujoco"][0])
    assert library.is_relative_to(site) and library.parent.name == "mujoco", library
    assert not library.is_relative_to(ROOT)
    # a policy name without M4D_CHECKPOINTS and without a source tree says where it looked
    assert "M4D_CHECKPOINTS is not set" in report["missing"], report["missing"]


def test_policy_names_resolve_through_m4d_checkpoints(installed, tmp_path):
    venv, _ = installed
    report = run_in(venv, tmp_path, M4D_CHECKPOINTS=str(ROOT / "checkpoints"))
    assert report["missing"] is None or "needs the task" in report["missing"], report["missing"]


def test_the_wheel_has_no_absolute_runpath_and_depends_on_the_linked_mujoco(installed, tmp_path):
    _, wheel = installed
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        extension = next(n for n in names if re.search(r"_core.*\.so$", n))
        (tmp_path / "core.so").write_bytes(archive.read(extension))
        metadata = archive.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    assert not any("libmujoco" in n for n in names), "libmujoco must come from the mujoco wheel, not be bundled"
    dynamic = subprocess.run(["readelf", "-d", str(tmp_path / "core.so")], check=True, capture_output=True, text=True).stdout
    entries = [line.split("[")[1].rstrip("]") for line in dynamic.splitlines() if "RUNPATH" in line or "RPATH" in line]
    paths = [p for entry in entries for p in entry.split(":")]
    assert paths == ["$ORIGIN/../mujoco"], paths
    assert "libmujoco.so.3.17.0" in dynamic
    assert "Requires-Dist: mujoco==3.17.0" in metadata
    from m4diffuser import _mujoco_library

    assert f'"mujoco=={_mujoco_library.MUJOCO_VERSION}"' in PYPROJECT.read_text()
