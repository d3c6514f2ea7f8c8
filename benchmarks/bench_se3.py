"""Speed and agreement of the per-tick SE(3) helpers (:mod:`tpgmm_wbc.geometry.se3`).

The pose tasks call ``inverse_multiply`` and ``log_jlog`` (``log`` and ``jlog`` at once) on
every tick, the relative pose task also ``adjoint`` and ``inverse``; the MuJoCo backend
converts frames with ``pose_from_matrix``. Compared, in microseconds per call (best of 5):

* ``tpgmm_wbc.geometry.se3``: mink's closed forms on Python floats (the reference);
* ``tpgmm_wbc.geometry.se3_kernels``: the same in numba, into preallocated buffers (what the
  controller's compiled tick uses; ``log`` and ``jlog`` are one call, the others are not
  compiled: "-");
* Pinocchio's public functions on the same ``wxyz_xyz`` arrays (``XYZQUATToSE3``,
  ``log6_quat``, ``Jlog6``, ``SE3.actInv``, ``SE3.action``): faster, but its ``Jlog6``
  differs from mink's ``jlog`` by up to ~1e-7 for rotations of 1e-5..1e-3 rad (the
  columns "vs mink" give the largest difference over rotations from 1e-12 to 3.14 rad);
* mink's public ``SE3`` (pure Python);
* mink's compiled helpers, where this mink build ships them: a private module the package
  no longer uses, shown as the lower bound and the reference of the "vs mink" columns.

Run: ``python benchmarks/bench_se3.py``.
"""

from __future__ import annotations

import timeit

import numpy as np
import pinocchio as pin
from mink.lie import SE3, SO3

from tpgmm_wbc.geometry import se3
from tpgmm_wbc.geometry import se3_kernels as sk

NAMES = ("inverse_multiply", "log", "jlog", "log_jlog", "adjoint", "inverse", "pose_from_matrix")

_TO_XYZQUAT = np.array([4, 5, 6, 1, 2, 3, 0])
_TO_WXYZ_XYZ = np.array([6, 3, 4, 5, 0, 1, 2])


def _placement(pose):
    return pin.XYZQUATToSE3(pose[_TO_XYZQUAT])


def _pin_jlog(pose):
    w, x, y, z = pose[:4]
    theta = 2.0 * np.arctan2(np.sqrt(x * x + y * y + z * z), abs(w))
    return np.eye(6) if theta * theta < 1e-10 else pin.Jlog6(_placement(pose))  # mink's identity branch


PINOCCHIO = {
    "inverse_multiply": lambda a, b: pin.SE3ToXYZQUAT(_placement(a).actInv(_placement(b)))[_TO_WXYZ_XYZ],
    "log": lambda x: pin.log6_quat(x[_TO_XYZQUAT]).vector,
    "jlog": _pin_jlog,
    "log_jlog": lambda x: (pin.log6_quat(x[_TO_XYZQUAT]).vector, _pin_jlog(x)),
    "adjoint": lambda x: _placement(x).action,
    "inverse": lambda x: pin.SE3ToXYZQUAT(_placement(x).inverse())[_TO_WXYZ_XYZ],
    "pose_from_matrix": lambda r, p: pin.SE3ToXYZQUAT(pin.SE3(r, p))[_TO_WXYZ_XYZ],
}

MINK = {
    "inverse_multiply": lambda a, b: (SE3(wxyz_xyz=a).inverse() @ SE3(wxyz_xyz=b)).wxyz_xyz,
    "log": lambda x: SE3(wxyz_xyz=x).log(),
    "jlog": lambda x: SE3(wxyz_xyz=x).jlog(),
    "log_jlog": lambda x: (SE3(wxyz_xyz=x).log(), SE3(wxyz_xyz=x).jlog()),
    "adjoint": lambda x: SE3(wxyz_xyz=x).adjoint(),
    "inverse": lambda x: SE3(wxyz_xyz=x).inverse().wxyz_xyz,
    "pose_from_matrix": lambda r, p: SE3.from_rotation_and_translation(SO3.from_matrix(r), p).wxyz_xyz,
}


