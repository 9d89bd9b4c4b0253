"""A tuning run's checkpoint as data (checkpoint.json), never as code.

The checkpoint holds what a resumed run needs, as JSON: the configuration, the counts, what
was evaluated, and NSGA-II's state as pymoo keeps it (the population's arrays and the
generator's state), from which the algorithm is rebuilt. Nothing in it is executed: a pickle
would run whatever a crafted file asks the moment it is read, and a run folder is something
users hand each other.

The file carries a SHA-256 over its content (the library versions included), so a damaged
checkpoint (one flipped bit) is refused before anything runs; a checkpoint of other library
versions is refused too (the algorithm's behaviour is theirs); and the content is checked
field by field, so a crafted file with a matching checksum can only describe another NSGA-II
state of the same configuration rules, which is then refused or run as what it says.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import time
import uuid
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np
from pymoo.core.individual import Individual
from pymoo.core.population import Population

from cosim.base.refusal import Refusal
from cosim.base.scratch import partial_file, sweep

FILE = "checkpoint.json"
OLD_PICKLE = "checkpoint.pkl"  # vdsiflc 0.1.0 before this format: never read (it could run code)
FORMAT = "vdsiflc tuning checkpoint"
FORMAT_VERSION = 2
MAX_BYTES = 2**30
_ARRAYS = ("X", "F", "G", "H", "CV")


class CheckpointError(Refusal):
    """A checkpoint that cannot be used; the message says why and what to do."""


def library_versions() -> dict[str, str]:
    """What a resumed run's behaviour depends on: pymoo's algorithm, numpy's generator, vdsiflc."""
    import pymoo

    from vdsiflc._version import __version__

    return {"vdsiflc": __version__, "numpy": np.__version__, "pymoo": pymoo.__version__}


# ------------------------------------------------------------------ plain data


def _plain(value):
    """JSON for value: numpy arrays and scalars as lists and numbers, a non-finite float as
    {"float": "inf"} (JSON has none), sets as sorted lists."""
    kind = type(value)  # the common cases first: a run's evaluations are 10,000 dicts of floats
    if kind is float:
        return value if math.isfinite(value) else {"float": repr(value)}
    if kind is int or kind is str:
        return value
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return {"array": _plain(value.tolist()), "dtype": value.dtype.str, "shape": list(value.shape)}
    if isinstance(value, (set, frozenset)):
        return {"set": sorted(map(str, value))}
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else {"float": repr(float(value))}
    if value is None or isinstance(value, str):
        return value
    raise TypeError(f"a checkpoint cannot hold a {type(value).__name__}")


_DTYPES = {"<f8", "<i8", "|b1"}


def _value(data, where: str):
    """The inverse of _plain; CheckpointError for anything it would not have written."""
    if isinstance(data, list):
        return [_value(v, where) for v in data]
    if isinstance(data, dict):
        if set(data) == {"float"} and data["float"] in ("inf", "-inf", "nan"):
            return float(data["float"])
        if set(data) == {"set"} and isinstance(data["set"], list) and all(isinstance(x, str) for x in data["set"]):
            return set(data["set"])
        if set(data) == {"array", "dtype", "shape"}:
            if data["dtype"] not in _DTYPES or not all(isinstance(n, int) and n >= 0 for n in data["shape"]):
                raise CheckpointError(f"{where}: an array of type {data['dtype']!r}")
            try:
                array = np.array(_value(data["array"], where), dtype=np.dtype(data["dtype"]))
                return array.reshape(data["shape"])
            except (ValueError, TypeError) as exc:
                raise CheckpointError(f"{where}: an array that is not one ({exc})") from None
        return {k: _value(v, f"{where}.{k}") for k, v in data.items()}
    if data is None or isinstance(data, (bool, int, float, str)):
        return data
    raise CheckpointError(f"{where}: unexpected {type(data).__name__}")


# ------------------------------------------------------------------ the algorithm


def algorithm_data(algorithm) -> dict:
    """NSGA-II's state between generations: counters, the generator, the population."""
    pop = []
    for ind in algorithm.pop:
        pop.append({**{k: getattr(ind, f"_{k}") for k in _ARRAYS}, "evaluated": ind.evaluated, "data": ind.data})
    return {"n_iter": algorithm.n_iter, "n_eval": algorithm.evaluator.n_eval,
            "is_initialized": algorithm.is_initialized, "rng": algorithm.random_state.bit_generator.state,
            "termination": {"force_termination": algorithm.termination.force_termination,
                            "perc": algorithm.termination.perc},
            "pop": pop}


