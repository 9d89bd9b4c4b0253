"""The controller keeps its buffers from run to run (fmu_src/controller/controller.c, WeightBlock):
across the refreshes of initialisation mode and across fmi2Reset, each history reallocated only when
its length or the fd_input layout changes, each order's weights refilled only when its window or its
order does. One instance taken through runs that change each thing the buffers depend on gives, run
by run, the bits of a fresh instance's run with the same parameters, and holds the memory the fresh
one holds; an allocation that fails leaves it as it was; an FMU state restores across a change of
sizes; and the depth loop, which resets its instances between runs, gives a fresh loop's bits. The
same holds for the tail's exponentials, kept order slot by order slot (controller.c, TailOrder)."""

from __future__ import annotations

import fmu_driver
import numpy as np
import pytest
from fmpy import calloc, free
from fmu_driver import CONTROLLER_OUTPUTS, Slave, refused

H = 0.01  # the communication step
N = 500  # steps a run
STOP = N * H

# the parameters each run sets, all of them every run (a reset instance starts from the defaults)
NAMES = ("mode", "h", "memory", "fd_input", "tau", "alpha1", "alpha2", "alpha3", "alpha_siflc")

# each run's changes over the defaults (memory 10 s, h 0.01 s: 1000 samples, more than a run takes)
# and the sea it dives in; in this order, each run changes one thing the buffers depend on
RUNS = [
    ("a window with a tail", {"memory": 3.0}, 0),
    ("alpha3 only (a tuning's next candidate)", {"memory": 3.0, "alpha3": 0.37}, 0),
    ("nothing (a robust run's next sea)", {"memory": 3.0, "alpha3": 0.37}, 1),
    ("alpha1 and alpha2", {"memory": 3.0, "alpha3": 0.37, "alpha1": 0.8, "alpha2": 1.6}, 1),
    ("SIFLC, the order alpha1 was", {"memory": 3.0, "mode": 1, "alpha_siflc": 0.8}, 0),
    ("SIFLC, an integer order", {"memory": 3.0, "mode": 1, "alpha_siflc": 1.0}, 0),
    ("VD-SIFLC again", {"memory": 3.0}, 0),
    ("fd_input = 1", {"memory": 3.0, "fd_input": 1}, 0),
    ("fd_input = 1, a longer window", {"memory": 7.0, "fd_input": 1}, 1),
    ("fd_input = 0, a window under the tail's (direct sums)", {"memory": 1.5}, 0),
    ("h, the same window in samples", {"memory": 3.0, "h": 0.02}, 0),
    ("a shorter window of as many blocks", {"memory": 1.45}, 1),
    ("tau past the window (a longer ring, the same weights)", {"memory": 1.5, "tau": 4.0}, 1),
    ("full memory (the window from the stop time)", {"memory": 0.0}, 0),
    ("the defaults", {}, 1),
]


def sea(which: int):
    """z_ref and z for each step: a dive to 20 m and a sea on it (two of them)."""
    t = H * np.arange(N)
    z = 20 * (1 - np.exp(-0.08 * t)) + 0.3 * np.sin((0.5 + 0.2 * which) * t) + 0.05 * which * np.cos(3.1 * t)
    return np.full(N, 20.0), z


@pytest.fixture(scope="module")
def defaults(controller_md):
    kind = {"Real": float, "Integer": int}
    return {v.name: kind[v.type](v.start) for v in controller_md.modelVariables if v.name in NAMES}


class Heap:
    """An instance's allocator: fmpy's calloc and free with the live blocks kept, and the n-th
    allocation from now made to fail (fail_in)."""

    def __init__(self) -> None:
        self.live: dict[int, int] = {}
        self.countdown = 0

    def fail_in(self, n: int) -> None:
        self.countdown = n

    def alloc(self, n, size):
        if self.countdown > 0:
            self.countdown -= 1
            if self.countdown == 0:
                return None
        p = calloc(n, size)
        if p:
            self.live[p] = n * size
        return p

    def release(self, p) -> None:
        if p:
            del self.live[p]
            free(p)

    @property
    def size(self) -> int:
        return sum(self.live.values())


def instance(controller_dir, controller_md, monkeypatch, name="controller"):
    heap = Heap()
    with monkeypatch.context() as mp:  # Slave hands fmu_driver's calloc and free to the FMU
        mp.setattr(fmu_driver, "calloc", heap.alloc)
        mp.setattr(fmu_driver, "free", heap.release)
        s = Slave(str(controller_dir), controller_md, name)
    return s, heap


