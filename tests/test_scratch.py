"""What a killed run leaves is swept by the next one, and only that (cosim.base.scratch): a folder by
its marker and a file by its name, each only when no live process holds its lock; a result set
aside for a swap that a kill interrupted goes back into its place."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
from pathlib import Path

import pytest

from cosim.base.result_folders import MARKER, written_whole
from cosim.base.scratch import partial_file, release, sweep, temporary_folder


def _hold_and_wait(parent: str, ready, prefix: str) -> None:
    temporary_folder(prefix, parent, "cosim verify")
    with partial_file(Path(parent) / "j.xml"):
        ready.set()
        signal.pause()


@pytest.fixture
def live(tmp_path):
    """A live process holding a staging folder and a partial file in tmp_path."""
    ctx = multiprocessing.get_context("fork")
    ready = ctx.Event()
    p = ctx.Process(target=_hold_and_wait, args=(str(tmp_path), ready, ".o.partial-"))
    p.start()
    assert ready.wait(10)
    yield p
    p.kill()
    p.join()


def test_what_a_live_run_holds_is_never_swept_and_what_it_left_is(tmp_path, live):
    held = sorted(p.name for p in tmp_path.iterdir())
    assert len(held) == 2
    sweep(tmp_path, (".o.partial-", ".j.xml.partial-"))
    assert sorted(p.name for p in tmp_path.iterdir()) == held  # in use: left
    live.kill()
    live.join()
    (tmp_path / ".o.partial-mine0000").mkdir()  # a name like ours, but no marker: not ours
    (tmp_path / ".o.partial-mine0000" / "thesis.tex").write_text("years of work")
    sweep(tmp_path, (".o.partial-", ".j.xml.partial-"))
    assert sorted(p.name for p in tmp_path.iterdir()) == [".o.partial-mine0000"]


def test_a_result_set_aside_by_a_killed_swap_goes_back(tmp_path):
    out = tmp_path / "o"
    with written_whole(out, "cosim verify") as stage:
        (stage / "verdicts.json").write_text("the earlier result\n")
    # what a kill between the two renames of a replacement leaves: the result aside, its place empty
    aside = temporary_folder(".o.old-", tmp_path, "cosim verify")
    os.rename(out, aside / "run")
    release(aside)  # its lock gone, as when the process that held it was killed
    with pytest.raises(RuntimeError), written_whole(out, "cosim verify"):
        raise RuntimeError("the next run fails")
    assert (out / "verdicts.json").read_text() == "the earlier result\n"
    assert json.loads((out / MARKER).read_text())["written_by"] == "cosim verify"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]