def microseconds(fn, args, number: int = 20000) -> float:
    return 1e6 * min(timeit.repeat(lambda: fn(*args), number=number, repeat=5)) / number


def _random_pose(rng, theta: float | None = None) -> np.ndarray:
    if theta is None:
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
    else:
        axis = rng.normal(size=3)
        q = np.concatenate([[np.cos(theta / 2)], np.sin(theta / 2) * axis / np.linalg.norm(axis)])
    return np.concatenate([q, rng.normal(size=3) * 0.3])


def _difference(a, b) -> float:
    if isinstance(a, tuple):
        return max(_difference(x, y) for x, y in zip(a, b))
    if a.shape == (7,) and a[:4] @ b[:4] < 0:  # the same pose with the other quaternion sign
        a = np.concatenate([-a[:4], a[4:]])
    return float(np.abs(a - b).max())


def main() -> None:
    rng = np.random.default_rng(0)
    a, b = _random_pose(rng), _random_pose(rng)
    relative = se3.inverse_multiply(a, b)
    rotation = np.ascontiguousarray(se3.adjoint(a)[:3, :3])
    args = {"inverse_multiply": (a, b), "pose_from_matrix": (rotation, a[4:].copy())}

    buffers = (np.zeros(7), np.zeros(6), np.zeros((6, 6)))

    def _log_jlog_into(x):
        sk.log_jlog_into(x, buffers[1], buffers[2])
        return buffers[1], buffers[2]

    def _inverse_multiply_into(x, y):
        sk.inverse_multiply_into(x, y, buffers[0])
        return buffers[0]

    candidates = {
        "tpgmm_wbc.geometry.se3": {name: getattr(se3, name) for name in NAMES},
        "tpgmm_wbc.geometry.se3_kernels": {
            "inverse_multiply": _inverse_multiply_into,
            "log": lambda x: _log_jlog_into(x)[0],
            "jlog": lambda x: _log_jlog_into(x)[1],
            "log_jlog": _log_jlog_into,
        },
        "Pinocchio (public)": PINOCCHIO,
        "mink SE3 (public, Python)": MINK,
    }
    try:  # the lower bound and reference, if this mink build ships it (private: measured only here)
        from mink.lie import _lie_ops_c as native
    except ImportError:
        native = None
    if native is not None:
        candidates["mink compiled helpers (private)"] = {
            "inverse_multiply": native.se3_inverse_multiply,
            "log": native.se3_log,
            "jlog": native.se3_jlog,
            "log_jlog": lambda x: (native.se3_log(x), native.se3_jlog(x)),
            "adjoint": native.se3_adjoint,
            "inverse": native.se3_inverse,
            "pose_from_matrix": lambda r, p: native.xmat_xpos_to_wxyz_xyz(r.reshape(9), p),
        }
    reference = candidates.get("mink compiled helpers (private)", MINK)

    print(f"{'us per call':34s}" + "".join(f"{name:>17s}" for name in NAMES) + f"{'vs mink: log':>15s}{'jlog':>10s}")
    samples = [_random_pose(rng, theta) for theta in np.geomspace(1e-12, 3.14, 60) for _ in range(20)]
    for label, functions in candidates.items():
        row = [
            microseconds(functions[name], args.get(name, (relative,))) if name in functions else None for name in NAMES
        ]
        agreement = [
            max(_difference(functions[name](x), reference[name](x)) for x in samples) for name in ("log", "jlog")
        ]
        cells = "".join(f"{'-':>17s}" if value is None else f"{value:17.2f}" for value in row)
        print(f"{label:34s}" + cells + f"{agreement[0]:15.1e}{agreement[1]:10.1e}")


if __name__ == "__main__":
    main()
