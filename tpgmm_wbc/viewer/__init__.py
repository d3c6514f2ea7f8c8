"""``tpgmm-wbc view``: replay a recorded run in the browser (Viser), with overlays.

* :mod:`.source`: which run file a path names (a run file, or a scenario's output folder
  and ``--run``), loaded with :func:`tpgmm_wbc.scenarios.run_files.load_run`;
* :mod:`.scene`: the robot the run was made with, rebuilt from its metadata, and its hands;
* :mod:`.replay`: the recorded joint states (and floating base) as MuJoCo body poses;
* :mod:`.layers`: the overlays (attractors and their covariance ellipsoids, hand paths,
  task frames, the broom), each a GUI checkbox;
* :mod:`.server`: the Viser server, its playback GUI and the metrics panel;
* :mod:`.command`: the command line's entry (``tpgmm_wbc.cli``).

Viser and mjviser are an optional extra (``pip install "tpgmm-wbc[viewer]"``); only
:mod:`.server` and :mod:`.layers` import them. ``docs/viewer.md`` describes the viewer.
"""
