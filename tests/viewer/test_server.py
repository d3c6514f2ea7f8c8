"""``tpgmm-wbc view`` as a process: it serves Viser's client page over HTTP on the port
asked for and stops cleanly on SIGINT (Ctrl-C)."""

import pytest


@pytest.mark.usefixtures("viewer_extra")
def test_the_viewer_serves_the_client_and_stops_on_sigint(standing_folder, start_viewer, free_port):
    viewer = start_viewer(standing_folder, free_port)
    try:
        page = viewer.wait_ready()
    finally:
        code, err = viewer.stop()
    assert "<html" in page.lower() and "viser" in page.lower()
    assert code == 0, err
    assert "tpgmm-wbc view: stopped" in err
    assert any(f"viewing {standing_folder / 'runs' / 'standing.npz'}" in line for line in viewer.lines)
