"""Build hook: ship the repository's ``robots/``, ``tasks/`` and ``sweeps/`` inside the package.

All metadata lives in ``pyproject.toml``; this file only extends ``build_py``.

Why a build step rather than moving the files: the repository keeps the robot definitions
and task stacks at its top level (users edit them there, docs point there), but a wheel
can only install what lies inside a package. So ``build_py`` copies

    robots/**  ->  <build>/tpgmm_wbc/resources/robots/**
    tasks/**   ->  <build>/tpgmm_wbc/resources/tasks/**
    sweeps/**  ->  <build>/tpgmm_wbc/resources/sweeps/**

and :mod:`tpgmm_wbc.resources` looks there first, then at the checkout. Why this is robust:

* it goes through setuptools' public sub-command interface (``run``, ``get_outputs``,
  ``get_output_mapping``), so the files are in the wheel's RECORD and
  ``--config-settings editable_mode=strict`` links them like any package data;
* in the default (lenient) editable mode nothing is copied: the package then reads the
  checkout's folders directly, so an edit to ``robots/g1.yaml`` is seen without reinstalling;
* the sdist carries ``robots/``, ``tasks/`` and ``sweeps/`` (``MANIFEST.in``), so a wheel built from the
  sdist (``python -m build``) gets them too; a build without them fails loudly instead of
  producing a wheel without robots.
"""

from __future__ import annotations

import os
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

PACKAGE = "tpgmm_wbc"
#: Top-level folder -> folder under the package in the build.
RESOURCES = {"robots": "resources/robots", "tasks": "resources/tasks", "sweeps": "resources/sweeps"}
#: Files that are shipped (robot, stack and sweep definitions, their meshes, the stacks' learned models).
SUFFIXES = {".yaml", ".yml", ".urdf", ".xml", ".stl", ".obj", ".dae", ".msh", ".npz"}


class build_py_with_resources(build_py):
    """``build_py`` that also copies the top-level resource folders into the package."""

    def _resource_mapping(self) -> dict[str, str]:
        """{file in the build: file in the checkout} of every shipped resource."""
        mapping = {}
        for source_name, target_name in RESOURCES.items():
            source_root = Path(source_name)  # setuptools runs from the project root
            if not source_root.is_dir():
                raise FileNotFoundError(
                    f"{source_root.resolve()}: missing; the wheel must ship it "
                    "(an sdist without it lacks a MANIFEST.in graft)"
                )
            for file in sorted(source_root.rglob("*")):
                relative = file.relative_to(source_root)
                if (
                    file.is_file()
                    and file.suffix.lower() in SUFFIXES
                    and not any(part.startswith(".") for part in relative.parts)
                ):
                    target = os.path.join(self.build_lib, PACKAGE, *target_name.split("/"), *relative.parts)
                    mapping[target] = str(file)
        return mapping

    def run(self) -> None:
        super().run()
        if self.editable_mode:
            return  # editable install: tpgmm_wbc.resources reads the checkout's folders
        for target, source in self._resource_mapping().items():
            self.mkpath(os.path.dirname(target))
            self.copy_file(source, target)

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        outputs = super().get_outputs(include_bytecode)
        if self.editable_mode:  # the parent already answered from get_output_mapping()
            return outputs
        return [*outputs, *self._resource_mapping()]

    def get_output_mapping(self) -> dict[str, str]:
        return {**super().get_output_mapping(), **self._resource_mapping()}


setup(cmdclass={"build_py": build_py_with_resources})
