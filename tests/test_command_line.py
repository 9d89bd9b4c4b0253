"""The one runner of every command (cosim.base.command_line): a refusal is its message and exit 2,
a bug is its traceback and exit 70 (never mistaken for a refusal or a failed verdict), and
`--debug` shows a refusal's traceback in each of `cosim`, `cosim verify` and `vdsiflc`."""

from __future__ import annotations

import subprocess
import sys

import pytest
from fmu_driver import cli_refused, run_main


def cosim(*args):
    from cosim.cli import main

    return run_main(main, args)


def vdsiflc(*args):
    from vdsiflc.cli import main

    return run_main(main, args)


@pytest.mark.parametrize("where, bug", [("cosim.cli.run", ValueError("a plain ValueError from a slip")),
                                        ("cosim.cli.run", KeyError("boom"))])
def test_a_bug_shows_its_traceback_and_exits_70(monkeypatch, where, bug):
    def broken(args):
        raise bug

    monkeypatch.setattr(where, broken)
    done = cosim("anything.ssp")
    assert done.returncode == 70, done.stderr
    assert "a bug of the program" in done.stderr and "Traceback" in done.stderr and type(bug).__name__ in done.stderr


def test_a_bug_in_a_vdsiflc_command_is_not_a_refusal(monkeypatch):
    def broken(*args, **kwargs):
        raise ValueError("a slip in the code, not the user's input")

    monkeypatch.setattr("vdsiflc.commands.pick.pick", broken)
    monkeypatch.setattr("vdsiflc.commands.pick.pick_output", lambda *a: type("Ok", (), {"check": lambda s: None})())
    done = vdsiflc("pick", "run", "--index", "1")
    assert done.returncode == 70 and "Traceback" in done.stderr


def test_a_refusal_is_its_message_and_exit_2(tmp_path):
    cli_refused(cosim(tmp_path / "nosuch.ssp"), "nosuch.ssp: no such file")
    cli_refused(cosim("verify", str(tmp_path / "nosuch.toml")), "nosuch.toml")


@pytest.mark.parametrize("command", [["-m", "cosim", "--debug", "nosuch.ssp"],
                                     ["-m", "cosim", "verify", "--debug", "nosuch.toml"],
                                     ["-m", "vdsiflc.cli", "--debug", "simulate", "--set", "mode=1.5"]])
def test_debug_shows_the_traceback_of_a_refusal(tmp_path, command):
    done = subprocess.run([sys.executable, *command], cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode != 0 and "Traceback" in done.stderr, done.stderr
    plain = subprocess.run([sys.executable, *[c for c in command if c != "--debug"]], cwd=tmp_path,
                           capture_output=True, text=True)
    assert plain.returncode == 2 and "Traceback" not in plain.stderr, plain.stderr
