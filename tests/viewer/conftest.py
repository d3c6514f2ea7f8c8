"""Short recorded runs shared by the viewer's tests (made once per session)."""

import importlib.util

import pytest

from tpgmm_wbc.scenarios import talos_standing

#: Whether the optional extra (viser, mjviser) is installed.
HAS_VIEWER = all(importlib.util.find_spec(m) is not None for m in ("viser", "mjviser"))


@pytest.fixture
def viewer_extra():
    """Skip a test that needs the optional extra where it is not installed."""
    if not HAS_VIEWER:
        pytest.skip('the viewer extra (viser, mjviser) is not installed: pip install ".[viewer]"')


@pytest.fixture(scope="session")
def standing_folder(tmp_path_factory):
    """A talos_standing output folder: 0.1 s on Talos's floating base (runs/standing.npz)."""
    out = tmp_path_factory.mktemp("viewer") / "talos_standing"
    talos_standing.run(out, duration=0.1, progress=False)
    return out
