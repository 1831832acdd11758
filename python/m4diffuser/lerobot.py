"""Export of recorded demonstration datasets to LeRobotDataset v3.0, the format LeRobot trains
from: ``meta/info.json``, ``meta/tasks.parquet``, ``meta/episodes/chunk-000/file-000.parquet``,
``meta/stats.json``, ``data/chunk-XXX/file-XXX.parquet`` and one mp4 per camera under
``videos/observation.images.<camera>/chunk-XXX/file-XXX.mp4``, episodes back to back (a frame
of an episode sits at the episode's ``from_timestamp`` plus its ``timestamp``).

Features: ``observation.images.<camera>`` (video), ``observation.state`` (the 19 proprio
values, named), ``action`` (the ``ee_goal`` labels: TCP position, quaternion w x y z,
gripper, camera pan), ``action.joint_velocity`` (the joint-velocity labels), and LeRobot's
``timestamp``, ``frame_index``, ``episode_index``, ``index``, ``task_index``; a task string per
source task. Several datasets (e.g. one per task) export into one LeRobot dataset when their
cameras, image size and step period agree.

Needs the ``lerobot`` extra (``pip install 'm4diffuser[lerobot]'``: pyarrow, pandas, av). From
the command line::

    python -m m4diffuser.lerobot export data/pick-place-easy-32 --out out/lerobot/pick-place-easy
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import sys
import tempfile
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from m4diffuser import _core
from m4diffuser.errors import ConfigError

CODEBASE_VERSION = "v3.0"
#: The file in a staging folder that names the exporting process, so that a later export can
#: tell an abandoned staging folder from a running one's.
STAGING_OWNER = ".m4d-export-pid"
#: Files per chunk folder, and the size at which a data or video file is closed (LeRobot's).
CHUNKS_SIZE = 1000
DATA_FILE_SIZE_MB = 100
VIDEO_FILE_SIZE_MB = 200
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
#: Names of the ``ee_goal`` and ``joint_velocity`` label values, in order.
EE_GOAL_NAMES = ["tcp_x", "tcp_y", "tcp_z", "tcp_qw", "tcp_qx", "tcp_qy", "tcp_qz", "gripper", "cam_angle"]
JOINT_VELOCITY_NAMES = ["base_vx", "base_vy", "base_wz", *(f"dq{k}" for k in range(1, 8)), "gripper", "cam_rate"]
#: Codecs a user may choose (LeRobot's default first); the encoder options of each.
CODECS = {
    "libsvtav1": lambda g, crf: {"g": str(g), "crf": str(crf), "preset": "12", "svtav1-params": "fast-decode=0"},
    "libaom-av1": lambda g, crf: {"g": str(g), "crf": str(crf), "cpu-used": "8"},
    "h264": lambda g, crf: {"g": str(g), "crf": str(crf)},
}


def _deps() -> tuple[Any, Any, Any, Any]:
    try:
        import av
        import pandas
        import pyarrow
        import pyarrow.parquet
    except ImportError as missing:
        raise ConfigError(f"the LeRobot export needs {missing.name}: pip install 'm4diffuser[lerobot]'") from None
    return av, pandas, pyarrow, pyarrow.parquet


def _chunk_file(k: int) -> dict[str, int]:
    return {"chunk_index": k // CHUNKS_SIZE, "file_index": k % CHUNKS_SIZE}


def _stats(values: np.ndarray) -> dict[str, np.ndarray]:
    """LeRobot's statistics of ``values`` (frames x dims) over the frames."""
    stats = {
        "min": values.min(axis=0),
        "max": values.max(axis=0),
        "mean": values.mean(axis=0),
        "std": values.std(axis=0),
        "count": np.array([len(values)]),
    }
    for q in QUANTILES:
        stats[f"q{int(round(q * 100)):02d}"] = np.quantile(values, q, axis=0)
    return stats


