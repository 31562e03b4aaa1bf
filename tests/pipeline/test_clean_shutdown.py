"""An own cluster's shutdown after a successful run prints no warnings."""

from __future__ import annotations

import logging

from pfsurvey.compute.executor import open_client, quiet_loggers


def _square(x):
    return x * x


def test_quiet_loggers_restores_levels():
    lg = logging.getLogger("pfsurvey.test.quiet")
    lg.setLevel(logging.INFO)
    with quiet_loggers(["pfsurvey.test.quiet"]):
        assert not lg.isEnabledFor(logging.WARNING) and lg.isEnabledFor(logging.ERROR)
    assert lg.level == logging.INFO


def test_closing_an_own_cluster_with_results_held_warns_nothing(caplog):
    caplog.set_level(logging.WARNING)  # what the CLI's handler shows (`setup_logging`)
    with open_client(workers=2) as client:
        futs = client.map(_square, range(8))  # held past the shutdown: the warning's cause
        assert client.gather(futs) == [x * x for x in range(8)]
    warned = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert warned == []


def test_an_own_cluster_without_a_dashboard_leaves_port_8787_alone(recwarn):
    """Two runs on one box (nightly runs side by side) must not warn about the port."""
    import socket

    s = socket.socket()
    try:
        s.bind(("127.0.0.1", 8787))
        s.listen(1)
    except OSError:
        pass  # already taken by something else: the case this test is about
    try:
        with open_client(workers=1) as client:
            assert client.submit(_square, 3).result() == 9
            http = client.cluster.scheduler.services.get("dashboard")
            ports = {sock.getsockname()[1] for sock in http._sockets.values()}
            assert 8787 not in ports
    finally:
        s.close()
    assert not [w for w in recwarn if "already in use" in str(w.message)]
