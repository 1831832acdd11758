#!/usr/bin/env python3
"""One row of Table III, resumable: demonstrations, the five agents' training, their sweeps.

    scripts/table3.py TASK [--stages data,train,eval,row] [--agents a,b] [--jobs N] [--plan]
    scripts/table3.py --table          # the README's Table III from the committed row files

The recipe is `configs/table3/recipe.json` (the same for every agent: one demonstration set, one
budget of training samples; an agent's `tasks` entry names the config it trains with on a task
whose needs differ). Datasets, runs and sweeps live in a cache outside the work tree,
`M4D_CACHE` (default `~/.cache/m4diffuser`), under keys made of everything that determines them,
so that nothing stale is reused; whatever is missing is rebuilt, deterministically. A dataset's
key includes the digest of its first episode as the simulator and expert record it now, so a
change to the dynamics, the expert or the rendering collects anew (and a noise-injected set
recorded before its joint-velocity labels were the expert's is collected again); a sweep's key
includes that digest and the binary's policy inference version (`m4d info --json`), so a change
to the simulator or to the networks' arithmetic sweeps the installed checkpoints again. The row names
the demonstration sets each checkpoint was trained on: one trained on another simulator's is
trained again. Each stage resumes where an interrupted one stopped. Finished checkpoints are
installed under `checkpoints/<agent>/<task>/` and the row is written to
`checkpoints/table3/<task>.json`, from which `--table` prints the README's table. Before it
starts, the command prints what each stage will cost on this machine, from the throughput it
measured last time (`<cache>/throughput.json`) or from the recipe's reference figures.

Standard library only, so any Python 3.10+ runs it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RECIPE = ROOT / "configs" / "table3" / "recipe.json"
# where checkpoints are installed and the rows written, as m4d looks policies up
CHECKPOINTS = Path(os.environ.get("M4D_CHECKPOINTS") or ROOT / "checkpoints")
ROWS = CHECKPOINTS / "table3"
AGENTS = ["m4diffuser", "dp-multi-remqp", "dp-multi", "dp-single", "homer"]
LABELS = {
    "m4diffuser": "M4Diffuser (ours)",
    "dp-multi-remqp": "DP multi-view + ReM-QP",
    "dp-multi": "DP multi-view",
    "dp-single": "DP single-view",
    "homer": "HoMeR",
}
STAGES = ["data", "train", "eval", "row"]
# The paper's Table III (success %, collision %), per task and agent.
PAPER = {
    "reach-easy": {
        "dp-single": (32, 34),
        "dp-multi": (68, 20),
        "dp-multi-remqp": (82, 6),
        "homer": (82, 8),
        "m4diffuser": (90, 4),
    },
    "reach-kitchen": {
        "dp-single": (28, 38),
        "dp-multi": (60, 22),
        "dp-multi-remqp": (76, 8),
        "homer": (74, 14),
        "m4diffuser": (84, 6),
    },
    "pick-place-easy": {
        "dp-single": (30, 36),
        "dp-multi": (66, 18),
        "dp-multi-remqp": (80, 10),
        "homer": (76, 10),
        "m4diffuser": (86, 6),
    },
    "pick-place-kitchen": {
        "dp-single": (24, 40),
        "dp-multi": (58, 24),
        "dp-multi-remqp": (76, 12),
        "homer": (72, 12),
        "m4diffuser": (82, 8),
    },
    "open-door-kitchen": {
        "dp-single": (20, 42),
        "dp-multi": (44, 20),
        "dp-multi-remqp": (62, 12),
        "homer": (58, 16),
        "m4diffuser": (70, 10),
    },
}
# Throughput measured on the reference machine (2 cores), used until this machine has measured
# its own: seconds per collected episode on one job, training samples/s on both cores,
# seconds per evaluated episode on one job.
REFERENCE_THROUGHPUT = {
    "collect_s_per_episode": 1.6,
    "train_samples_per_s": {"transformer": 1800.0, "unet": 800.0},
    "keypose_steps_per_s": 20.0,
    "eval_s_per_episode": 6.0,
}


def network_part(agent: str) -> str:
    """The subfolder of an agent's run and checkpoint that holds its diffusion network (HoMeR
    keeps its dense policy and its keypose model side by side)."""
    return "dense" if agent == "homer" else ""


def say(message: str) -> None:
    print(f"[table3] {message}", flush=True)


class Failure(Exception):
    """A stage that cannot go on; the message says what and where."""


def cache_root() -> Path:
    return Path(os.environ.get("M4D_CACHE") or Path.home() / ".cache" / "m4diffuser")


def binary() -> Path:
    path = Path(os.environ.get("M4D") or ROOT / "target" / "release" / "m4d")
    if not path.is_file():
        raise Failure(f"{path}: no m4d binary; run `make setup` (or set M4D to one)")
    return path


def m4d_info(m4d: Path) -> dict:
    """What `m4d info --json` reports: the task registry, the policy inference version."""
    command = [str(m4d), "info", "--json"]
    return json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)


def table_iii_tasks(info: dict) -> list[str]:
    """The tasks the task registry puts in Table III, each of which must have the paper's
    numbers in `PAPER`."""
    tasks = [t["name"] for t in info["tasks"] if t["table_iii"]]
    missing = [t for t in tasks if t not in PAPER]
    if missing:
        raise Failure(f"the registry puts {', '.join(missing)} in Table III, but {__file__} has no paper numbers for it")
    return tasks


def digest(value: object, length: int = 12) -> str:
    text = json.dumps(value, sort_keys=True) if not isinstance(value, bytes) else None
    data = value if isinstance(value, bytes) else text.encode()
    return hashlib.sha256(data).hexdigest()[:length]


def file_digest(paths: list[Path], length: int = 12) -> str:
    h = hashlib.sha256()
    for path in paths:
        h.update(path.read_bytes())
    return h.hexdigest()[:length]


def run(args: list[str], log: Path | None = None) -> None:
    """Runs an m4d command, its output to `log` (appended) or to ours; a failure names it."""
    shown = " ".join(str(a) for a in args)
    say(f"$ {shown}" + (f"  (log: {log})" if log else ""))
    if log is None:
        code = subprocess.call([str(a) for a in args])
    else:
        log.parent.mkdir(parents=True, exist_ok=True)
        with open(log, "a") as out:
            code = subprocess.call([str(a) for a in args], stdout=out, stderr=subprocess.STDOUT)
    if code != 0:
        raise Failure(f"`{shown}` exited with {code}" + (f"; see {log}" if log else ""))


TRAINING_START = re.compile(r"^training ")
TRAINING_PROGRESS = re.compile(r"^step (\d+)/\d+: loss .*, ([\d.]+) s of training$")
TRAINING_END = re.compile(r"(\d+) steps in ([\d.]+) s of training \(([\d.]+) samples/s at batch (\d+)\).*checkpoint in (.+)$")


def training_time(log: str, target: str) -> dict:
    """Steps, seconds of training and samples/s of the run in folder `target`, summed over the
    invocations of `m4d train` in the text of an (appended) training log. An invocation cut off
    before its closing line (a run killed part way, then resumed) counts the steps and seconds of
    its last progress line, from the step where the one before it stopped, when the run it was
    part of closes later in the log (an invocation that starts from scratch drops what was cut
    off before it)."""
    steps = seconds = samples = 0.0
    cut: list[tuple[int, float]] = []  # invocations cut off since the last closing line
    start, progress = 0, None  # where the current invocation began; its last (step, seconds)
    for line in log.splitlines():
        if TRAINING_START.match(line):
            if progress:
                cut.append((progress[0] - start, progress[1]))
                start = progress[0]
            progress = None
        elif match := TRAINING_PROGRESS.match(line):
            step = int(match.group(1))
            if progress is None and step <= start:
                cut, start = [], 0  # an invocation from scratch: what was cut off was another run
            progress = (step, float(match.group(2)))
        elif match := TRAINING_END.search(line):
            if match.group(5).strip() == target:
                batch = int(match.group(4))
                for part_steps, part_seconds in [*cut, (int(match.group(1)), float(match.group(2)))]:
                    steps += part_steps
                    seconds += part_seconds
                    samples += part_steps * batch
            cut, start, progress = [], 0, None
    return {
        "steps": int(steps),
        "training_seconds": round(seconds, 1),
        "samples_per_s": round(samples / seconds, 1) if seconds else None,
    }


def read_json(path: Path) -> object:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise Failure(f"{path}: cannot read it as JSON ({e})") from e


def write_json(path: Path, value: object) -> None:
    """Writes atomically: a temporary file beside it, then a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as f:
        json.dump(value, f, indent=2, sort_keys=False)
        f.write("\n")
    os.replace(tmp, path)