def _image_stats(frames: np.ndarray) -> dict[str, np.ndarray]:
    """Per-channel statistics of ``frames`` (frames x H x W x 3 uint8) on [0, 1], shaped
    (3, 1, 1), counted in frames."""
    stats = _stats(frames.reshape(-1, 3).astype(np.float64) / 255.0)
    stats["count"] = np.array([len(frames)])
    return {k: v if k == "count" else v.reshape(3, 1, 1) for k, v in stats.items()}


def _aggregate(per_episode: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Frame-weighted statistics over episodes, as LeRobot aggregates them (quantiles as the
    frame-weighted mean of the episodes')."""
    counts = np.array([s["count"][0] for s in per_episode], dtype=np.float64)
    weights = counts / counts.sum()

    def weighted(key: str) -> np.ndarray:
        return sum(w * s[key] for w, s in zip(weights, per_episode, strict=True))

    mean = weighted("mean")
    second = sum(w * (s["std"] ** 2 + s["mean"] ** 2) for w, s in zip(weights, per_episode, strict=True))
    out = {
        "min": np.min([s["min"] for s in per_episode], axis=0),
        "max": np.max([s["max"] for s in per_episode], axis=0),
        "mean": mean,
        "std": np.sqrt(np.maximum(second - mean**2, 0.0)),
        "count": np.array([int(counts.sum())]),
    }
    for q in QUANTILES:
        key = f"q{int(round(q * 100)):02d}"
        out[key] = weighted(key)
    return out


def _as_lists(stats: dict[str, np.ndarray]) -> dict[str, Any]:
    return {k: np.asarray(v).tolist() for k, v in stats.items()}


class _VideoWriter:
    """One camera's mp4 files: frames appended episode after episode at constant rate (frame
    k of a file at pts k, time base 1/fps); a file is closed once it passes the size limit."""

    def __init__(self, av: Any, root: Path, key: str, fps: int, size: tuple[int, int], codec: str, g: int, crf: int):
        self._av, self._root, self._key, self._fps, self._size = av, root, key, fps, size
        self._options = CODECS[codec](g, crf)
        self._codec = codec
        self._file_number = -1
        self._container: Any = None
        self._open_next()

    def _open_next(self) -> None:
        self.close()
        self._file_number += 1
        self.location = _chunk_file(self._file_number)
        self.path = self._root / VIDEO_PATH.format(video_key=self._key, **self.location)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._container = self._av.open(str(self.path), mode="w")
        stream = self._container.add_stream(self._codec, rate=self._fps, options=self._options)
        stream.width, stream.height = self._size
        stream.pix_fmt = "yuv420p"
        stream.time_base = Fraction(1, self._fps)
        self._stream = stream
        self.frames = 0

    def add_episode(self, frames: np.ndarray) -> tuple[dict[str, int], float, float]:
        """Appends an episode's frames; returns its file's location and its from/to timestamps."""
        if self.frames and self._bytes_written() > VIDEO_FILE_SIZE_MB * 1024 * 1024:
            self._open_next()
        start = self.frames
        for image in frames:
            frame = self._av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")
            frame.pts = self.frames
            frame.time_base = Fraction(1, self._fps)
            self._container.mux(self._stream.encode(frame))
            self.frames += 1
        return dict(self.location), start / self._fps, self.frames / self._fps

    def _bytes_written(self) -> int:
        """The size of the file so far: none until the encoder has given its first packet (an
        AV1 encoder holds the frames of a short episode back for its look-ahead)."""
        return self.path.stat().st_size if self.path.exists() else 0

    def close(self) -> None:
        if self._container is not None:
            self._container.mux(self._stream.encode(None))
            self._container.close()
            self._container = None


def _read_sources(sources: Sequence[str | os.PathLike[str]]) -> list[tuple[Path, dict[str, Any]]]:
    indexes = [(Path(s), json.loads(_core.dataset_index(os.fspath(s)))) for s in sources]
    if not indexes:
        raise ValueError("no dataset to export")
    first = indexes[0][1]["spec"]
    for path, index in indexes:
        spec = index["spec"]
        for field in ("cameras", "image_size", "env_dt"):
            if spec[field] != first[field]:
                raise ConfigError(
                    f"{path}: {field} {spec[field]} differs from {indexes[0][0]}'s {first[field]}; "
                    "datasets exported together must share cameras, image size and step period"
                )
        if not index["episodes"]:
            raise ConfigError(f"{path}: the dataset has no episodes")
    return indexes


def export(
    sources: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    codec: str = "libsvtav1",
    crf: int = 30,
    g: int = 2,
    robot_type: str = "darko",
) -> dict[str, Any]:
    """Exports the dataset folder(s) ``sources`` (as ``m4d collect`` writes them) to a
    LeRobotDataset v3.0 in ``out``, which must not exist yet (it appears whole: the export is
    written beside it and renamed at the end). Videos use ``codec`` (``libsvtav1`` as LeRobot
    does, ``libaom-av1`` or ``h264``) at ``crf``, a keyframe every ``g`` frames. Returns the
    dataset's ``info.json`` as a dict."""
    av, pandas, pyarrow, parquet = _deps()
    os.environ.setdefault("SVT_LOG", "1")  # SVT-AV1 prints its configuration otherwise
    if codec not in CODECS:
        raise ConfigError(f"codec '{codec}': expected one of {', '.join(CODECS)}")
    if not 0 <= crf <= 63 or g < 1:
        raise ValueError(f"crf must lie in 0 to 63 and g be at least 1, got crf={crf}, g={g}")
    if isinstance(sources, (str, os.PathLike)):
        sources = [sources]
    out = Path(out)
    if out.exists():
        raise ConfigError(f"{out}: already exists; the export writes a new folder")
    indexes = _read_sources(sources)
    spec = indexes[0][1]["spec"]
    fps = round(1.0 / spec["env_dt"])
    if abs(fps * spec["env_dt"] - 1.0) > 1e-9:
        raise ConfigError(f"step period {spec['env_dt']} s is not a whole number of frames per second")
    width, height = spec["image_size"]
    cameras = spec["cameras"]
    video_keys = [f"observation.images.{c}" for c in cameras]
    tasks = list(dict.fromkeys(index["spec"]["task"] for _, index in indexes))
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        blocker = next(p for p in (out.parent, *out.parent.parents) if p.exists())
        raise ConfigError(f"{out}: cannot create its parent folder: {blocker} is a file, not a folder") from None
    except OSError as error:
        raise ConfigError(f"{out}: cannot create its parent folder {out.parent} ({error.strerror})") from None
    _remove_abandoned_staging(out)
    # an interrupt or SIGTERM waits until the staging folder is marked with its owner, so that
    # the folder is always cleaned up, or left marked for a later export to remove
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
        try:
            (staging / STAGING_OWNER).write_text(str(os.getpid()))
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)
    try:
        info = _write(
            av, pandas, pyarrow, parquet, staging, indexes, tasks, fps, (width, height), video_keys, codec, crf, g, robot_type
        )
        (staging / "meta" / "info.json").write_text(json.dumps(info, indent=4))
        (staging / STAGING_OWNER).unlink()
        os.replace(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return info


def _remove_abandoned_staging(out: Path) -> None:
    """Removes the staging folders (``.<out name>.<random>``) of earlier exports to ``out``
    whose process is gone (killed before it could clean up); those of a running export stay."""
    for staging in out.parent.glob(f".{out.name}.*"):
        try:
            owner = int((staging / STAGING_OWNER).read_text())
        except (OSError, ValueError):
            continue  # not a staging folder of this exporter
        if not _process_alive(owner):
            shutil.rmtree(staging, ignore_errors=True)
            print(f"removed {staging}, left by an export (process {owner}) that was killed", file=sys.stderr)


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _write(
    av, pandas, pyarrow, parquet, root, indexes, tasks, fps, size, video_keys, codec, crf, g, robot_type
) -> dict[str, Any]:
    width, height = size
    vector_features = {
        "observation.state": _core.proprio_value_names(),
        "action": EE_GOAL_NAMES,
        "action.joint_velocity": JOINT_VELOCITY_NAMES,
    }
    schema = pyarrow.schema(
        [(k, pyarrow.list_(pyarrow.float32(), len(names))) for k, names in vector_features.items()]
        + [("timestamp", pyarrow.float32())]
        + [(k, pyarrow.int64()) for k in ("frame_index", "episode_index", "index", "task_index")]
    )
    videos = {key: _VideoWriter(av, root, key, fps, size, codec, g, crf) for key in video_keys}
    data_file, data_writer, data_path = -1, None, None
    episode_rows: list[dict[str, Any]] = []
    episode_stats: list[dict[str, dict[str, np.ndarray]]] = []
    total = 0
    try:
        for source, index in indexes:
            task_index = tasks.index(index["spec"]["task"])
            for entry in index["episodes"]:
                episode = _core.read_episode(os.fspath(source), entry["seed"])
                steps = len(episode["phase"])
                episode_index = len(episode_rows)
                if data_writer is None or data_path.stat().st_size > DATA_FILE_SIZE_MB * 1024 * 1024:
                    if data_writer is not None:
                        data_writer.close()
                    data_file += 1
                    data_path = root / DATA_PATH.format(**_chunk_file(data_file))
                    data_path.parent.mkdir(parents=True, exist_ok=True)
                    data_writer = parquet.ParquetWriter(data_path, schema, compression="snappy")
                columns = {
                    "observation.state": episode["proprio"],
                    "action": episode["ee_goal"],
                    "action.joint_velocity": episode["joint_velocity"],
                }
                frame_index = np.arange(steps, dtype=np.int64)
                scalars = {
                    "timestamp": (frame_index / fps).astype(np.float32),
                    "frame_index": frame_index,
                    "episode_index": np.full(steps, episode_index, dtype=np.int64),
                    "index": np.arange(total, total + steps, dtype=np.int64),
                    "task_index": np.full(steps, task_index, dtype=np.int64),
                }
                arrays = [
                    pyarrow.FixedSizeListArray.from_arrays(pyarrow.array(v.reshape(-1), pyarrow.float32()), v.shape[1])
                    for v in columns.values()
                ] + [pyarrow.array(v) for v in scalars.values()]
                data_writer.write_table(pyarrow.Table.from_arrays(arrays, schema=schema))
                stats = {k: _stats(v.astype(np.float64)) for k, v in columns.items()}
                stats |= {k: _stats(v.astype(np.float64).reshape(-1, 1)) for k, v in scalars.items()}
                row: dict[str, Any] = {
                    "episode_index": episode_index,
                    "tasks": [tasks[task_index]],
                    "length": steps,
                    "data/chunk_index": _chunk_file(data_file)["chunk_index"],
                    "data/file_index": _chunk_file(data_file)["file_index"],
                    "dataset_from_index": total,
                    "dataset_to_index": total + steps,
                }
                for key, camera in zip(video_keys, json.loads(episode["meta"])["cameras"], strict=True):
                    frames = episode["rgb"][camera]
                    location, start, end = videos[key].add_episode(frames)
                    row[f"videos/{key}/chunk_index"] = location["chunk_index"]
                    row[f"videos/{key}/file_index"] = location["file_index"]
                    row[f"videos/{key}/from_timestamp"] = start
                    row[f"videos/{key}/to_timestamp"] = end
                    stats[key] = _image_stats(frames)
                for feature, values in stats.items():
                    for name, value in values.items():
                        row[f"stats/{feature}/{name}"] = np.asarray(value).tolist()
                row["meta/episodes/chunk_index"] = 0
                row["meta/episodes/file_index"] = 0
                episode_rows.append(row)
                episode_stats.append(stats)
                total += steps
    finally:
        if data_writer is not None:
            data_writer.close()
        for video in videos.values():
            video.close()
    episodes_path = root / "meta" / "episodes" / "chunk-000" / "file-000.parquet"
    episodes_path.parent.mkdir(parents=True, exist_ok=True)
    parquet.write_table(pyarrow.Table.from_pylist(episode_rows), episodes_path, compression="snappy")
    pandas.DataFrame({"task_index": range(len(tasks))}, index=pandas.Index(tasks, name="task")).to_parquet(
        root / "meta" / "tasks.parquet"
    )
    features = list(episode_stats[0])
    stats_json = {f: _as_lists(_aggregate([s[f] for s in episode_stats])) for f in features}
    (root / "meta" / "stats.json").write_text(json.dumps(stats_json, indent=4))
    video_info = {
        "video.height": height,
        "video.width": width,
        "video.codec": "av1" if "av1" in codec else codec,
        "video.pix_fmt": "yuv420p",
        "video.is_depth_map": False,
        "video.fps": fps,
        "video.channels": 3,
        "has_audio": False,
        "video.g": g,
        "video.crf": crf,
    }
    feature_info: dict[str, Any] = {
        key: {
            "dtype": "video",
            "shape": [height, width, 3],
            "names": ["height", "width", "channels"],
            "info": {"is_depth_map": False, **video_info},
        }
        for key in video_keys
    }
    feature_info |= {k: {"dtype": "float32", "shape": [len(names)], "names": names} for k, names in vector_features.items()}
    feature_info |= {"timestamp": {"dtype": "float32", "shape": [1], "names": None}}
    feature_info |= {
        k: {"dtype": "int64", "shape": [1], "names": None} for k in ("frame_index", "episode_index", "index", "task_index")
    }
    return {
        "codebase_version": CODEBASE_VERSION,
        "fps": fps,
        "features": feature_info,
        "total_episodes": len(episode_rows),
        "total_frames": total,
        "total_tasks": len(tasks),
        "chunks_size": CHUNKS_SIZE,
        "data_files_size_in_mb": DATA_FILE_SIZE_MB,
        "video_files_size_in_mb": VIDEO_FILE_SIZE_MB,
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH,
        "robot_type": robot_type,
        "splits": {"train": f"0:{len(episode_rows)}"},
    }


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m m4diffuser.lerobot export DIR [DIR ...] --out OUT``."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m m4diffuser.lerobot", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    ex = commands.add_parser("export", help="export recorded datasets to a LeRobotDataset v3.0")
    ex.add_argument("sources", nargs="+", help="dataset folders written by m4d collect")
    ex.add_argument("--out", required=True, help="the new LeRobot dataset folder")
    ex.add_argument("--codec", default="libsvtav1", choices=list(CODECS))
    ex.add_argument("--crf", type=int, default=30)
    ex.add_argument("--g", type=int, default=2, help="a keyframe every G frames")
    args = parser.parse_args(argv)
    from m4diffuser.errors import M4DError

    # a terminated export unwinds like an interrupted one, so that its staging folder goes
    signal.signal(signal.SIGTERM, _exit_on_signal)

    try:
        info = export(args.sources, args.out, codec=args.codec, crf=args.crf, g=args.g)
    except (M4DError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(
        f"{args.out}: LeRobotDataset {info['codebase_version']}, {info['total_episodes']} episodes, "
        f"{info['total_frames']} frames at {info['fps']} fps, {info['total_tasks']} tasks"
    )
    return 0


def _exit_on_signal(signum: int, _frame: Any) -> None:
    raise SystemExit(128 + signum)


if __name__ == "__main__":
    raise SystemExit(main())
