"""``flexteleop serve`` and ``flexteleop device sim``: registration and refusals."""

import pytest
from click.testing import CliRunner

from flexteleop.cli.main import cli, main


def _fails(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 1
    return capsys.readouterr().err


def test_commands_are_registered():
    out = CliRunner().invoke(cli, ["--help"]).output
    assert "serve" in out and "device" in out
    help_serve = CliRunner().invoke(cli, ["serve", "--help"]).output
    for opt in ("--listen", "--duration-s", "--out", "--json", "--allow-remote",
                "--watchdog-ms", "--until-disabled"):
        assert opt in help_serve
    assert "--sync" in CliRunner().invoke(cli, ["device", "sim", "--help"]).output


def test_non_loopback_needs_the_flag(capsys):
    err = _fails(["serve", "teleop_1khz", "--listen", "10.1.2.3:0"], capsys)
    assert err.startswith("error: --listen 10.1.2.3:0: ") and "--allow-remote" in err
    err = _fails(["device", "sim", "teleop_1khz", "--connect", "10.1.2.3:5"], capsys)
    assert err.startswith("error: --connect 10.1.2.3:5: ")


def test_continuous_scenario_needs_a_rate(capsys):
    err = _fails(["serve", "fig3", "--listen", "127.0.0.1:0", "--duration-s", "0.01"],
                 capsys)
    assert "error: rate_hz" in err and "--rate-hz" in err


def test_unknown_scenario_is_an_error(capsys):
    err = _fails(["serve", "no-such-scenario", "--listen", "127.0.0.1:0"], capsys)
    assert err.startswith("error:") and "no-such-scenario" in err


def test_runtime_bench_is_registered_with_a_short_default(monkeypatch):
    from flexteleop.bench import bench_names
    from flexteleop.bench import runtime as rb
    from flexteleop.errors import ParameterError

    assert "runtime" in bench_names()
    monkeypatch.delenv(rb.ENV_DURATION, raising=False)
    assert rb._duration() == 2.0
    monkeypatch.setenv(rb.ENV_DURATION, "60")
    assert rb._duration() == 60.0
    monkeypatch.setenv(rb.ENV_DURATION, "-1")
    with pytest.raises(ParameterError, match=rb.ENV_DURATION):
        rb._duration()


# The library names the rate ``rate_hz``; the CLI's error line names the option as the
# user typed it (cli/main.py maps library names to typed options: ``--rate-hz 0: ...``).
RATE_NAMED = "error: --rate-hz "


@pytest.mark.parametrize("scenario", ["fig11", "ctr5", "teleop_1khz"])
def test_bad_rate_is_an_error_before_the_port_is_bound(capsys, scenario):
    # 1e7 Hz is a 0.1 us period: no served loop can keep it
    for rate in ("0", "-5", "nan", "inf", "1e7"):
        err = _fails(["serve", scenario, "--listen", "127.0.0.1:0", "--rate-hz", rate], capsys)
        assert err.startswith(RATE_NAMED) and len(err.splitlines()) == 1, err
        assert "listening on" not in err
    err = _fails(["serve", scenario, "--listen", "127.0.0.1:0", "--rate-hz", "1e7"], capsys)
    assert "at most 100000 Hz" in err


def test_device_sim_refuses_a_bad_rate_before_any_socket(capsys):
    for rate in ("0", "nan", "1e7"):
        err = _fails(["device", "sim", "ctr5", "--rate-hz", rate], capsys)
        assert err.startswith(RATE_NAMED) and len(err.splitlines()) == 1, err


def test_device_sim_binds_an_interface_that_can_reach_a_remote_server(monkeypatch):
    # a socket bound to 127.0.0.1 cannot send to another machine: with --allow-remote
    # and a non-loopback server the device binds every interface
    import flexteleop.runtime.devices.udp as udp

    bound = []

    class _Stop(Exception):
        pass

    def fake_endpoint(host, port=0):
        bound.append(host)
        raise _Stop

    monkeypatch.setattr(udp, "UdpEndpoint", fake_endpoint)
    for connect, local in (("10.1.2.3:5", "0.0.0.0"), ("[fd00::7]:5", "::"),
                           ("127.0.0.1:5", "127.0.0.1"), ("[::1]:5", "::1")):
        res = CliRunner().invoke(cli, ["device", "sim", "teleop_1khz", "--connect", connect,
                                       "--allow-remote", "--duration-s", "0.01"])
        assert "_Stop" in res.output and bound[-1] == local, (connect, res.output)
