"""The viewer's typed errors (:mod:`tpgmm_wbc.errors`): each names what to fix."""

from __future__ import annotations

from ..errors import InputError, TpgmmWbcError

#: The line printed when viser or mjviser is not installed.
INSTALL_HINT = 'the viewer needs its extra: pip install "tpgmm-wbc[viewer]"'


class MissingExtraError(TpgmmWbcError):
    """Viser or mjviser is not installed (the optional extra ``viewer``)."""

    def __init__(self, module: str):
        self.module = module
        super().__init__(f"{INSTALL_HINT} (no module {module!r})")


class PortInUseError(InputError):
    """The port asked for is taken (Viser itself would silently take the next one)."""

    def __init__(self, host: str, port: int, reason: str):
        super().__init__("--port", f"a free port on {host}", f"{port}, which is in use ({reason})")


__all__ = ["INSTALL_HINT", "MissingExtraError", "PortInUseError"]
