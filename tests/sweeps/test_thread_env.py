"""The one-thread environment of a sweep leaves numba's thread count alone in a process that
has numba already (a program or a test calling the sweep): numba re-reads
NUMBA_NUM_THREADS at every compilation and raises once its threads run with another count."""

import os

import numba

from tpgmm_wbc.sweeps import work


def _plus_one(x):
    return x + 1.0


def test_the_driver_environment_keeps_numbas_thread_count(monkeypatch):
    launched = numba.get_num_threads()  # numba's threads are running from here on
    env = work.driver_thread_env()
    assert "NUMBA_NUM_THREADS" not in env
    assert env.items() <= work.THREAD_ENV.items() and "OPENBLAS_NUM_THREADS" in env
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    assert numba.njit(_plus_one)(1.0) == 2.0  # a compilation after the change: no error
    assert numba.get_num_threads() == launched
    # the variable numba would have refused, had it been set to another count
    assert os.environ.get("NUMBA_NUM_THREADS", str(launched)) == str(launched)
