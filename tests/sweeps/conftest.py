"""The tiny sweep the sweep tests share, and its serial run (learned once for the session)."""

import pytest

from tpgmm_wbc.sweeps import run_sweep

#: Tiny cells: 2 demonstrations of 2 s, 0.3 s reproductions.
TINY = {"duration_s": 0.3, "n_demonstrations": 2, "demonstration_s": 2.0}
#: Four cells; a shift of 0.5 m puts the area's start pose out of the robot's reach: those two fail.
SPEC = {
    "scenario": "sweeping",
    "experiment": "extrapolate",
    "parameters": {"turn_deg": [-45.0, 0.0], "shift_y_m": [0.0, 0.5]},
    "fixed": TINY,
    "metrics": ["area_position_rmse_m", "head_to_sweep_point_m"],
    "figures": [
        {"kind": "heatmap", "x": "turn_deg", "y": "shift_y_m", "metric": "area_position_rmse_m"},
        {"kind": "curve", "x": "turn_deg", "metric": "head_to_sweep_point_m"},
    ],
}


@pytest.fixture
def spec() -> dict:
    """:data:`SPEC` (a copy)."""
    return dict(SPEC)


@pytest.fixture(scope="session")
def serial(tmp_path_factory):
    """``(out, result)`` of :data:`SPEC` run serially in this process."""
    out = tmp_path_factory.mktemp("sweep") / "serial"
    result = run_sweep(SPEC, out=out, executor="serial", progress=False)
    return out, result
