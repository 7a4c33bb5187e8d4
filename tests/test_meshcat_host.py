"""Meshcat's host (pa_drake.viz.start_meshcat): refused when empty, resolved within 5 s
(interruptible), served beyond this machine only when named, with a warning."""

import socket
import time

import pytest

from pa_drake import viz
from pa_drake.cli import main


def test_an_empty_host_is_refused_before_anything(tmp_path, capsys):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("duration: 1\nsegments:\n  - start: 0\n")
    code = main(
        ["run", str(scenario), "--out", str(tmp_path / "out"), "--meshcat", "--host", "", "--quiet"]
    )
    assert code == 2
    assert capsys.readouterr().err.strip() == (
        "error: --host '': the host is empty (it would serve on every interface): name one, "
        "e.g. localhost, or 0.0.0.0 for every interface"
    )
    assert not (tmp_path / "out").exists()


def test_a_host_that_does_not_resolve_in_time_fails_within_the_timeout(monkeypatch):
    def stalls(*args, **kwargs):
        time.sleep(30.0)

    monkeypatch.setattr(socket, "getaddrinfo", stalls)
    start = time.perf_counter()
    with pytest.raises(viz.MeshcatHostError, match=r"did not resolve within 0\.5 s"):
        viz.resolve_host("slow.example", timeout=0.5)
    assert time.perf_counter() - start < 1.5
    assert viz.HOST_RESOLVE_TIMEOUT == 5.0


def test_an_unknown_host_is_reported():
    with pytest.raises(viz.MeshcatHostError, match="does not resolve"):
        viz.resolve_host("no-such-host.invalid")


def test_a_non_local_host_is_served_as_named_with_a_warning(monkeypatch):
    served = []

    class FakeMeshcat:
        def __init__(self, params):
            served.append(params.host)

    monkeypatch.setattr(viz, "Meshcat", FakeMeshcat)
    warnings = []
    viz.start_meshcat("0.0.0.0", warn=warnings.append)
    assert served == ["0.0.0.0"]
    assert warnings and "anyone who can reach it on the network" in warnings[0]
    warnings.clear()
    viz.start_meshcat("localhost", warn=warnings.append)
    assert warnings == [] and served[-1] == "localhost"
