"""Loads the MuJoCo library that ``m4diffuser._core`` links, from the installed ``mujoco`` package.

The extension is linked against ``libmujoco.so.<version>`` of MuJoCo's own wheel and carries no
absolute path to it: its runpath is ``$ORIGIN/../mujoco``, where that wheel puts the library
beside an installed ``m4diffuser``. For an editable install (``maturin develop``) that folder is
not there, so the library is loaded here, from wherever Python finds the ``mujoco`` package,
before the extension is imported: the dynamic loader then resolves the extension's dependency to
the library already in the process (by its soname), the same copy that ``import mujoco`` uses.
"""

from __future__ import annotations

import ctypes
import importlib.util
from pathlib import Path

#: The MuJoCo release the extension is built against (``mujoco==`` in ``pyproject.toml``).
MUJOCO_VERSION = "3.17.0"


def library_path() -> Path:
    """The ``libmujoco`` file of the installed ``mujoco`` package; ImportError naming what is
    missing when there is none or it is another release."""
    spec = importlib.util.find_spec("mujoco")
    folders = list(spec.submodule_search_locations or []) if spec else []
    if not folders:
        raise ImportError(
            f"m4diffuser needs MuJoCo's Python package at version {MUJOCO_VERSION}, which is not installed: "
            f"pip install mujoco=={MUJOCO_VERSION}"
        )
    path = Path(folders[0]) / f"libmujoco.so.{MUJOCO_VERSION}"
    if not path.is_file():
        found = sorted(p.name for p in Path(folders[0]).glob("libmujoco.so*"))
        raise ImportError(
            f"m4diffuser is built against MuJoCo {MUJOCO_VERSION}, but the mujoco package in {folders[0]} holds "
            f"{', '.join(found) or 'no libmujoco'}: pip install mujoco=={MUJOCO_VERSION}"
        )
    return path


def load() -> None:
    """Loads the library into the process (once; later loads are no-ops in the loader)."""
    ctypes.CDLL(str(library_path()))


load()