def initialise(s, params, which, before=()):
    """Set up and initialise, refreshing the outputs in initialisation mode after each of `before`
    (other parameters: reads whose outputs are dropped), then set, get, set, get, exit, get; returns
    the reads after `before`."""
    ref, z = sea(which)
    s.set(**params)
    s.fmu.setupExperiment(startTime=0.0, stopTime=STOP)
    s.fmu.enterInitializationMode()
    vrs = [s.vr[o] for o in CONTROLLER_OUTPUTS]
    for other in before:
        s.set(**other, z_ref=ref[0], z=z[0] + 1.0)
        s.fmu.getReal(vrs)
    s.set(**params)
    reads = []
    s.set(z_ref=ref[0] - 5.0, z=z[0] + 2.0)
    reads.append(s.fmu.getReal(vrs))
    s.set(z_ref=ref[0], z=z[0])
    reads.append(s.fmu.getReal(vrs))
    reads.append(s.fmu.getReal(vrs))
    s.fmu.exitInitializationMode()
    reads.append(s.fmu.getReal(vrs))
    return np.array(reads)


def steps(s, which, first, last):
    ref, z = sea(which)
    vrs = [s.vr[o] for o in CONTROLLER_OUTPUTS]
    out = []
    for i in range(first, last):
        s.fmu.setReal([s.vr["z_ref"], s.vr["z"]], [ref[i], z[i]])
        s.fmu.doStep(currentCommunicationPoint=i * H, communicationStepSize=H)
        out.append(s.fmu.getReal(vrs))
    return np.array(out)


def run(s, params, which, before=()):
    return np.vstack([initialise(s, params, which, before), steps(s, which, 0, N)])


def fresh_run(controller_dir, controller_md, monkeypatch, params, which):
    """The independent reference: a new instance's run, and the memory it holds at its end."""
    s, heap = instance(controller_dir, controller_md, monkeypatch)
    try:
        return run(s, params, which), heap.size
    finally:
        s.free()


# runs through the tail's kept parts (controller.c, TailNodes and TailOrder: each order slot's
# coefficients kept for its order and window, the nodes for the window): the first VD-SIFLC order
# fractional, so that every slot has a tail to keep
ORDERS = {"memory": 3.0, "alpha1": 0.9, "alpha2": 1.6, "alpha3": 0.37}
TAIL_RUNS = [
    ("three tails", ORDERS, 0),
    ("alpha3 only (a tuning's next candidate: the other two kept)", {**ORDERS, "alpha3": 0.52}, 0),
    ("alpha2 only, alpha3 the last one's", {**ORDERS, "alpha3": 0.52, "alpha2": 1.3}, 1),
    ("alpha3 back to its first order, kept no more", {**ORDERS, "alpha2": 1.3}, 0),
    ("alpha3 an integer order: its direct sum, the others' tails", {**ORDERS, "alpha2": 1.3, "alpha3": 1.0}, 1),
    ("every order an integer: every direct sum", {**ORDERS, "alpha1": 1.0, "alpha2": 2.0, "alpha3": 0.0}, 0),
    ("the orders two runs before again", {**ORDERS, "alpha2": 1.3, "alpha3": 1.0}, 0),
    ("another window, the same orders (the nodes and every order anew)", {**ORDERS, "memory": 4.0}, 1),
    ("a window under the tail's: direct sums", {**ORDERS, "memory": 1.5}, 0),
    ("the window before it again", {**ORDERS, "memory": 4.0}, 0),
    ("SIFLC: alpha2's order in alpha1's slot", {**ORDERS, "memory": 4.0, "mode": 1, "alpha_siflc": 1.6}, 1),
    ("VD-SIFLC again: alpha1's slot held SIFLC's order", {**ORDERS, "memory": 4.0}, 0),
]


@pytest.mark.parametrize("runs", [RUNS, TAIL_RUNS], ids=["buffers", "tail"])
def test_one_instance_through_every_change_gives_a_fresh_instances_bits(controller_dir, controller_md,
                                                                         monkeypatch, defaults, runs):
    s, heap = instance(controller_dir, controller_md, monkeypatch)  # the fresh one's name: the same bytes held
    previous = dict(defaults)
    try:
        for k, (what, change, which) in enumerate(runs):
            params = {**defaults, **change}
            # every other run first refreshes its outputs with the last run's parameters, then its own
            got = run(s, params, which, before=(previous,) if k % 2 else ())
            held = heap.size
            reference, fresh_held = fresh_run(controller_dir, controller_md, monkeypatch, params, which)
            assert np.array_equal(got, reference), what
            assert held == fresh_held, (what, held, fresh_held)  # no buffer of an earlier plan is kept
            s.fmu.terminate()
            s.fmu.reset()
            previous = params
    finally:
        s.free()
    assert heap.live == {}


