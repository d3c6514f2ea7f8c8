"""Where the robot definitions, the task stacks and the example sweeps are: the one lookup of the package.

The repository keeps them at its top level (``robots/``, ``tasks/``, ``sweeps/``); the wheel
ships a copy inside the package, as ``tpgmm_wbc/resources/robots``, ``.../tasks`` and
``.../sweeps`` (copied there at build time by ``setup.py``). Each folder is looked up in this
order:

1. the environment variable (``TPGMM_WBC_ROBOTS_DIR``, ``TPGMM_WBC_TASKS_DIR``,
   ``TPGMM_WBC_SWEEPS_DIR``), if set;
2. the copy installed with the package (a regular, non-editable install);
3. the checkout's top-level folder (an editable install, or the source tree on ``sys.path``).
"""

from __future__ import annotations

import os
from importlib.resources import files
from pathlib import Path

from .errors import InputError

#: Environment variable that points to another folder of robot definitions.
ROBOTS_DIR_ENV = "TPGMM_WBC_ROBOTS_DIR"
#: Environment variable that points to another folder of task stacks.
TASKS_DIR_ENV = "TPGMM_WBC_TASKS_DIR"
#: Environment variable that points to another folder of sweep files.
SWEEPS_DIR_ENV = "TPGMM_WBC_SWEEPS_DIR"

#: Sub-folder of the installed package that holds the shipped copies.
INSTALLED_SUBDIR = "resources"


class ResourceFolderError(InputError):
    """A folder of data files (robot definitions, task stacks, sweep files) cannot be found."""


def _installed(name: str) -> Path | None:
    folder = files("tpgmm_wbc") / INSTALLED_SUBDIR / name
    # A package on the file system gives a pathlib.Path; a zipped one is not supported.
    return folder if isinstance(folder, Path) and folder.is_dir() else None


def _checkout(name: str) -> Path | None:
    root = Path(__file__).resolve().parent.parent
    folder = root / name
    # pyproject.toml marks the repository: a bare site-packages/<name> of another
    # distribution is not ours.
    return folder if folder.is_dir() and (root / "pyproject.toml").is_file() else None


def _lookup(name: str, env: str) -> Path:
    override = os.environ.get(env)
    if override:
        folder = Path(override)
        if not folder.is_dir():
            raise ResourceFolderError(f"${env}", "an existing folder", repr(override))
        return folder
    folder = _installed(name) or _checkout(name)
    if folder is None:
        raise ResourceFolderError(
            f"{name} folder",
            f"tpgmm_wbc/{INSTALLED_SUBDIR}/{name} in the installed package, a {name}/ folder in the "
            f"checkout (editable install) or ${env}",
            "none of them exists",
        )
    return folder


def robots_dir() -> Path:
    """The folder of robot definitions (``*.yaml``, and the URDFs of the project's own robots).

    Raises:
        ResourceFolderError: ``$TPGMM_WBC_ROBOTS_DIR`` is not a folder, or it is unset and
            neither the installed copy nor the checkout's ``robots/`` exists.
    """
    return _lookup("robots", ROBOTS_DIR_ENV)


def tasks_dir() -> Path:
    """The folder of task-stack files (``*.yaml``).

    Raises:
        ResourceFolderError: ``$TPGMM_WBC_TASKS_DIR`` is not a folder, or it is unset and
            neither the installed copy nor the checkout's ``tasks/`` exists.
    """
    return _lookup("tasks", TASKS_DIR_ENV)


def sweeps_dir() -> Path:
    """The folder of example sweep files (``*.yaml``, ``tpgmm-wbc sweep NAME``).

    Raises:
        ResourceFolderError: ``$TPGMM_WBC_SWEEPS_DIR`` is not a folder, or it is unset and
            neither the installed copy nor the checkout's ``sweeps/`` exists.
    """
    return _lookup("sweeps", SWEEPS_DIR_ENV)
