"""Signal temporal logic for cosim verify (kind = "stl"): a parser, the quantitative semantics
(robustness, Donzé & Maler) in discrete time over a run's samples as rtamt's discrete-time offline
monitor computes it (tests/test_stl.py holds them together), the verdict: the robustness at the start.

    formula     := disjunction ['implies' disjunction]
    disjunction := conjunction {'or' conjunction}
    conjunction := until {'and' until}
    until       := unary ['until' [interval] unary]
    unary       := 'not' unary | ('always' | 'eventually') [interval] unary | comparison
    comparison  := sum [('<' | '<=' | '>' | '>=') sum]
    sum         := product {('+' | '-') product}
    product     := sign {'*' sign}
    sign        := '-' sign | number | name | 'abs' '(' sum ')' | '(' formula ')'
    interval    := '[' seconds (',' | ':') seconds ']'

At sample i, with bounds in samples (round(seconds / step)): l <= r (or <): r - l, l >= r (or >):
l - r; not: -; and, or: min, max; p implies q: max(-p, q); always[a,b] p: the least p over
i+a..i+b, eventually: the greatest, cut at the trace's last sample (+inf, -inf when nothing is
left); p until[a,b] q: the greatest over m in a..b of min(q at i+m, the least p over i..i+m-1)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from functools import lru_cache, reduce

import numpy as np

from cosim.verify.verdicts import SATISFIED, UNDECIDED, VIOLATED, Run, Verdict, Violation, shown

KEYWORDS = {"always", "eventually", "until", "and", "or", "not", "implies", "abs"}
COMPARISONS = ("<=", ">=", "<", ">")
ARITHMETIC = {"neg": np.negative, "abs": np.abs, "+": np.add, "-": np.subtract, "*": np.multiply}
MAX_DEPTH = 40  # parentheses and operators nested: a formula is a line, not a program
SPACE = re.compile(r"\s*")
TOKEN = re.compile(r"""(?:(?P<number>(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)
    |(?P<name>(?:delivered:)?[A-Za-z_][A-Za-z0-9_.]*)|(?P<quoted>`[^`]*`|"[^"]*")
    |(?P<op><=|>=|[<>()\[\],:+\-*]))""", re.X)


class StlError(ValueError):
    """A formula that cannot be read; `problems`: each 'formula: at N: why' (N: characters from 1)."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("; ".join(problems))


@dataclass(frozen=True)
class Node:
    op: str  # num, name, neg, abs, + - *, a comparison, not, and, or, implies, always, eventually, until
    args: tuple = ()
    value: object = None  # a number's value, a signal's name
    bounds: tuple[float, float] | None = None  # seconds (always, eventually, until); None: unbounded
    formula: bool = False  # a formula (robustness), not a term (a value)
    at: int = 1  # where it starts in the text
    depth: int = 1


@dataclass(frozen=True)
class Formula:
    text: str
    root: Node

    def signals(self) -> list[str]:
        """The names it reads, in the order written."""
        return list(dict.fromkeys(_names(self.root)))


def _names(node: Node) -> list[str]:
    return [node.value] if node.op == "name" else [name for a in node.args for name in _names(a)]


def _tokens(text: str) -> list[tuple[str, object, int]]:
    """(kind, value, position from 1): number, name, op or kw (a keyword); then ('end', '', n + 1)."""
    out, i = [], 0
    while (i := SPACE.match(text, i).end()) < len(text):
        m, c = TOKEN.match(text, i), text[i]
        if m is None:
            hint = (": the comparisons are <, <=, > and >=" if c == "=" else ": a quoted name is not closed"
                    if c in "`\"" else ": a name with other characters is quoted, `name` or \"name\"")
            raise StlError([f"formula: at {i + 1}: unexpected {c!r}{hint}"])
        kind, word = m.lastgroup, m.group(m.lastgroup)
        if kind == "number" and not math.isfinite(float(word)):
            raise StlError([f"formula: at {i + 1}: {word} is not a finite number"])
        if kind == "quoted" and len(word) == 2:
            raise StlError([f"formula: at {i + 1}: an empty name"])
        value = float(word) if kind == "number" else word[1:-1] if kind == "quoted" else word
        kind = "kw" if kind == "name" and word in KEYWORDS else "name" if kind == "quoted" else kind
        out.append((kind, value, i + 1))
        i = m.end()
    return out + [("end", "", len(text) + 1)]


class _Parser:
    """Recursive descent, a method per rule of the grammar; each operand's kind (formula or term)
    checked where it is used."""

    def __init__(self, text: str):
        self.tokens, self.k, self.nested = _tokens(text), 0, 0
        self.problems: list[str] = []  # what does not stop the reading (a bound out of order)

    def peek(self, *words) -> bool:
        kind, value, _ = self.tokens[self.k]
        return kind in ("op", "kw") and value in words

    def take(self):
        self.k += 1
        return self.tokens[self.k - 1]

    def fail(self, why: str, at: int | None = None):
        kind, value, pos = self.tokens[self.k]
        found = "the end of the formula" if kind == "end" else f"{value:g}" if kind == "number" else repr(value)
        raise StlError([*self.problems, f"formula: at {at or pos}: {why}" + ("" if at else f", found {found}")])

    def expect(self, word: str, why: str = ""):
        return self.take() if self.peek(word) else self.fail(f"expected {word!r}{why}")

    def node(self, op: str, args: tuple, formula: bool, at: int, **more) -> Node:
        depth = 1 + max(a.depth for a in args)
        if depth > MAX_DEPTH:
            self.fail(f"the formula nests more than {MAX_DEPTH} operations deep", at)
        return Node(op, args, formula=formula, at=args[0].at if op not in ("not", "always", "eventually", "neg",
                                                                              "abs") else at, depth=depth, **more)

    def must(self, node: Node, formula: bool, where: str) -> Node:
        if node.formula != formula:
            self.fail(f"{where} takes a {'formula (a comparison such as x <= 1)' if formula else 'term (a value)'}"
                      f", not a {'formula' if node.formula else 'term'}", node.at)
        return node

    def formula(self) -> Node:
        left = self.binary("or", self.conjunction)
        if not self.peek("implies"):
            return left
        at = self.take()[2]
        right = self.must(self.binary("or", self.conjunction), True, "'implies'")
        if self.peek("implies"):
            self.fail("write (p implies q) implies r or p implies (q implies r)")
        return self.node("implies", (self.must(left, True, "'implies'"), right), True, at)

    def conjunction(self) -> Node:
        return self.binary("and", self.until)

    def binary(self, word: str, operand) -> Node:
        items = [operand()]
        while self.peek(word):
            at = self.take()[2]
            items.append(self.must(operand(), True, repr(word)))
        return items[0] if len(items) == 1 else self.node(word, tuple(self.must(a, True, repr(word)) for a in items),
                                                          True, at)

    def until(self) -> Node:
        left = self.unary()
        if not self.peek("until"):
            return left
        at = self.take()[2]
        bounds = self.interval() if self.peek("[") else None
        right = self.must(self.unary(), True, "'until'")
        if self.peek("until"):
            self.fail("write (p until q) until r or p until (q until r)")
        return self.node("until", (self.must(left, True, "'until'"), right), True, at, bounds=bounds)

    def unary(self) -> Node:
        if not self.peek("not", "always", "eventually"):
            return self.comparison()
        _, word, at = self.take()
        bounds = self.interval() if word != "not" and self.peek("[") else None
        body = self.must(self.nest(self.unary, at), True, repr(word))
        return self.node(word, (body,), True, at, bounds=bounds)

    def interval(self) -> tuple[float, float]:
        at = self.take()[2]
        a = self.seconds()
        self.take() if self.peek(",", ":") else self.fail("expected ',' between the bounds")
        b = self.seconds()
        self.expect("]", f" to close the '[' at {at}")
        if a is not None and b is not None and b < a:
            self.problems.append(f"formula: at {at}: [{a:g}, {b:g}]: the upper bound is below the lower")
        return (a or 0.0, b or 0.0)

    def seconds(self) -> float | None:
        minus = self.take()[2] if self.peek("-") else None
        _, value, _ = self.take() if self.tokens[self.k][0] == "number" else self.fail("expected a bound in seconds")
        if minus is not None and value != 0:
            self.problems.append(f"formula: at {minus}: the bound -{value:g} is negative")
            return None
        return value

    def comparison(self) -> Node:
        left = self.chain(("+", "-"), self.product)
        if not self.peek(*COMPARISONS):
            return left
        _, op, at = self.take()
        right = self.must(self.chain(("+", "-"), self.product), False, repr(op))
        if self.peek(*COMPARISONS):
            self.fail("a comparison cannot be compared again (write a < b and b < c)")
        return self.node(op, (self.must(left, False, repr(op)), right), True, at)

    def product(self) -> Node:
        return self.chain(("*",), self.sign)

    def chain(self, ops: tuple[str, ...], operand) -> Node:
        left = operand()
        while self.peek(*ops):
            _, op, at = self.take()
            right = self.must(operand(), False, repr(op))
            left = self.node(op, (self.must(left, False, repr(op)), right), False, at)
        return left

    def nest(self, rule, at: int) -> Node:
        self.nested += 1
        if self.nested > MAX_DEPTH:
            self.fail(f"nested more than {MAX_DEPTH} deep", at)
        node = rule()
        self.nested -= 1
        return node

    def sign(self) -> Node:
        kind, value, at = self.take()
        if kind in ("number", "name"):
            if kind == "name" and self.peek("[") and self.tokens[self.k][2] == at + len(value):
                self.fail("a name with other characters is quoted, `name` or \"name\"")
            return Node("num" if kind == "number" else "name", value=value, at=at)
        if value == "-":
            inner = self.must(self.nest(self.sign, at), False, "'-' (for a formula: not)")
            return self.node("neg", (inner,), False, at)
        if value in ("abs", "("):
            opened = self.expect("(")[2] if value == "abs" else at
            inner = self.nest(self.formula, at)
            self.expect(")", f" to close the '(' at {opened}")
            return self.node("abs", (self.must(inner, False, "abs"),), False, at) if value == "abs" else \
                replace(inner, at=at)
        self.k -= 1
        self.fail("expected a name, a number, abs(...), '-' or '('")


@lru_cache(maxsize=256)
def parse(text: str) -> Formula:
    """The formula in text; StlError listing its problems."""
    p = _Parser(text)
    root = p.formula()
    if p.tokens[p.k][0] != "end":
        p.fail("expected the end of the formula (an operator is missing?)")
    p.must(root, True, "a requirement")
    if p.problems:
        raise StlError(p.problems)
    return Formula(text, root)


def problems(text: str) -> list[str]:
    try:
        parse(text)
    except StlError as exc:
        return exc.problems
    return []


def horizon(node: Node, step: float) -> float:
    """How many samples past its own the robustness at a sample reads (inf: to the trace's end)."""
    below = [horizon(a, step) for a in node.args if a.formula]
    if node.op in ("always", "eventually", "until"):
        if node.bounds is None:
            return math.inf
        b = round(node.bounds[1] / step)
        if node.op == "until":  # q up to i+b, p up to i+b-1 (none at all when b = 0)
            return below[1] if b == 0 else max(b + below[1], b - 1 + below[0])
        return b + below[0]
    return max(below, default=0)


@dataclass(frozen=True)
class _Trace:
    values: dict  # signal -> its first `known` samples
    known: int
    n: int  # the trace's length: samples past `known` were never reached
    step: float

    def samples(self, bounds: tuple[float, float]) -> tuple[int, int]:
        return round(bounds[0] / self.step), round(bounds[1] / self.step)


def robustness(formula: Formula, values: dict, step: float, length: int | None = None, side: int = 1,
               known: int | None = None) -> np.ndarray:
    """The robustness at every sample of a trace: values holds each signal's first `known` samples
    (default: all). A longer `length`: the trace goes on with samples never reached, and the result
    is the greatest robustness any values there could give (side = 1), or the least (side = -1)."""
    if known is None:
        known = len(next(iter(values.values()))) if values else 1
    trace = _Trace({k: np.asarray(v, dtype=float) for k, v in values.items()}, known, max(length or 0, known), step)
    return _rob(formula.root, trace, side)


def _term(node: Node, trace: _Trace):
    if node.op == "num":
        return node.value
    if node.op == "name":
        return trace.values[node.value]
    return ARITHMETIC[node.op](*(_term(a, trace) for a in node.args))


def _rob(node: Node, trace: _Trace, side: int) -> np.ndarray:
    op = node.op
    if op in COMPARISONS:
        left, right = (_term(a, trace) for a in node.args)
        v = np.broadcast_to(right - left if op[0] == "<" else left - right, (trace.known,)).astype(float)
        return np.concatenate([v, np.full(trace.n - trace.known, side * math.inf)]) if trace.n > trace.known else v
    if op == "not":
        return -_rob(node.args[0], trace, -side)
    if op in ("and", "or"):
        return reduce(np.minimum if op == "and" else np.maximum, (_rob(a, trace, side) for a in node.args))
    if op == "implies":
        return np.maximum(-_rob(node.args[0], trace, -side), _rob(node.args[1], trace, side))
    if op == "until":
        p, q = (_rob(a, trace, side) for a in node.args)
        return _until(p, q, None if node.bounds is None else trace.samples(node.bounds))
    x = _rob(node.args[0], trace, side)
    fn = np.minimum if op == "always" else np.maximum
    if node.bounds is None:
        return fn.accumulate(x[::-1])[::-1]
    return _window(x, *trace.samples(node.bounds), fn)


def _window(x: np.ndarray, a: int, b: int, fn) -> np.ndarray:
    """fn (np.minimum, np.maximum) over x[i+a .. i+b] for each i, cut at the end (its identity,
    +inf or -inf, where nothing is left): van Herk / Gil-Werman, O(n) whatever b - a."""
    fill = math.inf if fn is np.minimum else -math.inf
    n = len(x)
    if a >= n:
        return np.full(n, fill)
    w = min(b, n - 1) - a + 1
    # n windows of w in n + w - 1 samples, then to whole blocks of w
    blocks = np.concatenate([x[a:], np.full(a + w - 1 + (-(n + w - 1) % w), fill)]).reshape(-1, w)
    ahead = fn.accumulate(blocks, axis=1).ravel()  # from each block's start to the sample
    behind = fn.accumulate(blocks[:, ::-1], axis=1)[:, ::-1].ravel()  # from the sample to its block's end
    return fn(behind[:n], ahead[w - 1:w - 1 + n])


def _until(p: np.ndarray, q: np.ndarray, bounds: tuple[int, int] | None) -> np.ndarray:
    """p until q: unbounded, u_i = max(q_i, min(p_i, u_i+1)) (u_n = -inf), a scan of the maps
    x -> max(c, min(d, x)) by doubling (log2 n passes); bounded [a, b]: min(least p over
    i..i+a-1, w at i+a), w = min(eventually[0,b-a] q, p until q) (Donzé, Ferrère, Maler 2013)."""
    c, d = q.copy(), p.copy()
    n, width = len(q), 1
    while width < n:  # (c, d) at i: the maps i .. i+2*width-1 composed
        c[:-width] = np.maximum(c[:-width], np.minimum(d[:-width], c[width:]))
        d[:-width] = np.minimum(d[:-width], d[width:])
        width *= 2
    if bounds is None:
        return c
    a, b = bounds
    out = np.full(n, -math.inf)
    if a < n:
        out[:n - a] = np.minimum(_window(q, 0, b - a, np.maximum), c)[a:]
        if a > 0:
            out[:n - a] = np.minimum(out[:n - a], _window(p, 0, a - 1, np.minimum)[:n - a])
    return out


def verdict(formula: Formula, run: Run, t0: float, t1: float) -> Verdict:
    """The formula's verdict on the run: the trace is the samples of [t0, t1], its robustness at
    the first is the margin (>= 0: satisfied). A run that stopped on an error before the samples
    the formula reads: violated if no values there could lift it to 0 (margin: the most it can
    be), else undecided; a NaN or an infinity in what it reads breaks it (margin -inf)."""
    rows = run.span(t0, t1)
    if len(run.t) < 2 or not rows.size:
        return Verdict(UNDECIDED, None, None, "the formula: not reached (the run stopped before)")
    step = float(run.t[-1] - run.t[0]) / (len(run.t) - 1)
    first = float(run.t[rows[0]])
    full = len(rows) if run.error is None else math.floor((t1 - first + run.tol) / step) + 1
    need = int(min(horizon(formula.root, step) + 1, full))
    used = rows[:need]
    values = {name: np.asarray(run.signal(name)[used], dtype=float) for name in formula.signals()}
    bad = [(float(run.t[used[k]]), n, v[k]) for n, v in values.items() for k in np.flatnonzero(~np.isfinite(v))[:1]]
    if bad:
        at, name, x = min(bad)
        return Verdict(VIOLATED, Violation(at, float(x)), -math.inf, f"{name} is {x} at t = {shown(at)} s")
    trace = _Trace(values, len(used), need, step)
    rho = float(_rob(formula.root, trace, 1)[0])
    if math.isnan(rho):
        return Verdict(VIOLATED, Violation(first, math.nan), -math.inf, "the robustness is not a number (an overflow)")
    if len(used) < need and rho >= 0:
        return Verdict(UNDECIDED, None, rho, f"the run stopped at t = {shown(run.reached)} s, the formula reads to "
                       f"t = {shown(first + (need - 1) * step)} s: robustness at most {shown(rho)}")
    if rho >= 0:
        vacuous = " (vacuous: its windows lie past the trace's end)" if rho == math.inf else ""
        return Verdict(SATISFIED, None, rho, f"robustness {shown(rho)}{vacuous}")
    time_of = lambda k: float(run.t[used[k]]) if k < len(used) else first + k * step
    at, value, note = first, rho, f" at t = {shown(first)} s"
    if formula.root.op == "always":  # the first sample of its window where its body is negative
        body = _rob(formula.root.args[0], trace, 1)
        a, b = (0, need - 1) if formula.root.bounds is None else trace.samples(formula.root.bounds)
        k = a + int(np.flatnonzero(body[a:b + 1] < 0)[0])
        at, value = time_of(k), float(body[k])
        note = f"; the body of always is {shown(value)} at t = {shown(at)} s"
    stopped = f" (at most: the run stopped at t = {shown(run.reached)} s)" if len(used) < need else ""
    return Verdict(VIOLATED, Violation(at, value, 0.0), rho, f"robustness {shown(rho)}{stopped}{note}")
