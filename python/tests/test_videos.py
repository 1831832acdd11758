"""The MP4 videos of ``m4d rollout --video`` and ``m4d eval --video``, decoded with PyAV: one
frame per env step (or per sweep video frame) at the env's rate, the third-person view beside
the robot cameras, the captions on them."""

from __future__ import annotations

import json

import av
import numpy as np
from cluster_support import m4d


def frames(path):
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        decoded = [(float(f.pts * stream.time_base), f.to_ndarray(format="rgb24")) for f in container.decode(stream)]
        return stream.codec_context.name, decoded


def test_a_rollout_video_has_a_frame_per_step_with_the_view_beside_the_robot_cameras(tmp_path):
    out = tmp_path / "rollout"
    m4d(
        "rollout",
        "--task",
        "reach-easy",
        "--agent",
        "expert",
        "--seed",
        "2",
        "--render",
        "--size",
        "32",
        "--video",
        "--video-size",
        "120",
        "--out",
        str(out),
    )
    steps = len(json.loads((out / "episode.json").read_text())["steps"])
    codec, decoded = frames(out / "video.mp4")
    assert codec == "h264" and len(decoded) == steps
    assert all(abs(pts - k / 10) < 1e-6 for k, (pts, _) in enumerate(decoded))
    first = decoded[0][1]
    # a 160 x 120 view and a column of three 40 px robot cameras
    assert first.shape == (120, 200, 3)
    # the caption band darkens the top left corner; the view below it shows the scene
    assert first[:10, :60].mean() < first[60:, :160].mean()
    assert first[60:, :160].std() > 10
    # the robot moves: the last frame is not the first
    assert np.abs(decoded[-1][1].astype(int) - first.astype(int)).mean() > 1


def test_an_eval_video_is_written_per_episode_beside_the_gif_and_the_plot(tmp_path):
    out = tmp_path / "eval"
    m4d(
        "eval", "--tasks", "reach-easy", "--agents", "expert", "--trials", "2", "--video", "--video-size", "96", "--out", str(out)
    )
    names = sorted(p.name for p in (out / "videos").iterdir())
    assert names == sorted(f"reach-easy_expert_{k:03d}.{ext}" for k in range(2) for ext in ("gif", "mp4", "png"))
    records = json.loads((out / "results.json").read_text())
    for record in records:
        _, decoded = frames(out / "videos" / f"reach-easy_expert_{record['trial']:03d}.mp4")
        # a frame every five steps and the last one, at two frames a second
        assert len(decoded) == (record["steps"] - 1) // 5 + 1 + (record["steps"] % 5 != 1)
        assert abs(decoded[1][0] - 0.5) < 1e-6 and decoded[0][1].shape[0] == 96
