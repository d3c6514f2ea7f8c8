"""tpgmm-wbc: whole-body control from task-parameterized Gaussian mixture models."""

__version__ = "0.1.0"