def restore_algorithm(algorithm, data: dict, n_var: int, n_obj: int, n_constr: int) -> None:
    """Put the state of algorithm_data into a freshly set-up algorithm of the same problem."""
    where = "algorithm"
    try:
        rng = data["rng"]
        algorithm.random_state.bit_generator.state = rng
        algorithm.n_iter = _count(data["n_iter"], f"{where}.n_iter")
        algorithm.evaluator.n_eval = _count(data["n_eval"], f"{where}.n_eval")
        algorithm.is_initialized = bool(data["is_initialized"])
        algorithm.termination.force_termination = bool(data["termination"]["force_termination"])
        algorithm.termination.perc = float(data["termination"]["perc"])
        individuals = []
        for k, item in enumerate(data["pop"]):
            ind = Individual()
            for name in _ARRAYS:
                value = item[name]
                if value is not None and not isinstance(value, np.ndarray):
                    raise CheckpointError(f"{where}.pop[{k}].{name}: not an array")
                setattr(ind, f"_{name}", value)
            if ind.X.shape != (n_var,) or ind.F.shape != (n_obj,) or ind.G.shape not in ((n_constr,), (0,)):
                raise CheckpointError(f"{where}.pop[{k}]: arrays of the wrong shape for this configuration")
            if not (np.all(np.isfinite(ind.X)) and np.all(np.isfinite(ind.F))):
                raise CheckpointError(f"{where}.pop[{k}]: a decision or objective value is not finite")
            if not isinstance(item["evaluated"], set) or not isinstance(item["data"], dict):
                raise CheckpointError(f"{where}.pop[{k}]: not an individual")
            ind.evaluated = item["evaluated"]
            ind.data = item["data"]
            individuals.append(ind)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        if isinstance(exc, CheckpointError):
            raise
        raise CheckpointError(f"{where}: not an NSGA-II state of this configuration ({type(exc).__name__}: "
                              f"{exc})") from None
    algorithm.pop = Population.create(*individuals) if individuals else Population.empty()
    algorithm._set_optimum()
    algorithm.start_time = time.time()  # pymoo's wall clock for its Result only


