"""A tuning checkpoint is data, checked whole before anything runs: a pickle is never unpickled,
every bit flip and every edit is refused (its SHA-256), one written with other library versions
is refused, and a run resumed from it continues exactly as the run it was saved from."""

from __future__ import annotations

import json
import random
import shutil

import numpy as np
import pytest
from cli_runs import tree, vdsiflc
from fmu_driver import cli_refused

from cosim.base.result_folders import MARKER


def test_a_crafted_pickle_checkpoint_is_never_unpickled(tmp_path):
    import pickle

    marker = tmp_path / "code-ran"

    class Crafted:
        def __reduce__(self):
            return (exec, (f"open({str(marker)!r}, 'w').write('x')",))

    run = tmp_path / "run"
    run.mkdir()
    (run / "checkpoint.pkl").write_bytes(pickle.dumps(Crafted()))
    (run / MARKER).write_text(json.dumps({"written_by": "vdsiflc tune", "files": ["checkpoint.pkl"]}))
    cli_refused(vdsiflc("tune", "--resume", run), "checkpoint.pkl", "pickle", "does not read")
    assert not marker.exists()


def test_every_single_bit_flip_of_a_checkpoint_is_refused_before_anything_runs(tuning_run):
    from vdsiflc.tuning.checkpoint import CheckpointError
    from vdsiflc.tuning.nsga2 import load_checkpoint

    raw = (tuning_run / "checkpoint.json").read_bytes()
    rng = random.Random(300)
    with_copy = tuning_run.parent / "flipped"
    shutil.copytree(tuning_run, with_copy, dirs_exist_ok=True)
    refused = 0
    for _ in range(300):
        bit = rng.randrange(8 * len(raw))
        flipped = bytearray(raw)
        flipped[bit // 8] ^= 1 << (bit % 8)
        (with_copy / "checkpoint.json").write_bytes(bytes(flipped))
        try:
            load_checkpoint(with_copy)
        except CheckpointError as exc:
            assert "checkpoint.json" in str(exc)
            refused += 1
    assert refused == 300
    (with_copy / "checkpoint.json").write_bytes(raw)
    load_checkpoint(with_copy)  # the intact file loads


def test_an_edited_settling_time_is_refused_by_the_command_and_changes_nothing(tuning_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(tuning_run, run)
    text = (run / "checkpoint.json").read_text()
    data = json.loads(text)
    ts = data["content"]["evaluated"][0]["settling_time"]
    data["content"]["evaluated"][0]["settling_time"] = ts + 1.0  # an edit that stays valid JSON
    (run / "checkpoint.json").write_text(json.dumps(data, indent=1))
    before = tree(run)
    cli_refused(vdsiflc("tune", "--resume", run, "--workers", "1"), "does not match its SHA-256 checksum")
    assert tree(run) == before


def test_resuming_from_the_checkpoint_continues_exactly(tmp_path):
    """An NSGA-II run rebuilt from its checkpoint asks for the same generations as the run it was
    saved from, kept in memory (the reference), to its end."""
    from pymoo.problems.static import StaticProblem

    from vdsiflc.tuning import checkpoint
    from vdsiflc.tuning.config import load_config
    from vdsiflc.tuning.nsga2 import checkpoint_pieces, load_checkpoint, new_run

    def generation(state) -> np.ndarray:  # a cheap stand-in for the FMU runs: three smooth objectives
        pop = state.algorithm.ask()
        X = pop.get("X")
        F = np.column_stack([X[:, 0] ** 2 + X[:, 1], (X[:, 0] - 2) ** 2 + X[:, 2], np.sin(X[:, 3]) + X[:, 4]])
        state.algorithm.evaluator.eval(StaticProblem(state.algorithm.problem, F=F), pop)
        state.algorithm.tell(infills=pop)
        state.history.append({"generation": state.algorithm.n_gen - 1})
        return X

    original = new_run(load_config("paper"), 12, 8, 3)
    for _ in range(3):
        generation(original)
    checkpoint.write(checkpoint_pieces(original), tmp_path)
    resumed = load_checkpoint(tmp_path)
    while original.algorithm.has_next():
        np.testing.assert_array_equal(generation(original), generation(resumed))
    assert not resumed.algorithm.has_next()
    np.testing.assert_array_equal(original.algorithm.opt.get("F"), resumed.algorithm.opt.get("F"))


def test_the_incremental_evaluations_text_writes_what_json_dumps_writes(tmp_path):
    """RowsText (the evaluations' JSON made once per row) gives what a whole json.dumps
    of them gives, over appends, with a non-finite value, and for a list that is not its own."""
    from vdsiflc.tuning import checkpoint

    rows, text = [{"generation": 1, "t_s": 12.5, "itae": 3.0}], checkpoint.RowsText()
    content = {"config": {"name": "x"}, "n": 3}
    whole, spliced = tmp_path / "whole", tmp_path / "spliced"
    whole.mkdir(), spliced.mkdir()
    for extra in ([], [{"generation": 2, "t_s": float("inf"), "itae": 1e300}], [{"generation": 3, "t_s": -0.0}]):
        rows += extra
        checkpoint.save({**content, "evaluated": rows}, whole)
        checkpoint.save(content, spliced, texts={"evaluated": text.pieces(rows)})
        assert checkpoint.load(whole) == checkpoint.load(spliced)
        assert checkpoint.load(spliced)["evaluated"][1:2] == [{"generation": 2, "t_s": float("inf"), "itae": 1e300}][
            :len(rows) - 1]
    assert "".join(text.pieces(rows[:1])) == json.dumps([checkpoint._plain(rows[0])], separators=checkpoint.SEPARATORS)


def test_a_checkpoint_of_other_library_versions_is_refused(tuning_run, tmp_path, monkeypatch):
    from vdsiflc.tuning import checkpoint
    from vdsiflc.tuning.nsga2 import load_checkpoint

    run = tmp_path / "run"
    shutil.copytree(tuning_run, run)
    content = json.loads((run / "checkpoint.json").read_text())["content"]
    monkeypatch.setattr(checkpoint, "library_versions", lambda: {**content["libraries"], "pymoo": "0.0.1"})
    checkpoint.save({k: v for k, v in content.items() if k != "libraries"}, run)  # a whole, honest file
    monkeypatch.undo()
    with pytest.raises(checkpoint.CheckpointError, match=r"written with pymoo 0\.0\.1; this is pymoo .*new run"):
        load_checkpoint(run)


def test_spaced_checkpoints_keep_the_first_and_last_generation_and_resume_to_the_same_front(tmp_path, monkeypatch):
    """A long run saves as often as a save costs at most 1 / (1 + SPACING) of it (Checkpoints): with
    every save counted as expensive and the spacing endless, the first generation and the last are
    saved and none between, and a run resumed from the first generation's checkpoint ends on the
    front of the uninterrupted run, to the bit (real FMU runs, a small population)."""
    from vdsiflc.tuning import backends, nsga2
    from vdsiflc.tuning.config import load_config

    saved: list[int] = []
    write = nsga2.Checkpoints._write  # each save, on the thread or in the run

    def recording(self, pieces, generations, started):
        write(self, pieces, generations, started)
        saved.append(generations)
        if generations == 1:
            shutil.copy(self.out / nsga2.CHECKPOINT, tmp_path / "first.json")

    monkeypatch.setattr(nsga2.Checkpoints, "_write", recording)
    monkeypatch.setattr(nsga2.Checkpoints, "CHEAP", 0.0)
    monkeypatch.setattr(nsga2.Checkpoints, "SPACING", 1e9)
    config = load_config("paper")
    backend = backends.serial(config)
    try:
        whole = nsga2.run(nsga2.new_run(config, 8, 4, 5), backend, after_generation=nsga2.Checkpoints(tmp_path))
        assert saved == [1, 4]
        (tmp_path / "resume").mkdir()
        shutil.copy(tmp_path / "first.json", tmp_path / "resume" / nsga2.CHECKPOINT)
        resumed = nsga2.run(nsga2.load_checkpoint(tmp_path / "resume"), backend)
    finally:
        backend.close()
    for a, b in zip(nsga2.front(whole), nsga2.front(resumed), strict=True):
        np.testing.assert_array_equal(a, b)
    assert resumed.evaluated == whole.evaluated


def test_a_checkpoint_written_in_pieces_is_the_whole_json_text_with_its_checksum(tmp_path):
    """write's file, pieces and a checksum filled in last, is byte for byte what the format says
    (json.dumps of the content, its SHA-256 before it), with RowsText's evaluations in pieces of
    any size, and load gives the content back."""
    import hashlib

    from vdsiflc.tuning import checkpoint

    rng = random.Random(7)
    rows = [{"generation": k // 10, "t_s": rng.uniform(10, 60), "itae": 10 ** rng.uniform(2, 4), "name": "s\u00e9a"}
            for k in range(237)]
    content = {"config": {"name": "x"}, "history": [{"generation": 1, "hv": 3.5}], "n": 3}
    body = json.dumps({"libraries": checkpoint.library_versions(), **content, "evaluated": rows}, separators=(",", ":"))
    head = json.dumps({"format": checkpoint.FORMAT, "format_version": checkpoint.FORMAT_VERSION,
                       "sha256": hashlib.sha256(body.encode()).hexdigest()})
    expected = (head[:-1] + ', "content": ' + body + "}\n").encode()
    for per in (1, 5, 236, 237, 10_000):
        text = checkpoint.RowsText()
        text.PER_PIECE = per
        text.pieces(rows[:100])  # made in two appends, as a run makes it
        checkpoint.write(checkpoint.prepare(content, texts={"evaluated": text.pieces(rows)}), tmp_path)
        assert (tmp_path / checkpoint.FILE).read_bytes() == expected
        assert checkpoint.load(tmp_path)["evaluated"] == rows
    assert not (tmp_path / (checkpoint.FILE + ".partial")).exists()


def test_a_save_on_the_thread_holds_the_generation_it_was_made_for(tmp_path, monkeypatch):
    """The run goes on while the thread writes: what the thread writes is the state at the
    generation, not what the run has appended since (the write is held until the run has)."""
    import threading

    from vdsiflc.tuning import checkpoint, nsga2
    from vdsiflc.tuning.config import load_config

    state = nsga2.new_run(load_config("paper"), 8, 3, 1)
    state.algorithm.ask()
    state.history.append({"generation": 1})
    state.evaluated.append({"generation": 1, "t_s": 20.0})
    go_on, write = threading.Event(), checkpoint.write
    monkeypatch.setattr(checkpoint, "write", lambda pieces, out: (go_on.wait(10), write(pieces, out)))
    saves = nsga2.Checkpoints(tmp_path)
    saves.cost = saves.CHEAP  # as after a save that cost enough to go to the thread
    saves(state)
    state.history.append({"generation": 2})
    state.evaluated.append({"generation": 2, "t_s": 21.0})
    go_on.set()
    saves.finish()
    content = checkpoint.load(tmp_path)
    assert content["history"] == [{"generation": 1}] and content["evaluated"] == [{"generation": 1, "t_s": 20.0}]
    assert saves.saved == 1


def test_a_save_that_fails_on_the_thread_is_raised_in_the_run_and_logged_when_it_ends(tmp_path, caplog):
    """A failed background save is not lost: the run raises it at its next generation, and a run
    already ending on another error logs it."""
    from vdsiflc.tuning import nsga2
    from vdsiflc.tuning.config import load_config

    state = nsga2.new_run(load_config("paper"), 8, 3, 1)
    state.algorithm.ask()
    state.history.append({"generation": 1})
    for raise_failure in (True, False):
        saves = nsga2.Checkpoints(tmp_path / "gone")  # no such folder: the write fails
        saves.cost = saves.CHEAP  # on the thread
        saves(state)
        saves._writer.join()
        if raise_failure:
            with pytest.raises(FileNotFoundError, match="gone"):
                saves(state)
        else:
            saves.finish(raise_failure=False)
            assert "the checkpoint after generation 1 was not saved" in caplog.text
        assert saves.saved == 0 and saves._writer is None


def test_a_cheap_save_is_made_before_the_run_goes_on_and_an_expensive_one_beside_it(tmp_path, monkeypatch):
    """Until a save costs CHEAP seconds, each is written before the call returns (the progress
    line after it means the generation is saved); after one that did, the next goes to the
    thread and the call returns while it is written."""
    import threading

    from vdsiflc.tuning import checkpoint, nsga2
    from vdsiflc.tuning.config import load_config

    state = nsga2.new_run(load_config("paper"), 8, 5, 1)
    state.algorithm.ask()
    writers: list[str] = []
    write = checkpoint.write
    monkeypatch.setattr(checkpoint, "write",
                        lambda pieces, out: (writers.append(threading.current_thread().name), write(pieces, out)))
    saves = nsga2.Checkpoints(tmp_path)
    for generation in (1, 2):
        state.history.append({"generation": generation})
        saves(state)
        assert saves.saved == generation and saves._writer is None
    saves.cost = saves.CHEAP
    state.history.append({"generation": 3})
    saves(state)
    saves.finish()
    assert saves.saved == 3
    assert writers == ["MainThread", "MainThread", "vdsiflc checkpoint"]
