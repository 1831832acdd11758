"""Three-camera rendering against MuJoCo's own Python renderer, measured in the same run.

The same compiled model (the env's, exported as MJB with its visual profile and hidden geoms)
and the same state (``mjSTATE_INTEGRATION``) are drawn by ``Env.render`` and by
``mujoco.Renderer`` (one camera after another, as its API renders), in alternating rounds on the
same GL backend. Both return new numpy arrays. The images are compared too: the two renderers
should draw the same pixels.

Usage: .venv/bin/python python/bench/render_vs_mujoco.py [--sizes 96,128,224] [--out FILE]
"""

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from m4diffuser import _core  # noqa: E402

CAMERAS = ["wrist", "front", "rear"]


def sets_per_second(render, seconds):
    start = time.perf_counter()
    sets = 0
    while sets < 5 or time.perf_counter() - start < seconds:
        render()
        sets += 1
    return sets / (time.perf_counter() - start)


def compare(size, task, rounds, seconds):
    config = {"task": task, "image_width": size, "image_height": size, "cameras": CAMERAS}
    env = _core.Env(json.dumps(config))
    env.reset(0)
    model = mujoco.MjModel.from_binary_path("env.mjb", {"env.mjb": env.mujoco_model()})
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, env.mujoco_state(), mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_forward(model, data)
    renderer = mujoco.Renderer(model, size, size)

    def python_set():
        images = []
        for camera in CAMERAS:
            renderer.update_scene(data, camera=camera)
            images.append(renderer.render())
        return images

    ours, theirs = env.render(), python_set()
    difference = max(int(np.abs(a.astype(int) - b.astype(int)).max()) for a, b in zip(ours, theirs, strict=True))
    m4d_rates, python_rates = [], []
    for _ in range(rounds):
        m4d_rates.append(sets_per_second(env.render, seconds))
        python_rates.append(sets_per_second(python_set, seconds))
    renderer.close()
    env.close()
    m4d, python = float(np.median(m4d_rates)), float(np.median(python_rates))
    return {
        "size": size,
        "task": task,
        "cameras": len(CAMERAS),
        "m4d_sets_per_second": m4d,
        "mujoco_renderer_sets_per_second": python,
        "ratio": m4d / python,
        "max_pixel_difference": difference,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="96,128,224", help="image sizes (px), comma separated")
    parser.add_argument("--task", default="pick-place-easy", help="task whose scene is drawn (obstacles placed)")
    parser.add_argument("--rounds", type=int, default=5, help="alternating rounds per size")
    parser.add_argument("--seconds", type=float, default=1.0, help="length of one round (s)")
    parser.add_argument("--out", help="write the results as JSON here")
    args = parser.parse_args()
    results = []
    for size in (int(s) for s in args.sizes.split(",")):
        row = compare(size, args.task, args.rounds, args.seconds)
        results.append(row)
        print(
            f"render {size:>3} px, 3 cameras: m4d {row['m4d_sets_per_second']:6.1f} sets/s, "
            f"mujoco.Renderer {row['mujoco_renderer_sets_per_second']:6.1f} sets/s: "
            f"ratio {row['ratio']:.2f} (largest pixel difference {row['max_pixel_difference']})"
        )
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"backend": os.environ["MUJOCO_GL"], "render": results}, f, indent=2)


if __name__ == "__main__":
    main()