def check_recipe(recipe: object, path: Path) -> dict:
    """The recipe, once every field has been checked; a Failure names the file, the field, its
    value and what it must be."""

    def fail(field: str, value: object, expected: str) -> Failure:
        return Failure(f"{path}: {field} = {json.dumps(value)}: expected {expected}")

    def whole(field: str, value: object, low: int, high: float = math.inf) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            span = f"from {low}" + ("" if high == math.inf else f" to {high}")
            raise fail(field, value, f"a whole number {span}")
        return value

    def config_file(field: str, value: object) -> None:
        if not (isinstance(value, str) and (ROOT / value).is_file()):
            raise fail(field, value, "the path of a config file (from the checkout)")

    def mapping(field: str, value: object) -> dict:
        if not isinstance(value, dict):
            raise fail(field, value, "an object")
        return value

    recipe = mapping("the recipe", recipe)
    for field in ("image_size", "point_clouds", "demonstrations", "budget_samples", "agents", "eval"):
        if field not in recipe:
            raise Failure(f"{path}: the field {field!r} is missing")
    whole("image_size", recipe["image_size"], 1, 960)
    whole("point_clouds", recipe["point_clouds"], 0, 1 << 20)
    demos = recipe["demonstrations"]
    if not isinstance(demos, list) or not demos:
        raise fail("demonstrations", demos, "a list of at least one demonstration set")
    names = set()
    for k, demo in enumerate(demos):
        field = f"demonstrations[{k}]"
        demo = mapping(field, demo)
        name = demo.get("name")
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_-]+", name) or name in names:
            raise fail(f"{field}.name", name, "a name of letters, digits, - and _, each set's own")
        names.add(name)
        whole(f"{field}.first_seed", demo.get("first_seed"), 0, 2**63)
        whole(f"{field}.episodes", demo.get("episodes"), 1, 1_000_000)
        noise = demo.get("goal_noise")
        if isinstance(noise, bool) or not isinstance(noise, (int, float)) or not 0 <= noise <= 1:
            raise fail(f"{field}.goal_noise", noise, "a number from 0 to 1 (m)")
    whole("budget_samples", recipe["budget_samples"], 1)
    for agent, spec in mapping("agents", recipe["agents"]).items():
        field = f"agents.{agent}"
        spec = mapping(field, spec)
        for key in ("config", "keypose_config"):
            if key in spec:
                config_file(f"{field}.{key}", spec[key])
        if "config" not in spec:
            raise Failure(f"{path}: the field {field}.config is missing")
        for task, override in mapping(f"{field}.tasks", spec.get("tasks", {})).items():
            if task not in PAPER:
                raise fail(f"{field}.tasks", task, f"a task of Table III: one of {', '.join(PAPER)}")
            override = mapping(f"{field}.tasks.{task}", override)
            if set(override) != {"config"}:
                raise fail(f"{field}.tasks.{task}", override, 'an object with only "config"')
            config_file(f"{field}.tasks.{task}.config", override["config"])
        if "data" in spec:
            data = spec["data"]
            if not isinstance(data, list) or not data or any(d not in names for d in data):
                raise fail(f"{field}.data", data, f"a list of the demonstration sets {', '.join(sorted(names))}")
        if "eval_points" in spec:
            whole(f"{field}.eval_points", spec["eval_points"], 1, 1000)
    evaluation = mapping("eval", recipe["eval"])
    whole("eval.trials", evaluation.get("trials"), 1, 100_000)
    whole("eval.curve_trials", evaluation.get("curve_trials"), 1, 100_000)
    blocks = evaluation.get("seed_blocks")
    if not isinstance(blocks, list) or not blocks:
        raise fail("eval.seed_blocks", blocks, "a list of first seeds")
    for k, block in enumerate(blocks):
        whole(f"eval.seed_blocks[{k}]", block, 0, 2**64 - 1 - evaluation["trials"])
    return recipe