def _count(value, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise CheckpointError(f"{where} = {value!r}: not a count")
    return value


# ------------------------------------------------------------------ the file


_CONTENT = '"content": '  # the last key of the file: the content's text follows it to the final brace


class RowsText:
    """The JSON text of an append-only list of rows, each row's made once: a run's checkpoint
    holds every evaluation (125,000 in a million robust runs), and writing them all again after
    every generation took 0.1-0.4 s of a robust run's 3 s generations while the workers waited.
    pieces() is the text as a snapshot of the rows made so far, joined only as it is written
    (by write, in pieces: a thread writing it holds Python's lock for a piece at a time); the
    text is exactly json.dumps(rows) with the checkpoint's separators."""

    PER_PIECE = 2048  # rows joined into one piece: about 1 MB of a robust run's

    def __init__(self) -> None:
        self.parts: list[str] = []

    def pieces(self, rows: list) -> Iterator[str]:
        if len(rows) < len(self.parts):  # not the list it was made from: start again
            self.parts = []
        self.parts += [json.dumps(_plain(r), separators=SEPARATORS, allow_nan=False) for r in rows[len(self.parts):]]
        return _joined(tuple(self.parts), self.PER_PIECE)  # a tuple: later rows are not this snapshot's


def _joined(parts: tuple[str, ...], per: int) -> Iterator[str]:
    yield "["
    for i in range(0, len(parts), per):
        yield ("," if i else "") + ",".join(parts[i:i + per])
    yield "]"


SEPARATORS = (",", ":")  # compact: an indented text of 10,000 evaluations took twice as long to write


def prepare(content: dict, texts: dict[str, str | Iterable[str]] | None = None) -> list[Iterable[str]]:
    """The text of content (plain data, see _plain) in pieces, for write: made now from what
    content holds now (a run goes on changing its state while a thread writes this). `texts`:
    members of content given as their JSON text already, whole or in pieces (RowsText.pieces),
    set in place in the text."""
    token = uuid.uuid4().hex  # a placeholder no content holds
    texts = texts or {}
    plain = _plain({"libraries": library_versions(), **content, **{k: token + k for k in texts}})
    body = json.dumps(plain, separators=SEPARATORS, allow_nan=False)
    cuts = sorted((body.index(json.dumps(token + key)), key) for key in texts)
    pieces: list[Iterable[str]] = []
    at = 0
    for index, key in cuts:
        text = texts[key]
        pieces += [(body[at:index],), (text,) if isinstance(text, str) else text]
        at = index + len(json.dumps(token + key))
    return [*pieces, (body[at:],)]


def _head(sha256: str) -> bytes:
    """The file's start, up to its content: the same length for every checksum."""
    head = json.dumps({"format": FORMAT, "format_version": FORMAT_VERSION, "sha256": sha256})
    return (head[:-1] + ", " + _CONTENT).encode()


def write(pieces: list[Iterable[str]], folder: Path) -> Path:
    """prepare's text and the SHA-256 of it exactly as written, in one JSON object whose last
    member is the content; written whole (a kill leaves the old checkpoint or the new one) and
    synced to disk. The checksum comes first in the file but is known only at the end: its
    place is written with zeros and filled last. The file being written is a held partial file
    (cosim.base.scratch): one a killed run leaves is swept by the next (sweep_partial)."""
    path = folder / FILE
    digest = hashlib.sha256()
    with partial_file(path, sweep_stale=True) as tmp, open(tmp, "wb") as f:
        f.write(_head("0" * 64))
        for piece in itertools.chain.from_iterable(pieces):
            data = piece.encode()  # ASCII: json.dumps escapes the rest
            digest.update(data)
            f.write(data)
        f.write(b"}\n")
        f.seek(0)
        f.write(_head(digest.hexdigest()))
        f.flush()
        os.fsync(f.fileno())
    return path


def sweep_partial(folder: Path) -> None:
    """Remove the partial checkpoint a run killed while writing one left in folder (before the
    folder is checked for files its writer did not write); one a live run holds stays."""
    sweep(folder, (f".{FILE}.partial-",))


def save(content: dict, folder: Path, texts: dict[str, str | Iterable[str]] | None = None) -> Path:
    """prepare and write, now."""
    return write(prepare(content, texts), folder)


def load(folder: Path) -> dict:
    """The content of folder's checkpoint, checked: the format, the checksum of the content's
    text (any changed byte of it is refused, a changed digit that means the same double too),
    the library versions; CheckpointError (a ValueError) saying why otherwise, before anything
    runs."""
    path = folder / FILE
    if not path.is_file():
        if (folder / OLD_PICKLE).is_file():
            raise CheckpointError(f"{folder / OLD_PICKLE} was written by an older vdsiflc as a Python pickle, which "
                                  "this version does not read (reading one can run code): start a new run")
        raise Refusal(f"{folder} holds no tuning checkpoint ({FILE})")
    if path.stat().st_size > MAX_BYTES:
        raise CheckpointError(f"{path}: {path.stat().st_size} bytes, more than a checkpoint holds ({MAX_BYTES})")
    damaged = f"{path} is damaged or was edited"
    try:
        text = path.read_bytes().decode("utf-8")
        wrapper = json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(f"{c} is not JSON")))
    except (ValueError, UnicodeDecodeError) as exc:
        raise CheckpointError(f"{damaged}: it is not JSON ({exc}); start a new run") from None
    if not isinstance(wrapper, dict) or wrapper.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a vdsiflc tuning checkpoint")
    if wrapper.get("format_version") != FORMAT_VERSION or not isinstance(wrapper.get("content"), dict):
        raise CheckpointError(f"{path}: format version {wrapper.get('format_version')!r}; this vdsiflc reads "
                              f"version {FORMAT_VERSION}: start a new run")
    start, end = text.find(_CONTENT), text.rfind("}")
    body = text[start + len(_CONTENT):end] if 0 <= start < end else ""
    if hashlib.sha256(body.encode()).hexdigest() != wrapper.get("sha256"):
        raise CheckpointError(f"{damaged}: its content does not match its SHA-256 checksum; start a new run (or "
                              "restore the file)")
    content = wrapper["content"]
    written, now = content.get("libraries"), library_versions()
    if written != now:
        written = written if isinstance(written, dict) else {}
        changed = [k for k in now if written.get(k) != now[k]]
        raise CheckpointError(f"{path} was written with " + ", ".join(f"{k} {written.get(k)}" for k in changed)
                              + "; this is " + ", ".join(f"{k} {now[k]}" for k in changed)
                              + ": resume with the versions it was written with, or start a new run")
    return _value(content, "checkpoint")
