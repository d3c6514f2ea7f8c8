"""Scenarios: end-to-end experiments, runnable from ``tpgmm-wbc run NAME`` or the scripts
in the top-level ``scenarios/`` folder."""