class Throughput:
    """What this machine measured last time, kept in the cache, else the reference figures."""

    def __init__(self, cache: Path):
        self.path = cache / "throughput.json"
        self.values = json.loads(json.dumps(REFERENCE_THROUGHPUT))
        self.measured = False
        if self.path.is_file():
            try:
                saved = json.loads(self.path.read_text())
                self.values.update({k: v for k, v in saved.items() if k in self.values})
                self.measured = True
            except ValueError:
                pass

    def record(self, key: str, value: float, network: str | None = None) -> None:
        if network is None:
            self.values[key] = value
        else:
            self.values[key][network] = value
        write_json(self.path, self.values)


class Row:
    """The row of one task: where its data, runs and sweeps go, and what each stage does."""

    def __init__(self, task: str, recipe: dict, jobs: int, agents: list[str], inference: int):
        self.task, self.recipe, self.jobs, self.agents = task, recipe, jobs, agents
        # the binary's policy inference version: sweeps made under another are stale
        self.inference = inference
        self.cache = cache_root()
        self.m4d = binary()
        self.throughput = Throughput(self.cache)
        self.logs = self.cache / "logs" / task
        self.datasets: list[Path] = []
        self.verified: dict[Path, bool] = {}
        # the probe episode's digest: what the simulator, controller and expert do now
        self.simulator = ""

    # ---- demonstrations -------------------------------------------------------------------

    def collect_flags(self, demo: dict) -> list[str]:
        flags = ["--task", self.task, "--size", str(self.recipe["image_size"])]
        if demo["goal_noise"] > 0:
            flags += ["--goal-noise", str(demo["goal_noise"])]
        if self.recipe["point_clouds"] > 0:
            flags += ["--point-clouds", str(self.recipe["point_clouds"])]
        return flags

    def probe(self) -> str:
        """The digest of episode 0 as the clean recipe records it with this binary."""
        demo = dict(self.recipe["demonstrations"][0], goal_noise=0.0)
        with tempfile.TemporaryDirectory(prefix="m4d-probe-") as tmp:
            out = Path(tmp) / "probe"
            run(
                [
                    self.m4d,
                    "collect",
                    *self.collect_flags(demo),
                    "--episodes",
                    "1",
                    "--seed",
                    "0",
                    "--keep-failures",
                    "--jobs",
                    "1",
                    "--out",
                    out,
                ],
                self.logs / "probe.log",
            )
            files = sorted(out.glob("*.safetensors"))
            if not files:
                raise Failure(f"the probe collection in {out} wrote no episode")
            return file_digest(files, 16)

    def dataset_dir(self, demo: dict, simulator: str) -> Path:
        key = digest(
            {
                "task": self.task,
                "demo": demo,
                "size": self.recipe["image_size"],
                "point_clouds": self.recipe["point_clouds"],
                "simulator": simulator,
            }
        )
        return self.cache / "datasets" / self.task / f"{demo['name']}-{key}"

    def dataset_info(self, out: Path) -> dict:
        """`m4d dataset info --json` of `out` (which reads and checks every episode file)."""
        command = [str(self.m4d), "dataset", "info", "--json", str(out)]
        return json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)

    def dataset_complete(self, out: Path) -> bool:
        """Whether `out` holds a whole collection that verifies; checked once per run."""
        if out not in self.verified:
            self.verified[out] = self.verify(out)
        return self.verified[out]

    def verify(self, out: Path) -> bool:
        marker = out / "complete.json"
        if not marker.is_file():
            return False
        try:
            info = self.dataset_info(out)
            saved = json.loads(marker.read_text())
        except (subprocess.CalledProcessError, ValueError) as e:
            say(f"{out}: the cached dataset does not verify ({e}); collecting it again")
            return False
        return info.get("episodes") == saved.get("episodes")

    def executed_labels(self, out: Path) -> bool:
        """Whether `out` is a noise-injected set collected before its joint-velocity labels were
        the demonstrator's (they followed the noisy goals). Everything else in such a set is what
        a collection records now, so its key stays; its files are collected again."""
        if not (out / "index.json").is_file():
            return False
        spec = read_json(out / "index.json").get("spec", {})
        return spec.get("goal_noise", 0) > 0 and not spec.get("joint_velocity_relabelled", False)

    def locate(self) -> None:
        """Finds the datasets' folders in the cache (a probe episode gives their key)."""
        self.simulator = self.probe()
        say(f"simulator and expert digest {self.simulator}")
        self.datasets = [self.dataset_dir(demo, self.simulator) for demo in self.recipe["demonstrations"]]

    def data(self) -> None:
        for demo, out in zip(self.recipe["demonstrations"], self.datasets, strict=True):
            if self.executed_labels(out):
                say(f"{demo['name']}: {out} holds the executed joint velocities as labels; collecting it again")
                shutil.rmtree(out)
                self.verified.pop(out, None)
            if self.dataset_complete(out):
                say(f"{demo['name']}: cached and verified in {out}")
                continue
            flags = self.collect_flags(demo) + [
                "--episodes",
                str(demo["episodes"]),
                "--seed",
                str(demo["first_seed"]),
                "--jobs",
                str(self.jobs),
                "--out",
                str(out),
            ]
            fresh = not (out / "index.json").exists()
            if not fresh:
                flags.append("--resume")
            started = time.time()
            run([self.m4d, "collect", *flags], self.logs / f"collect-{demo['name']}.log")
            info = self.dataset_info(out)
            write_json(out / "complete.json", {"episodes": info["episodes"], "steps": info.get("steps")})
            self.verified[out] = True
            if fresh:
                self.throughput.record("collect_s_per_episode", (time.time() - started) * self.jobs / demo["episodes"])

    def agent_spec(self, agent: str) -> dict:
        """`agent`'s part of the recipe for this task: its `tasks` entry for the task, if any,
        in place of the agent's own fields."""
        spec = dict(self.recipe["agents"][agent])
        override = spec.pop("tasks", {}).get(self.task, {})
        return {**spec, **override}

    def agent_datasets(self, agent: str) -> list[Path]:
        """The demonstration sets `agent` trains on: the recipe's `data` names, else all."""
        names = self.agent_spec(agent).get("data")
        pairs = zip(self.recipe["demonstrations"], self.datasets, strict=True)
        chosen = [p for d, p in pairs if names is None or d["name"] in names]
        if not chosen:
            raise Failure(f"recipe: agent {agent}'s data {names} names none of the demonstration sets")
        return chosen

    def dataset_names(self, agent: str) -> list[str]:
        """The folders of `agent`'s demonstration sets, whose names carry the simulator's digest."""
        return [d.name for d in self.agent_datasets(agent)]

    def dataset_key(self, agent: str) -> str:
        return digest(self.dataset_names(agent), 8)

    # ---- training -------------------------------------------------------------------------

    def agent_config(self, agent: str) -> tuple[Path, dict]:
        path = ROOT / self.agent_spec(agent)["config"]
        return path, read_json(path)

    def train_steps(self, config: dict) -> int:
        return math.ceil(self.recipe["budget_samples"] / config["batch_size"])

    def run_dir(self, agent: str) -> Path:
        path, config = self.agent_config(agent)
        spec = self.agent_spec(agent)
        key = digest(
            {
                "config": config,
                "steps": self.train_steps(config),
                "spec": spec,
                "keypose": read_json(ROOT / spec["keypose_config"]) if "keypose_config" in spec else None,
            }
        )
        return self.cache / "runs" / self.task / f"{agent}-{self.dataset_key(agent)}-{key}"

    def finished(self, run_dir: Path, steps: int) -> bool:
        state = run_dir / "train_state.json"
        return state.is_file() and read_json(state).get("step") == steps

    def train_one(
        self, agent: str, run_dir: Path, config: Path, steps: int, extra: list[str], log: str, command: str = "train"
    ) -> None:
        if self.finished(run_dir, steps):
            say(f"{run_dir}: finished ({steps} steps)")
            return
        data = ",".join(str(d) for d in self.agent_datasets(agent))
        flags = ["--config", config, "--data", data, "--out", run_dir, "--train-steps", str(steps), *extra]
        if (run_dir / "train_state.json").is_file():
            flags.append("--resume")
        run([self.m4d, command, *flags], self.logs / log)

    def checkpoint_dir(self, agent: str) -> Path:
        """Where `agent`'s checkpoint for this task is installed: `checkpoints/<agent>/<task>/`."""
        return CHECKPOINTS / agent / self.task

    def trained(self, agent: str) -> dict | None:
        """The committed row's entry for `agent` when the installed checkpoint is the one it
        scored and was trained to this recipe (its config and budget) on the demonstrations this
        simulator records: it needs no training again, whether or not the cache still holds its
        run."""
        path = ROWS / f"{self.task}.json"
        target = self.checkpoint_dir(agent)
        if not path.is_file() or not target.is_dir():
            return None
        entry = read_json(path)["agents"].get(agent)
        if not entry or entry.get("checkpoint_digest") != file_digest(self.checkpoint_files(agent)):
            return None
        if entry.get("data") != self.dataset_names(agent):
            return None
        _, config = self.agent_config(agent)
        installed = read_json(target / network_part(agent) / "config.json")
        wanted = dict(config, train_steps=self.train_steps(config))
        if any(installed.get(k) != v for k, v in wanted.items()):
            return None
        return entry

    def scored(self, agent: str) -> dict | None:
        """`trained`'s entry when its sweeps are whole and were made by this simulator under this
        binary's policy inference version: the checkpoint needs no sweeping again either."""
        entry = self.trained(agent)
        if not entry or not self.swept_here(entry):
            return None
        trials = self.recipe["eval"]["trials"]
        blocks = entry["blocks"]
        if any(blocks.get(str(seed), {}).get("episodes") != trials for seed in self.recipe["eval"]["seed_blocks"]):
            return None
        return entry

    def swept_here(self, entry: dict) -> bool:
        """Whether a row entry's sweeps were made by this simulator and policy inference version."""
        return entry.get("inference", 1) == self.inference and entry.get("simulator") == self.simulator

    def train(self) -> None:
        for agent in self.agents:
            if self.trained(agent):
                say(f"{agent}: the installed checkpoint is the one the committed row scored; not trained again")
                continue
            spec = self.agent_spec(agent)
            config_path, config = self.agent_config(agent)
            steps = self.train_steps(config)
            run_dir = self.run_dir(agent)
            extra = []
            if spec.get("eval_points"):
                every = steps // spec["eval_points"]
                extra = [
                    "--eval-every",
                    str(every),
                    "--eval-trials",
                    str(self.recipe["eval"]["curve_trials"]),
                    "--eval-jobs",
                    str(self.jobs),
                ]
            if agent == "homer":
                self.train_one(agent, run_dir / "dense", config_path, steps, extra, f"train-{agent}-dense.log")
                keypose = ROOT / spec["keypose_config"]
                self.train_one(
                    agent,
                    run_dir / "keypose",
                    keypose,
                    read_json(keypose)["train_steps"],
                    [],
                    f"train-{agent}-keypose.log",
                    "train-keypose",
                )
            else:
                self.train_one(agent, run_dir, config_path, steps, extra, f"train-{agent}.log")
            self.install(agent, run_dir)
            measured = self.training_time(agent, run_dir)["samples_per_s"]
            if measured:
                self.throughput.record("train_samples_per_s", measured, config["network"])

    def install(self, agent: str, run_dir: Path) -> None:
        """Copies the finished checkpoint to `checkpoints/<agent>/<task>/`."""
        target = self.checkpoint_dir(agent)
        parts = ["dense", "keypose"] if agent == "homer" else [""]
        tmp = target.with_name(f".{target.name}.installing")
        shutil.rmtree(tmp, ignore_errors=True)
        for part in parts:
            (tmp / part).mkdir(parents=True, exist_ok=True)
            for name in ("model.safetensors", "config.json", "normalizer.json"):
                source = run_dir / part / name
                if source.is_file():
                    shutil.copy2(source, tmp / part / name)
        shutil.rmtree(target, ignore_errors=True)
        os.replace(tmp, target)
        say(f"{agent}: checkpoint installed in {target}")

    # ---- evaluation -----------------------------------------------------------------------

    def checkpoint_files(self, agent: str) -> list[Path]:
        target = self.checkpoint_dir(agent)
        files = sorted(p for p in target.rglob("*") if p.is_file())
        if not files:
            raise Failure(f"{target}: no checkpoint; run the train stage first")
        return files

    def sweep_dir(self, agent: str, seed: int) -> Path:
        key = file_digest(self.checkpoint_files(agent))
        trials = self.recipe["eval"]["trials"]
        where = f"i{self.inference}-s{self.simulator[:8]}"
        return self.cache / "evals" / self.task / f"{agent}-{key}-{where}-{seed}x{trials}"

    def evaluate(self) -> None:
        """Sweeps every agent's checkpoint on the recipe's seed blocks. An agent with no
        checkpoint is named, and the others are swept before the stage fails."""
        untrained = []
        for agent in self.agents:
            if not self.checkpoint_dir(agent).is_dir():
                say(f"{agent}: no checkpoint in {self.checkpoint_dir(agent)}; not swept")
                untrained.append(agent)
                continue
            if self.scored(agent):
                say(f"{agent}: the committed row holds this checkpoint's sweeps; not swept again")
                continue
            for seed in self.recipe["eval"]["seed_blocks"]:
                out = self.sweep_dir(agent, seed)
                flags = [
                    "--agents",
                    agent,
                    "--tasks",
                    self.task,
                    "--trials",
                    str(self.recipe["eval"]["trials"]),
                    "--seed",
                    str(seed),
                    "--render",
                    "--size",
                    str(self.recipe["image_size"]),
                    "--jobs",
                    str(self.jobs),
                    "--out",
                    out,
                ]
                if (out / "results.jsonl").exists():
                    flags.append("--resume")
                    try:
                        self.records(agent, seed)
                        say(f"{agent}: the sweep of seeds from {seed} is done ({out})")
                        continue
                    except Failure:
                        pass
                started = time.time()
                run([self.m4d, "eval", *flags], self.logs / f"eval-{agent}-{seed}.log")
                elapsed = time.time() - started
                if elapsed > 60:
                    self.throughput.record("eval_s_per_episode", elapsed * self.jobs / self.recipe["eval"]["trials"])
        if untrained:
            raise Failure(f"{self.task}: no checkpoint for {', '.join(untrained)}; run the train stage for them first")

    # ---- the row --------------------------------------------------------------------------

    def records(self, agent: str, seed: int) -> list[dict]:
        """The sweep's episode records (`results.jsonl`, one per line), refused unless complete."""
        path = self.sweep_dir(agent, seed) / "results.jsonl"
        if not path.is_file():
            raise Failure(f"{path}: no sweep results; run the eval stage first")
        records = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        records = [r for r in records if r["task"] == self.task]
        if len(records) != self.recipe["eval"]["trials"]:
            raise Failure(f"{path}: {len(records)} of {self.recipe['eval']['trials']} episodes; run the eval stage again")
        return records

    def training_time(self, agent: str, run_dir: Path) -> dict:
        """Steps, seconds of training and samples/s of the run, summed over its invocations, from
        what `m4d train` wrote to the agent's log (the curve's rollouts excluded)."""
        log = self.logs / (f"train-{agent}-dense.log" if agent == "homer" else f"train-{agent}.log")
        target = str(run_dir / network_part(agent))
        return training_time(log.read_text() if log.is_file() else "", target)

    def row(self) -> None:
        """Writes the row file from the cached sweeps. An agent whose sweeps, curve or training
        log the cache no longer holds keeps what the committed row says of it, as long as its
        checkpoint is the one that row scored (`checkpoint_digest`): the cache saves work, the
        committed row is what lasts. An entry whose sweeps an earlier simulator made stays as it
        was until they are made again, and a checkpoint not swept yet gets an entry with its
        training and no rates, so that no run loses what an earlier one wrote."""
        path = ROWS / f"{self.task}.json"
        committed = read_json(path)["agents"] if path.is_file() else {}
        entries = {}
        for agent in AGENTS:
            if not self.checkpoint_dir(agent).is_dir():
                continue
            checkpoint = file_digest(self.checkpoint_files(agent))
            previous = committed.get(agent)
            if previous and previous.get("checkpoint_digest") != checkpoint:
                previous = None
            try:
                blocks = {str(seed): rates(self.records(agent, seed)) for seed in self.recipe["eval"]["seed_blocks"]}
            except Failure as e:
                if previous and not self.swept_here(previous):
                    # kept whole, with the simulator its sweeps ran on, until they are made again
                    say(f"{agent}: the committed sweeps, of an earlier simulator or inference, stand until swept again ({e})")
                    entries[agent] = previous
                    continue
                if previous:
                    say(f"{agent}: the committed row's sweeps of this checkpoint stand ({e})")
                    blocks = previous["blocks"]
                else:
                    say(f"{agent}: not swept yet; its training is written, its rates are not ({e})")
                    blocks = {}
            _, config = self.agent_config(agent)
            run_dir = self.run_dir(agent)
            model = Path(network_part(agent), "model.safetensors")
            if (run_dir / model).is_file() and file_digest([run_dir / model]) == file_digest(
                [self.checkpoint_dir(agent) / model]
            ):
                data = self.dataset_names(agent)  # installed from the run trained on this recipe's data
            else:
                data = previous.get("data") if previous else None
            training = self.training_time(agent, run_dir)
            if not training["steps"]:
                # the cache lost the training logs: the committed row's figures, else the steps
                # the installed (hence finished) checkpoint was trained for, its time unknown
                installed = read_json(self.checkpoint_dir(agent) / network_part(agent) / "config.json")
                unknown = {"steps": installed["train_steps"], "training_seconds": None, "samples_per_s": None}
                training = previous["training"] if previous and previous["training"]["steps"] else unknown
            curve_file = run_dir / network_part(agent) / "evals.jsonl"
            if curve_file.is_file():
                curve = [json.loads(line) for line in curve_file.read_text().splitlines()]
            else:
                curve = previous["curve"] if previous else []
            entries[agent] = {
                "blocks": blocks,
                "budget": {
                    "train_steps": self.train_steps(config),
                    "batch_size": config["batch_size"],
                    "samples": self.train_steps(config) * config["batch_size"],
                },
                "training": training,
                "curve": curve,
                "checkpoint": f"{agent}/{self.task}",
                "checkpoint_digest": checkpoint,
                "data": data,
                "simulator": self.simulator,
                "inference": self.inference,
                "paper": dict(zip(("success_percent", "collision_percent"), PAPER[self.task][agent], strict=True)),
            }
        before = {d["name"]: d for d in (read_json(path)["demonstrations"] if path.is_file() else [])}
        demos = []
        for d, p in zip(self.recipe["demonstrations"], self.datasets, strict=True):
            d = dict(d, dataset=p.name)
            if (p / "complete.json").is_file():
                kept = read_json(p / "complete.json")["episodes"]
            else:
                # the cache lost it: what the committed row counted of the same set
                old = dict(before.get(d["name"], {}))
                kept = old.pop("kept", None) if old == dict(d, kept=old.get("kept")) else None
            demos.append(d if kept is None else {**d, "kept": kept})
        write_json(
            path,
            {
                "task": self.task,
                "simulator": self.simulator,
                "recipe": {k: v for k, v in self.recipe.items() if k != "demonstrations"},
                "demonstrations": demos,
                "agents": entries,
            },
        )
        say(f"row written to {path}")

    # ---- the plan -------------------------------------------------------------------------

    def plan_training(self, agent: str, stages: list) -> bool:
        """Adds what training `agent` will cost to `stages`; whether its run is finished."""
        t = self.throughput.values
        _, config = self.agent_config(agent)
        spec = self.agent_spec(agent)
        steps = self.train_steps(config)
        run_dir = self.run_dir(agent)
        state = run_dir / network_part(agent) / "train_state.json"
        step = read_json(state).get("step", 0) if state.is_file() else 0
        done = step >= steps
        samples = max(steps - step, 0) * config["batch_size"]
        seconds = samples / t["train_samples_per_s"][config["network"]]
        if spec.get("eval_points") and not done:
            seconds += spec["eval_points"] * self.recipe["eval"]["curve_trials"] * t["eval_s_per_episode"] / self.jobs
        if "keypose_config" in spec and not self.finished(
            run_dir / "keypose", read_json(ROOT / spec["keypose_config"])["train_steps"]
        ):
            seconds += read_json(ROOT / spec["keypose_config"])["train_steps"] / t["keypose_steps_per_s"]
        stages.append((f"train {agent}", f"{samples / 1e6:.2f} M samples", seconds))
        return done

    @property
    def on_jobs(self) -> str:
        """The worker count as the plan prints it ("1 job", "2 jobs")."""
        return "1 job" if self.jobs == 1 else f"{self.jobs} jobs"

    def plan(self) -> float:
        """Prints what each stage will cost on this machine; work already done costs nothing."""
        t = self.throughput.values
        source = "measured on this machine" if self.throughput.measured else "the reference machine's figures"
        todo = [d for d, p in zip(self.recipe["demonstrations"], self.datasets, strict=True) if not self.dataset_complete(p)]
        episodes = sum(d["episodes"] for d in todo)
        stages = [("data", f"{episodes} episodes on {self.on_jobs}", episodes * t["collect_s_per_episode"] / self.jobs)]
        sweeps = 0
        for agent in self.agents:
            if self.scored(agent):
                stages.append((f"train {agent}", "scored in the committed row", 0.0))
                continue
            if self.trained(agent):
                # swept by another simulator or policy inference version: the sweeps again only
                stages.append((f"train {agent}", "trained; to sweep again", 0.0))
                done = True
            else:
                done = self.plan_training(agent, stages)
            for seed in self.recipe["eval"]["seed_blocks"]:
                try:
                    finished = done and bool(self.records(agent, seed))
                except Failure:
                    finished = False
                sweeps += 0 if finished else self.recipe["eval"]["trials"]
        stages.append(("eval", f"{sweeps} episodes on {self.on_jobs}", sweeps * t["eval_s_per_episode"] / self.jobs))
        say(f"plan for {self.task} ({source}):")
        for name, what, seconds in stages:
            say(f"  {name:<22} {what:<28} about {seconds / 60:6.1f} min")
        total = sum(s for _, _, s in stages)
        say(f"  {'in all':<22} {'':<28} about {total / 60:6.1f} min")
        return total