@pytest.mark.parametrize("failing", [1, 2, 3, 4, 5], ids=lambda n: f"allocation{n}")
def test_a_failed_allocation_leaves_the_instance_as_it_was(controller_dir, controller_md, monkeypatch,
                                                          defaults, failing):
    """The second plan needs five new buffers (a longer history, -z's, three weight blocks): each
    in turn fails; the refresh is refused, the instance holds what it held, and after fmi2Reset it
    runs both plans as a fresh instance does."""
    small, large = {**defaults, "memory": 3.0}, {**defaults, "memory": 5.0, "fd_input": 1, "alpha3": 0.61}
    s, heap = instance(controller_dir, controller_md, monkeypatch, "failing")
    try:
        run(s, small, 0)
        s.fmu.terminate()
        s.fmu.reset()
        held = dict(heap.live)
        s.set(**large)
        s.fmu.setupExperiment(startTime=0.0, stopTime=STOP)
        s.fmu.enterInitializationMode()
        heap.fail_in(failing)
        refused(s, lambda: s.fmu.getReal([s.vr["u"]]), "out of memory for a history of 501 samples")
        assert heap.countdown == 0 and heap.live == held
        s.fmu.reset()
        for params, which in ((small, 1), (large, 0), (small, 0)):
            got = run(s, params, which)
            assert np.array_equal(got, fresh_run(controller_dir, controller_md, monkeypatch, params, which)[0])
            s.fmu.terminate()
            s.fmu.reset()
    finally:
        s.free()
    assert heap.live == {}


def test_a_state_restores_across_a_change_of_sizes(controller_dir, controller_md, monkeypatch, defaults):
    """A state of one plan set into the instance while it runs another (other buffers, reused
    weights in between) goes on as it went on; then the instance runs as a fresh one."""
    first, other = {**defaults, "memory": 3.0, "fd_input": 1}, {**defaults, "memory": 7.0, "mode": 1}
    s, heap = instance(controller_dir, controller_md, monkeypatch, "restored")
    try:
        initialise(s, first, 0)
        steps(s, 0, 0, 350)  # past the 3 s window: the rings have wrapped, the tail is running
        state = s.fmu.getFMUstate()
        reference = steps(s, 0, 350, N)
        s.fmu.terminate()
        s.fmu.reset()
        initialise(s, other, 1)
        steps(s, 1, 0, 120)
        s.fmu.setFMUstate(state)
        assert np.array_equal(steps(s, 0, 350, N), reference)
        s.fmu.freeFMUstate(state)
        for params, which in ((other, 1), (first, 0)):
            s.fmu.terminate()
            s.fmu.reset()
            got = run(s, params, which)
            assert np.array_equal(got, fresh_run(controller_dir, controller_md, monkeypatch, params, which)[0])
    finally:
        s.free()
    assert heap.live == {}


def test_the_depth_loop_reusing_its_instances_gives_a_fresh_loops_bits(fmus):
    """DepthLoop resets its instances between runs and refreshes the controller's outputs in
    initialisation mode; every run is a new loop's, bit for bit (the tuning scenario, 120 s)."""
    from vdsiflc.depth_loop import DepthLoop
    from vdsiflc.paper import pareto_solution
    from vdsiflc.scenario import load_scenario

    scenario, p1 = load_scenario("tuning"), pareto_solution(1)
    runs = [({}, 1), ({"alpha3": 0.41, "k": 2.2}, 1), ({"alpha3": 0.41, "k": 2.2}, 7),
            ({"alpha1": 0.9, "alpha2": 1.2}, 7), ({"mode": 1, "K_s": p1["b"], "alpha_siflc": 0.9}, 1),
            ({"fd_input": 1, "memory": 12.0}, 1), ({"memory": 0.0, "h": 0.02}, 1), ({}, 7)]
    fmu_dir = fmus["vdsiflc_controller"].parent
    with DepthLoop(fmu_dir=fmu_dir) as loop:
        for params, seed in runs:
            got = loop.run(scenario, {**p1, **params}, plant={"seed": seed})
            with DepthLoop(fmu_dir=fmu_dir) as fresh:
                reference = fresh.run(scenario, {**p1, **params}, plant={"seed": seed})
            for name in got.dtype.names:
                assert np.array_equal(got[name], reference[name]), (params, seed, name)
