"""A viewer that cannot listen says so at once (exit 2, one line), never waits forever.

Only local binds are tried: 192.0.2.1 is a documentation address (RFC 5737) that no machine
has, so binding to it fails with nothing sent; ``.invalid`` names never resolve (RFC 6761).
"""

from __future__ import annotations

import socket
import threading

import pytest

from cgsim.cli import main
from cgsim.errors import ConfigError
from cgsim.record import McapRecorder
from cgsim.record.synthetic import SyntheticFlightConfig, replay_events, synthetic_events
from cgsim.viz import server as viewer_server
from cgsim.viz.server import SceneServer, ViewerConfig, bindable_port

NOT_HERE = "192.0.2.1"
NO_SUCH_NAME = "no-such-host.invalid"

pytestmark = pytest.mark.timeout(120)  # a regression would hang: fail instead


@pytest.mark.parametrize(
    ("host", "message"),
    [(NOT_HERE, "not an address of this machine"), (NO_SUCH_NAME, "does not resolve")],
)
def test_scene_server_refuses_a_host_it_cannot_bind(host: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        SceneServer(ViewerConfig(host=host, port=0))
    assert host in str(info.value) and "127.0.0.1" in str(info.value)  # names the way out


@pytest.mark.parametrize("command", ["view", "fly"])
@pytest.mark.parametrize("host", [NOT_HERE, NO_SUCH_NAME])
def test_view_and_fly_exit_2_with_one_line(command, host, capsys) -> None:
    argv = [command, "dead_end", "--host", host, "--port", "0"]
    argv += ["--no-block"] if command == "view" else ["--viser", "--no-log"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"cgsim {command}: error: viewer: host {host!r}")


def test_replay_exits_2_for_a_bad_host(tmp_path, capsys) -> None:
    log = tmp_path / "flight.mcap"
    replay_events(McapRecorder(log), synthetic_events(SyntheticFlightConfig(duration_s=1.0)))
    assert main(["replay", str(log), "--host", NOT_HERE, "--port", "0", "--no-block"]) == 2
    assert "not an address of this machine" in capsys.readouterr().err


def test_local_hosts_bind() -> None:
    for host in ("127.0.0.1", "localhost", "0.0.0.0", ""):
        assert bindable_port(host, 0) == 0


def test_a_busy_port_moves_up_and_none_free_is_an_error() -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        got = bindable_port("127.0.0.1", port)
        assert got != port and port < got < port + viewer_server.PORT_TRIES
    with socket.socket() as top:
        try:
            top.bind(("127.0.0.1", 65535))
        except OSError:
            pytest.skip("port 65535 is in use on this machine")
        top.listen()
        # viser would step past 65535 and its server thread would die, leaving the caller waiting
        with pytest.raises(ConfigError, match="no free port"):
            SceneServer(ViewerConfig(host="127.0.0.1", port=65535))


def test_a_name_server_that_never_answers_times_out(monkeypatch) -> None:
    # fault injection: a resolver that blocks (a real one does when the name server is down)
    never = threading.Event()

    def blocked(*args, **kwargs):
        never.wait(30)
        raise socket.gaierror("unreachable")

    monkeypatch.setattr(viewer_server, "RESOLVE_TIMEOUT_S", 0.5)
    monkeypatch.setattr(viewer_server.socket, "getaddrinfo", blocked)
    try:
        with pytest.raises(ConfigError, match="did not resolve within 0.5 s"):
            bindable_port("some.host.example", 0)
    finally:
        never.set()
