"""The row command of Table III (`scripts/table3.py`) on a tiny recipe: it collects, trains,
evaluates and writes the row; run again it reuses every cached stage and writes the same row;
a dataset whose verification fails, or a noise-injected one whose joint velocities are the
executed ones, is collected again; bad input names what is wrong."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "table3.py"

RECIPE = {
    "image_size": 32,
    "point_clouds": 0,
    "demonstrations": [
        {"name": "clean", "first_seed": 0, "episodes": 2, "goal_noise": 0.0},
        {"name": "noise3", "first_seed": 2, "episodes": 1, "goal_noise": 0.03},
    ],
    "budget_samples": 64,
    "agents": {
        "m4diffuser": {"config": "configs/m4diffuser-pick-place.json", "eval_points": 2},
        "dp-single": {"config": "configs/dp-single.json", "data": ["clean"]},
    },
    "eval": {"trials": 1, "seed_blocks": [100000], "curve_trials": 1},
}


@pytest.fixture
def row_env(tmp_path):
    recipe = tmp_path / "recipe.json"
    recipe.write_text(json.dumps(RECIPE))
    env = dict(os.environ, M4D_CACHE=str(tmp_path / "cache"), M4D_CHECKPOINTS=str(tmp_path / "checkpoints"))

    def run(*args: str) -> subprocess.CompletedProcess:
        command = [sys.executable, str(SCRIPT), *args]
        if args and not args[0].startswith("--"):
            command += ["--recipe", str(recipe), "--jobs", "1", "--agents", "m4diffuser,dp-single"]
        return subprocess.run(command, env=env, capture_output=True, text=True, timeout=900)

    return run, tmp_path


def without_wall_times(row: dict) -> dict:
    """The row with its sweeps' wall times left out: the same seeds give the same episodes,
    not the same seconds."""
    row = json.loads(json.dumps(row))
    for entry in row["agents"].values():
        for block in entry["blocks"].values():
            block.pop("episode_seconds")
    return row


def test_a_row_is_made_then_reused_stage_by_stage(row_env):
    run, tmp = row_env
    first = run("reach-easy")
    assert first.returncode == 0, first.stdout + first.stderr
    assert "plan for reach-easy" in first.stdout
    row_file = tmp / "checkpoints" / "table3" / "reach-easy.json"
    row = json.loads(row_file.read_text())
    assert set(row["agents"]) == {"m4diffuser", "dp-single"}
    for entry in row["agents"].values():
        block = entry["blocks"]["100000"]
        assert block["episodes"] == 1 and 0 <= block["success_percent"] <= 100
        assert entry["budget"] == {"train_steps": 2, "batch_size": 32, "samples": 64}
        assert entry["training"]["steps"] == 2 and entry["training"]["samples_per_s"] > 0
    # the learning curve's points, each with its rollouts and replay error
    curve = row["agents"]["m4diffuser"]["curve"]
    assert [p["step"] for p in curve] == [1, 2] and all(p["replay_error"] > 0 for p in curve)
    for agent in ("m4diffuser", "dp-single"):
        assert (tmp / "checkpoints" / agent / "reach-easy" / "model.safetensors").is_file()

    # everything is cached or scored: nothing is collected, trained or rolled out again
    second = run("reach-easy")
    assert second.returncode == 0, second.stdout + second.stderr
    assert second.stdout.count("cached and verified") == 2, second.stdout
    assert second.stdout.count("scored in the committed row") == 2, second.stdout
    assert second.stdout.count("not trained again") == 2, second.stdout
    assert second.stdout.count("not swept again") == 2, second.stdout
    assert "--episodes 2" not in second.stdout, second.stdout
    assert json.loads(row_file.read_text()) == row

    # the runs, sweeps and logs lost from the cache: the committed row still stands for the
    # checkpoints it scored, with their training times and curve
    for part in ("runs", "evals", "logs"):
        shutil.rmtree(tmp / "cache" / part)
    lost = run("reach-easy", "--stages", "train,eval,row")
    assert lost.returncode == 0, lost.stdout + lost.stderr
    assert lost.stdout.count("not trained again") == 2, lost.stdout
    assert json.loads(row_file.read_text()) == row

    # sweeps made under another policy inference version are made again, the training is not
    assert all(entry["inference"] >= 1 for entry in row["agents"].values())
    stale = json.loads(row_file.read_text())
    for entry in stale["agents"].values():
        entry["inference"] -= 1
    row_file.write_text(json.dumps(stale))
    again = run("reach-easy", "--stages", "train,eval,row")
    assert again.returncode == 0, again.stdout + again.stderr
    assert "trained; to sweep again" in again.stdout, again.stdout
    assert again.stdout.count("not trained again") == 2 and "not swept again" not in again.stdout, again.stdout
    assert again.stdout.count("m4d eval ") == 2, again.stdout
    assert without_wall_times(json.loads(row_file.read_text())) == without_wall_times(row)
    row = json.loads(row_file.read_text())

    # sweeps made by another simulator (its probe digest) count as stale: swept again, not trained
    assert all(len(entry["simulator"]) == 16 for entry in row["agents"].values())
    moved = json.loads(row_file.read_text())
    for entry in moved["agents"].values():
        entry["simulator"] = "0" * 16
    row_file.write_text(json.dumps(moved))
    resweep = run("reach-easy", "--stages", "train,eval,row")
    assert resweep.returncode == 0, resweep.stdout + resweep.stderr
    assert resweep.stdout.count("trained; to sweep again") == 2, resweep.stdout
    assert "not swept again" not in resweep.stdout, resweep.stdout
    assert without_wall_times(json.loads(row_file.read_text())) == without_wall_times(row)

    # a checkpoint trained on demonstrations of another simulator is trained again on the
    # recipe's (to the same weights: training is deterministic), and the table marks such an entry
    assert row["agents"]["dp-single"]["data"] == [next(d for d in row["demonstrations"] if d["name"] == "clean")["dataset"]]
    earlier = json.loads(row_file.read_text())
    earlier["agents"]["dp-single"]["data"] = ["clean-0123456789ab"]
    row_file.write_text(json.dumps(earlier))
    marked = run("--table")
    assert marked.returncode == 0 and "DP single-view †" in marked.stdout and "M4Diffuser (ours) |" in marked.stdout
    retrained = run("reach-easy", "--stages", "train,eval,row")
    assert retrained.returncode == 0, retrained.stdout + retrained.stderr
    assert retrained.stdout.count("not trained again") == 1 and retrained.stdout.count("m4d train ") == 1, retrained.stdout
    after, expected = without_wall_times(json.loads(row_file.read_text())), without_wall_times(row)
    for r in (after, expected):
        r["agents"]["dp-single"].pop("training")  # the new run's seconds, not the first one's
    assert after == expected

    # sweeps an earlier simulator made, no longer cached: the row keeps the entry as it was, and
    # the table marks it
    shutil.rmtree(tmp / "cache" / "evals")
    moved = json.loads(row_file.read_text())
    moved["agents"]["dp-single"]["simulator"] = "0" * 16
    row_file.write_text(json.dumps(moved))
    kept = run("reach-easy", "--stages", "row")
    assert kept.returncode == 0, kept.stdout + kept.stderr
    assert json.loads(row_file.read_text())["agents"]["dp-single"] == moved["agents"]["dp-single"]
    marked = run("--table")
    assert "DP single-view ‡" in marked.stdout and "earlier simulator, not yet on this one" in marked.stdout, marked.stdout

    # an agent with no checkpoint is named by the eval stage, after it has seen to the others
    checkpoint = tmp / "checkpoints" / "dp-single" / "reach-easy"
    checkpoint.rename(checkpoint.with_name("away"))
    missing = run("reach-easy", "--stages", "eval")
    checkpoint.with_name("away").rename(checkpoint)
    assert missing.returncode == 1 and "no checkpoint for dp-single" in missing.stderr, missing.stdout + missing.stderr
    assert "m4diffuser: the committed row holds this checkpoint's sweeps" in missing.stdout, missing.stdout

    # a checkpoint the row did not score: the row stage alone writes its training and no rates
    # (the table says so), the eval stage then sweeps it; the other agent's entry stands
    model = checkpoint / "model.safetensors"
    config_file = model.with_name("config.json")
    config_file.write_text(config_file.read_text().replace('"seed": 0', '"seed": 1'))
    unswept = run("reach-easy", "--stages", "row")
    assert unswept.returncode == 0, unswept.stdout + unswept.stderr
    entry = json.loads(row_file.read_text())["agents"]["dp-single"]
    assert entry["blocks"] == {} and entry["checkpoint_digest"] != row["agents"]["dp-single"]["checkpoint_digest"]
    assert "| DP single-view | not swept |" in run("--table").stdout
    swept = run("reach-easy", "--stages", "eval,row")
    assert swept.returncode == 0, swept.stdout + swept.stderr
    assert "dp-single" in swept.stdout and swept.stdout.count("not swept again") == 1, swept.stdout
    changed = json.loads(row_file.read_text())
    assert changed["agents"]["m4diffuser"] == row["agents"]["m4diffuser"]
    assert changed["agents"]["dp-single"]["checkpoint_digest"] != row["agents"]["dp-single"]["checkpoint_digest"]

    # a dataset that no longer verifies is collected again (resuming what is whole)
    clean = next((tmp / "cache" / "datasets" / "reach-easy").glob("clean-*"))
    episode = sorted(clean.glob("episode_*.safetensors"))[0]
    episode.write_bytes(episode.read_bytes()[:100])
    third = run("reach-easy", "--stages", "data")
    assert third.returncode == 0, third.stdout + third.stderr
    assert "does not verify" in third.stdout and "--resume" in third.stdout, third.stdout
    assert episode.stat().st_size > 100

    # a noise-injected set recorded before its joint velocities were the expert's is collected
    # again, into the same folder (nothing else in it differs)
    noisy = next((tmp / "cache" / "datasets" / "reach-easy").glob("noise3-*"))
    index = json.loads((noisy / "index.json").read_text())
    assert index["spec"].pop("joint_velocity_relabelled") is True
    (noisy / "index.json").write_text(json.dumps(index))
    relabel = run("reach-easy", "--stages", "data")
    assert relabel.returncode == 0, relabel.stdout + relabel.stderr
    assert "holds the executed joint velocities" in relabel.stdout and "--resume" not in relabel.stdout, relabel.stdout
    assert json.loads((noisy / "index.json").read_text())["spec"]["joint_velocity_relabelled"] is True

    table = run("--table")
    assert table.returncode == 0 and "DP single-view" in table.stdout and "| reach-easy |" in table.stdout


def test_bad_input_names_what_is_wrong(row_env):
    run, _ = row_env
    for args, message in (
        (["kitchen-sink"], "task 'kitchen-sink': expected one of reach-easy"),
        (["reach-easy", "--stages", "data,bake"], "--stages data,bake: expected some of data, train, eval, row"),
    ):
        done = subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True)
        assert done.returncode == 1 and message in done.stderr, done.stderr
    for args, message in (
        (["--plan"], "name the task: one of reach-easy"),
        (["reach-easy", "--agents", "homer,homer", "--plan"], "homer listed twice"),
    ):
        done = subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True)
        assert done.returncode == 1 and message in done.stderr, done.stderr


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda r: r.pop("demonstrations"), "the field 'demonstrations' is missing"),
        (lambda r: r.update(budget_samples=-5), "budget_samples = -5: expected a whole number from 1"),
        (lambda r: r["demonstrations"][0].update(episodes="many"), 'demonstrations[0].episodes = "many"'),
        (lambda r: r["demonstrations"][1].update(name="clean"), 'demonstrations[1].name = "clean"'),
        (lambda r: r["demonstrations"][0].update(goal_noise=-1), "goal_noise = -1: expected a number from 0 to 1"),
        (lambda r: r["agents"]["dp-single"].update(data=["dirty"]), 'agents.dp-single.data = ["dirty"]'),
        (lambda r: r["agents"]["m4diffuser"].update(config="configs/nope.json"), 'config = "configs/nope.json"'),
        (lambda r: r["eval"].update(seed_blocks=[]), "eval.seed_blocks = []"),
        (
            lambda r: r["agents"]["m4diffuser"].update(tasks={"kitchen-sink": {"config": "configs/m4diffuser.json"}}),
            'agents.m4diffuser.tasks = "kitchen-sink": expected a task of Table III',
        ),
        (
            lambda r: r["agents"]["m4diffuser"].update(tasks={"reach-easy": {"config": "configs/nope.json"}}),
            'agents.m4diffuser.tasks.reach-easy.config = "configs/nope.json"',
        ),
        (
            lambda r: r["agents"]["m4diffuser"].update(tasks={"reach-easy": {"budget_samples": 5}}),
            'agents.m4diffuser.tasks.reach-easy = {"budget_samples": 5}: expected an object with only "config"',
        ),
    ],
)
def test_a_bad_recipe_names_the_field_before_anything_runs(row_env, change, message):
    run, tmp_path = row_env
    recipe = json.loads(json.dumps(RECIPE))
    change(recipe)
    (tmp_path / "recipe.json").write_text(json.dumps(recipe))
    done = run("reach-easy", "--plan")
    assert done.returncode == 1 and message in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert not (tmp_path / "cache").exists(), "nothing is made before the recipe is checked"


def test_a_task_may_give_an_agent_a_config_of_its_own():
    table3 = load_script()
    recipe = json.loads(json.dumps(RECIPE))
    recipe["agents"]["m4diffuser"]["tasks"] = {"pick-place-kitchen": {"config": "configs/m4diffuser.json"}}
    table3.check_recipe(recipe, Path("recipe.json"))

    def spec(task: str) -> dict:
        return table3.Row.agent_spec(types.SimpleNamespace(recipe=recipe, task=task), "m4diffuser")

    assert spec("pick-place-kitchen") == {"config": "configs/m4diffuser.json", "eval_points": 2}
    # the other tasks see the agent's own fields, as without the entry (so their runs keep their keys)
    assert spec("reach-easy") == RECIPE["agents"]["m4diffuser"]


def test_a_cache_that_cannot_be_written_is_named(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    env = dict(os.environ, M4D_CACHE=str(blocker / "cache"))
    done = subprocess.run([sys.executable, str(SCRIPT), "reach-easy", "--plan"], env=env, capture_output=True, text=True)
    assert done.returncode == 1 and "Traceback" not in done.stderr and "M4D_CACHE" in done.stderr, done.stderr


def load_script():
    spec = importlib.util.spec_from_file_location("table3", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def training_log(*invocations: tuple[int, int, float, str | None]) -> str:
    """A training log of invocations (first step, last step, seconds, the run folder of the
    closing line or None where the invocation was cut off), progress every 250 steps."""
    lines = []
    for first, last, seconds, run in invocations:
        lines.append("training Unet (JointVelocity actions, views wrist) on 100 windows of 2 episodes")
        for step in range(first + 250, last + 1, 250):
            lines.append(f"step {step}/1000: loss 0.1 (smoothed), {seconds * (step - first) / (last - first):.1f} s of training")
        if run:
            closing = f"{last - first} steps in {seconds} s of training (1.0 samples/s at batch 32)"
            lines.append(f"{closing}; final loss 0.1; checkpoint in {run}")
    return "\n".join(lines)


def test_training_time_counts_the_invocations_that_were_cut_off_and_resumed():
    table3 = load_script()
    resumed = training_log((0, 500, 10.0, None), (500, 1000, 30.0, "/runs/a"))
    assert table3.training_time(resumed, "/runs/a") == {"steps": 1000, "training_seconds": 40.0, "samples_per_s": 800.0}
    # a run that was cut off and never finished is not counted in the next run, which starts anew
    other = training_log((0, 750, 15.0, None), (0, 1000, 20.0, "/runs/b"))
    assert table3.training_time(other, "/runs/b")["steps"] == 1000
    assert table3.training_time(other, "/runs/a")["steps"] == 0
    assert table3.training_time("", "/runs/a") == {"steps": 0, "training_seconds": 0.0, "samples_per_s": None}