def rates(records: list[dict]) -> dict:
    """Success and collision % with their standard errors, and the episodes' wall time."""
    n = len(records)
    out = {"episodes": n, "episode_seconds": round(sum(r.get("wall_s", 0.0) for r in records), 1)}
    for key, field in (("success", "success"), ("collision", "collided")):
        p = sum(1 for r in records if r[field]) / max(n, 1)
        out[f"{key}_percent"] = round(100 * p, 1)
        out[f"{key}_stderr"] = round(100 * math.sqrt(p * (1 - p) / max(n, 1)), 1)
    return out


def table() -> str:
    """Table III as it stands, in the paper's order of the tasks: each committed row beside the
    paper's. An agent trained on other demonstrations than the row's (recorded by an earlier
    simulator) is marked †, one whose sweeps an earlier simulator made ‡; one not swept yet
    shows no rates."""
    lines = [
        "| task | agent | success % (100000 / 200000) | collisions % | paper | budget (samples) |",
        "|---|---|---:|---:|---:|---:|",
    ]
    notes = {
        "†": "trained on demonstrations that an earlier simulator recorded",
        "‡": "swept by an earlier simulator, not yet on this one",
    }
    used = set()
    rows = [read_json(path) for path in ROWS.glob("*.json")]
    order = list(PAPER)  # the paper's order of the tasks
    for row in sorted(rows, key=lambda r: (order.index(r["task"]) if r["task"] in order else len(order), r["task"])):
        datasets = {d.get("dataset") for d in row["demonstrations"]}
        for agent in AGENTS:
            entry = row["agents"].get(agent)
            if not entry:
                continue
            marks = ""
            if not entry.get("data") or not set(entry["data"]) <= datasets:
                marks += " †"
            if row.get("simulator", entry.get("simulator")) != entry.get("simulator"):
                marks += " ‡"
            used.update(marks.split())
            blocks = list(entry["blocks"].values())
            success = " / ".join(f"{b['success_percent']:.0f} ± {b['success_stderr']:.0f}" for b in blocks) or "not swept"
            collision = " / ".join(f"{b['collision_percent']:.0f} ± {b['collision_stderr']:.0f}" for b in blocks) or "–"
            paper = entry["paper"]
            lines.append(
                f"| {row['task']} | {LABELS[agent]}{marks} | {success} | {collision} | "
                f"{paper['success_percent']} / {paper['collision_percent']} | {entry['budget']['samples'] / 1e6:.1f} M |"
            )
    if used:
        lines.append("")
        lines += [f"{mark} {text}." for mark, text in notes.items() if mark in used]
    return "\n".join(lines)


