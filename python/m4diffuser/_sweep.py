"""What the Python sweeps (here and on a Ray cluster) share: the agent and task names, where
policy names are looked up, and the sweep's records under the agents' own names."""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from m4diffuser import _core
from m4diffuser.errors import ConfigError

#: The built-in agents; any other name is a trained policy (names from the Rust crates).
BUILTIN_AGENTS = tuple(_core.builtin_agents())

#: The trained policies of the paper's Table III, shipped under ``checkpoints/<name>``.
POLICY_AGENTS = tuple(_core.policy_agents())

#: The checkpoints of the source tree, for a package installed from it in editable mode (used
#: when ``M4D_CHECKPOINTS`` is not set).
_SOURCE_TREE_CHECKPOINTS = Path(__file__).resolve().parents[2] / "checkpoints"


def checkpoint_root() -> Path:
    """Where policy names are looked up: ``M4D_CHECKPOINTS`` when it is set, else the
    ``checkpoints/`` folder of the source tree the package was installed from in editable
    mode. A package installed from a wheel has no source tree: :class:`ConfigError` then names
    both places."""
    if "M4D_CHECKPOINTS" in os.environ:
        return Path(os.environ["M4D_CHECKPOINTS"])
    if _SOURCE_TREE_CHECKPOINTS.is_dir():
        return _SOURCE_TREE_CHECKPOINTS
    raise ConfigError(
        f"no folder of trained policies: M4D_CHECKPOINTS is not set and {_SOURCE_TREE_CHECKPOINTS} does not exist "
        "(an installed package has no source tree); set M4D_CHECKPOINTS to the repository's checkpoints/ folder "
        "(or one laid out like it: <policy>/<task>/config.json), or pass a checkpoint path instead of a name"
    )


#: The five tasks of the paper's Table III, in its row order.
TABLE_III_TASKS = tuple(_core.table_iii_tasks())


def agent_paths(agents: Iterable[str]) -> dict[str, str]:
    """The name the Rust sweep gets for each agent: policy names as the path of their folder
    under :func:`checkpoint_root`, every other name as it is."""
    return {agent: str(checkpoint_root() / agent) if agent in POLICY_AGENTS else agent for agent in agents}


def finish_sweep(
    folder: str, records: list[dict[str, Any]], tasks: list[str], agents: list[str], paths: dict[str, str]
) -> list[dict[str, Any]]:
    """The sweep's records under the agents' own names, in task, agent, trial order; writes
    the folder's ``results.json``, ``table.md`` and ``success.png`` from them."""
    names = {path: agent for agent, path in paths.items()}
    for record in records:
        record["agent"] = names[record["agent"]]
    order = {(task, agent): k for k, (task, agent) in enumerate((t, a) for t in tasks for a in agents)}
    records.sort(key=lambda r: (order[r["task"], r["agent"]], r["trial"]))
    _core.write_sweep_report(folder, json.dumps(records), tasks, agents)
    return records
