"""The LeRobotDataset v3.0 export of a small collected dataset, read back with pyarrow, pandas
and a video decoder (PyAV) as LeRobot reads it: every frame against the source images, every
count, index and timestamp consistent."""

from __future__ import annotations

import json
import os
import subprocess
import time
from fractions import Fraction

import av
import numpy as np
import pandas
import pyarrow.parquet as pq
import pytest
from cluster_support import M4D, m4d

import m4diffuser
from m4diffuser import _core, lerobot

CAMERAS = ("wrist", "front")


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    """Two datasets of two tasks at 32 px (reach-easy seeds 0-1, pick-place-easy seed 0)."""
    root = tmp_path_factory.mktemp("collected")
    for task, episodes in (("reach-easy", 2), ("pick-place-easy", 1)):
        m4d(
            "collect",
            "--task",
            task,
            "--episodes",
            str(episodes),
            "--size",
            "32",
            "--cameras",
            ",".join(CAMERAS),
            "--out",
            str(root / task),
        )
    return [root / "reach-easy", root / "pick-place-easy"]


def decode(path):
    """Every frame of an mp4 as (pts in seconds, RGB array)."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        return [(float(frame.pts * stream.time_base), frame.to_ndarray(format="rgb24")) for frame in container.decode(stream)]


def test_the_export_reads_back_as_the_source(source, tmp_path):
    out = tmp_path / "lerobot"
    info = lerobot.export(source, out)
    assert json.loads((out / "meta" / "info.json").read_text()) == info
    assert info["codebase_version"] == "v3.0" and info["fps"] == 10
    sources = [(s, json.loads(_core.dataset_index(str(s)))) for s in source]
    episodes = [(s, e["seed"], e["steps"], index["spec"]["task"]) for s, index in sources for e in index["episodes"]]
    assert info["total_episodes"] == len(episodes) == 3
    assert info["total_frames"] == sum(steps for _, _, steps, _ in episodes)
    assert info["total_tasks"] == 2

    tasks = pandas.read_parquet(out / "meta" / "tasks.parquet")
    assert list(tasks.index) == ["reach-easy", "pick-place-easy"] and list(tasks["task_index"]) == [0, 1]
    data = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet")
    non_video = [k for k, f in info["features"].items() if f["dtype"] != "video"]
    assert data.column_names == non_video
    assert data.num_rows == info["total_frames"]
    assert data["index"].to_pylist() == list(range(data.num_rows))
    meta = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert [row["episode_index"] for row in meta] == [0, 1, 2]

    videos = {c: decode(out / f"videos/observation.images.{c}/chunk-000/file-000.mp4") for c in CAMERAS}
    for camera in CAMERAS:
        assert len(videos[camera]) == info["total_frames"]
        # constant frame rate from 0: frame k at k / fps, as LeRobot's decoder requires (1e-4 s)
        assert all(abs(pts - k / 10) < 1e-4 for k, (pts, _) in enumerate(videos[camera]))
    errors = []
    for row, (folder, seed, steps, task) in zip(meta, episodes, strict=True):
        episode = _core.read_episode(str(folder), seed)
        start, end = row["dataset_from_index"], row["dataset_to_index"]
        assert (row["length"], end - start, row["tasks"]) == (steps, steps, [task])
        rows = data.slice(start, steps).to_pydict()
        assert set(rows["episode_index"]) == {row["episode_index"]}
        assert rows["frame_index"] == list(range(steps))
        assert rows["task_index"] == [list(tasks.index).index(task)] * steps
        np.testing.assert_allclose(rows["timestamp"], np.arange(steps) / 10, atol=1e-6)
        np.testing.assert_array_equal(np.array(rows["observation.state"], dtype=np.float32), episode["proprio"])
        np.testing.assert_array_equal(np.array(rows["action"], dtype=np.float32), episode["ee_goal"])
        np.testing.assert_array_equal(np.array(rows["action.joint_velocity"], dtype=np.float32), episode["joint_velocity"])
        for camera in CAMERAS:
            key = f"videos/observation.images.{camera}"
            assert row[f"{key}/from_timestamp"] == pytest.approx(start / 10)
            assert row[f"{key}/to_timestamp"] == pytest.approx(end / 10)
            for k in range(steps):
                # LeRobot reads frame k of the episode at from_timestamp + timestamp
                pts, frame = videos[camera][round((row[f"{key}/from_timestamp"] + rows["timestamp"][k]) * 10)]
                assert abs(pts - (start + k) / 10) < 1e-4
                errors.append(np.abs(frame.astype(int) - episode["rgb"][camera][k].astype(int)).mean())
    # AV1 at LeRobot's crf 30 on 32 px images: a few grey levels on average (the wrist view most)
    assert np.mean(errors) < 6.0 and np.max(errors) < 24.0, (np.mean(errors), np.max(errors))

    stats = json.loads((out / "meta" / "stats.json").read_text())
    assert set(stats) == set(info["features"])
    state = np.array(data["observation.state"].to_pylist())
    np.testing.assert_allclose(stats["observation.state"]["min"], state.min(axis=0), rtol=1e-6)
    np.testing.assert_allclose(stats["observation.state"]["mean"], state.mean(axis=0), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(stats["observation.state"]["std"], state.std(axis=0), rtol=1e-4, atol=1e-6)
    assert stats["observation.state"]["count"] == [info["total_frames"]]
    image = np.array(stats["observation.images.front"]["mean"])
    assert image.shape == (3, 1, 1) and 0.0 < image.min() and image.max() < 1.0
    for name in ("q01", "q10", "q50", "q90", "q99"):
        assert name in stats["action"]


def test_bad_exports_are_refused_and_leave_nothing(source, tmp_path):
    taken = tmp_path / "taken"
    taken.mkdir()
    with pytest.raises(m4diffuser.ConfigError, match="already exists"):
        lerobot.export(source, taken)
    with pytest.raises(m4diffuser.ConfigError, match="codec 'mpeg2'"):
        lerobot.export(source, tmp_path / "a", codec="mpeg2")
    with pytest.raises(m4diffuser.ConfigError, match="index.json"):
        lerobot.export([tmp_path / "nothing"], tmp_path / "b")
    other = tmp_path / "other-size"
    m4d("collect", "--task", "reach-easy", "--episodes", "1", "--size", "24", "--cameras", ",".join(CAMERAS), "--out", str(other))
    with pytest.raises(m4diffuser.ConfigError, match="image_size"):
        lerobot.export([source[0], other], tmp_path / "c")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other-size", "taken"]


def test_a_short_first_episode_exports_at_the_default_codec(source, tmp_path):
    # ten teleoperated steps: too few for the AV1 encoder to emit a packet before the next episode
    script = tmp_path / "ten-steps.txt"
    script.write_text("0 0 0 0 0 0 1 0\n" * 10 + "save\n")
    short = tmp_path / "short"
    m4d(
        "teleop",
        "--task",
        "reach-easy",
        "--device",
        f"script:{script}",
        "--size",
        "32",
        "--cameras",
        ",".join(CAMERAS),
        "--record",
        str(short),
    )
    info = lerobot.export([short, source[0]], tmp_path / "out")
    assert info["total_episodes"] == 3
    frames = decode(tmp_path / "out" / "videos/observation.images.wrist/chunk-000/file-000.mp4")
    assert len(frames) == info["total_frames"]


def test_h264_is_an_option(source, tmp_path):
    info = lerobot.export(source[:1], tmp_path / "h264", codec="h264", crf=18)
    frames = decode(tmp_path / "h264" / "videos/observation.images.front/chunk-000/file-000.mp4")
    assert len(frames) == info["total_frames"] and info["features"]["observation.images.front"]["info"]["video.codec"] == "h264"
    assert Fraction(frames[1][0]).limit_denominator(100) == Fraction(1, 10)


def test_m4d_dataset_export_runs_the_same_export(source, tmp_path):
    m4d("dataset", "export", str(source[0]), "--format", "lerobot", "--out", str(tmp_path / "cli"))
    lerobot.export(source[0], tmp_path / "py")
    for name in ("meta/info.json", "meta/stats.json", "data/chunk-000/file-000.parquet"):
        assert (tmp_path / "cli" / name).read_bytes() == (tmp_path / "py" / name).read_bytes(), name


def test_an_out_whose_parent_is_a_file_is_named(source, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    with pytest.raises(m4diffuser.ConfigError, match="a-file is a file, not a folder"):
        lerobot.export(source, blocker / "sub" / "out")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


def test_a_staging_folder_left_by_a_killed_export_is_removed_by_the_next(source, tmp_path):
    gone = subprocess.Popen(["true"])
    gone.wait()
    abandoned = tmp_path / ".out.abc123"
    abandoned.mkdir()
    (abandoned / lerobot.STAGING_OWNER).write_text(str(gone.pid))
    running = tmp_path / ".out.def456"
    running.mkdir()
    (running / lerobot.STAGING_OWNER).write_text(str(os.getpid()))
    lerobot.export(source[0], tmp_path / "out", codec="h264")
    assert sorted(p.name for p in tmp_path.iterdir()) == [".out.def456", "out"]


def wait_for_staging(parent, name, process):
    """The staging folder of an export to ``parent/name`` once the process has made it."""
    for _ in range(12000):
        found = [p for p in parent.glob(f".{name}.*") if (p / lerobot.STAGING_OWNER).exists()]
        if found or process.poll() is not None:
            return found
        time.sleep(0.005)
    return []


def test_m4d_dataset_export_from_another_folder_and_killed_leaves_nothing(source, tmp_path):
    # from another working folder, without M4D_PYTHON: the checkout's interpreter is found
    env = {k: v for k, v in os.environ.items() if k not in ("M4D_PYTHON", "PYTHONPATH")}
    export = [str(M4D), "dataset", "export", str(source[0]), "--format", "lerobot", "--codec", "h264"]
    done = subprocess.run([*export, "--out", str(tmp_path / "elsewhere")], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "elsewhere" / "meta" / "info.json").is_file()
    # an interpreter without the package: named, with what to set
    bare = subprocess.run(
        [*export, "--out", str(tmp_path / "bare")], env={**env, "M4D_PYTHON": "/usr/bin/python3"}, capture_output=True, text=True
    )
    assert bare.returncode == 1 and "cannot import the exporter m4diffuser.lerobot" in bare.stderr, bare.stderr
    assert "M4D_PYTHON" in bare.stderr and not (tmp_path / "bare").exists()
    # m4d killed mid-export: its Python child goes too, and takes its staging folder with it
    # (at LeRobot's AV1 codec, slower to encode than h264, so the kill comes mid-export)
    av1 = export[: export.index("--codec")]
    m4d_process = subprocess.Popen([*av1, "--out", str(tmp_path / "killed")], env=env, stderr=subprocess.DEVNULL)
    staging = wait_for_staging(tmp_path, "killed", m4d_process)
    m4d_process.kill()
    m4d_process.wait()
    assert staging, "the export made its staging folder"

    def exporters():
        return subprocess.run(["pgrep", "-f", str(tmp_path / "killed")], capture_output=True, text=True).stdout

    for _ in range(400):
        if not staging[0].exists() and not exporters():
            break
        time.sleep(0.05)
    assert not staging[0].exists() and not (tmp_path / "killed").exists()
    assert exporters() == "", "an orphaned exporter"