def curve_svg(task: str, agent: str) -> str:
    """The learning curve of `agent`'s row entry for `task` as an SVG line chart: success and
    collision % (left axis) and the open-loop replay error (right axis) against samples."""
    row = read_json(ROWS / f"{task}.json")
    entry = row["agents"].get(agent)
    if not entry or not entry.get("curve"):
        raise Failure(f"{ROWS / f'{task}.json'}: no learning curve for {agent}")
    batch = entry["budget"]["batch_size"]
    points = [(p["step"] * batch / 1e6, p["success_percent"], p["collision_percent"], p["replay_error"]) for p in entry["curve"]]
    width, height, left, right, top, bottom = 640, 360, 60, 70, 40, 50
    x_max = max(x for x, *_ in points)
    r_max = max(r for *_, r in points) * 1.1
    sx = lambda x: left + (width - left - right) * x / x_max  # noqa: E731
    sy = lambda y: top + (height - top - bottom) * (1 - y / 100)  # noqa: E731
    sr = lambda r: top + (height - top - bottom) * (1 - r / r_max)  # noqa: E731
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" font-size="12">',
        f'<rect width="{width}" height="{height}" fill="white"/>',
        f'<text x="{width / 2}" y="20" text-anchor="middle" font-size="14">{LABELS[agent]} on {task}: '
        f"{entry['curve'][0]['trials']} seeds from 100000 per point</text>",
    ]
    for y in range(0, 101, 20):
        out.append(f'<line x1="{left}" x2="{width - right}" y1="{sy(y)}" y2="{sy(y)}" stroke="#ddd"/>')
        out.append(f'<text x="{left - 6}" y="{sy(y) + 4}" text-anchor="end">{y} %</text>')
    for k in range(5):
        r = r_max * k / 4
        out.append(f'<text x="{width - right + 6}" y="{sr(r) + 4}">{r:.3f}</text>')
    for x, *_ in points:
        out.append(f'<text x="{sx(x)}" y="{height - bottom + 16}" text-anchor="middle">{x:.1f}</text>')
    out.append(
        f'<text x="{(left + width - right) / 2}" y="{height - 12}" text-anchor="middle">training samples (millions)</text>'
    )
    series = [
        ("success %", "#1f77b4", [(sx(x), sy(s)) for x, s, _, _ in points]),
        ("collisions %", "#d62728", [(sx(x), sy(c)) for x, _, c, _ in points]),
        ("replay error (right)", "#7f7f7f", [(sx(x), sr(r)) for x, _, _, r in points]),
    ]
    for k, (name, colour, xy) in enumerate(series):
        path = " ".join(f"{x:.1f},{y:.1f}" for x, y in xy)
        out.append(f'<polyline points="{path}" fill="none" stroke="{colour}" stroke-width="2"/>')
        out.extend(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="3" fill="{colour}"/>' for x, y in xy)
        out.append(f'<text x="{left + 10 + 150 * k}" y="{top + 14}" fill="{colour}">{name}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", nargs="?", help="a task of Table III: " + ", ".join(PAPER))
    parser.add_argument("--stages", default=",".join(STAGES), help="comma separated, of " + ", ".join(STAGES))
    parser.add_argument("--agents", default=",".join(AGENTS), help="comma separated, of " + ", ".join(AGENTS))
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker threads (default: the cores)")
    parser.add_argument("--recipe", type=Path, default=RECIPE, help="the recipe file (default configs/table3/recipe.json)")
    parser.add_argument("--plan", action="store_true", help="print the plan and stop")
    parser.add_argument("--table", action="store_true", help="print Table III from checkpoints/table3/ and stop")
    parser.add_argument("--curve", metavar="AGENT", help="print AGENT's learning curve for TASK as SVG and stop")
    args = parser.parse_args()
    try:
        if args.table:
            print(table())
            return 0
        if args.curve:
            if args.curve not in AGENTS:
                raise Failure(f"--curve {args.curve}: expected one of {', '.join(AGENTS)}")
            print(curve_svg(args.task, args.curve), end="")
            return 0
        info = m4d_info(binary())
        tasks = table_iii_tasks(info)
        if args.task is None:
            raise Failure(f"name the task: one of {', '.join(tasks)}")
        if args.task not in tasks:
            raise Failure(f"task {args.task!r}: expected one of {', '.join(tasks)}")
        stages = [s for s in args.stages.split(",") if s]
        agents = [a for a in args.agents.split(",") if a]
        for name, given, known in (("--stages", stages, STAGES), ("--agents", agents, AGENTS)):
            unknown = [x for x in given if x not in known]
            if unknown or not given:
                raise Failure(f"{name} {','.join(given)}: expected some of {', '.join(known)}")
            repeated = sorted({x for x in given if given.count(x) > 1})
            if repeated:
                raise Failure(f"{name} {','.join(given)}: {', '.join(repeated)} listed twice; expected each once")
        if args.jobs < 1:
            raise Failure(f"--jobs {args.jobs}: expected at least 1")
        recipe = check_recipe(read_json(args.recipe), args.recipe)
        missing = [a for a in agents if a not in recipe.get("agents", {})]
        if missing:
            raise Failure(f"{args.recipe}: no recipe for the agents {', '.join(missing)}")
        row = Row(args.task, recipe, args.jobs, agents, info.get("policy_inference", 1))
        row.locate()
        row.plan()
        if args.plan:
            return 0
        if "data" in stages or "train" in stages:
            row.data()
        if "train" in stages:
            row.train()
        if "eval" in stages:
            row.evaluate()
        if "row" in stages:
            row.row()
        return 0
    except Failure as e:
        print(f"table3: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        # the cache or the checkout cannot be written (a full disk, a read-only M4D_CACHE)
        print(f"table3: {e.filename or ''}: {e.strerror or e} (the cache is {cache_root()}, M4D_CACHE)", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("table3: interrupted; run the same command again to carry on", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
