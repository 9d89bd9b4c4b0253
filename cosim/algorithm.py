"""Co-simulation algorithms: in which order the components step, and which value of a
connection's source each target reads at a communication point (libcosim's fixed-step
algorithm, Gauss-Seidel and Jacobi)."""

from __future__ import annotations

from cosim.system import System

GAUSS_SEIDEL, JACOBI = "gauss-seidel", "jacobi"


class Algorithm:
    """A fixed-step algorithm over components stepped in `order`."""

    name: str

    def __init__(self, order: list[str]):
        self.order = list(order)
        self.position = {n: k for k, n in enumerate(self.order)}

    def fresh(self, source: str, target: str) -> bool:
        """True if `target`, stepping from t, reads `source`'s output at t + h (computed earlier in
        the same communication step); False if it reads the output at t."""
        raise NotImplementedError


class GaussSeidel(Algorithm):
    """Each component steps with the newest outputs: those of the components stepped before it."""

    name = GAUSS_SEIDEL

    def fresh(self, source: str, target: str) -> bool:
        return self.position[source] < self.position[target]


class Jacobi(Algorithm):
    """Every component steps with the outputs of the previous communication point."""

    name = JACOBI

    def fresh(self, source: str, target: str) -> bool:
        return False


ALGORITHMS = {GAUSS_SEIDEL: GaussSeidel, JACOBI: Jacobi}


def derive_order(system: System) -> list[str]:
    """Gauss-Seidel order: a component whose connected output (one that feeds another component)
    depends directly on an input (direct feedthrough, from the ModelStructure) is stepped after
    the component that feeds that input; otherwise the order of the system description is kept.
    An output that feeds nothing orders nothing."""
    names = list(system.components)
    after: dict[str, set[str]] = {n: set() for n in names}
    feeding = {c.source for c in system.connections}
    for c in system.connections:
        md = system.components[c.target[0]].model_description
        feedthrough = False
        for unknown in md.outputs:
            if (c.target[0], unknown.variable.name) not in feeding:
                continue
            deps = unknown.dependencies
            if deps is None or any(d.name == c.target[1] for d in deps):
                feedthrough = True
        if feedthrough and c.source[0] != c.target[0]:
            after[c.target[0]].add(c.source[0])
    order: list[str] = []
    while len(order) < len(names):
        ready = [n for n in names if n not in order and after[n] <= set(order)]
        if not ready:  # an algebraic loop: break it at the first remaining component
            ready = [n for n in names if n not in order]
        order.append(ready[0])
    return order
