"""The report's section on the four differences from the paper: per difference its table (the
literal reading, each hypothesis, the paper) with the verdicts computed, what stays unexplained,
and the notes, written here from the numbers each finding computed (Finding.facts) and from the
FMUs' declarations; and the same as data for tables.json."""

from __future__ import annotations

import math

import numpy as np

from cosim.base.document import Bullets, Document, Heading, Paragraph, Table
from vdsiflc.analysis.findings import Finding, fmt, hypothesis_verdict, matches, unexplained
from vdsiflc.declarations import CONTROLLER
from vdsiflc.declarations.plant import A_DSRV
from vdsiflc.tuning.config import DEFAULT_GENS, DEFAULT_POP, load_config

QUICK_TUNING = (12, 4)  # `vdsiflc reproduce --quick`'s NSGA-II run (population, generations)


def _short_period() -> float:
    """The period [s] of the plant's short-period pitch oscillation: its fastest complex pole pair."""
    return 2 * math.pi / float(np.max(np.abs(np.linalg.eigvals(np.array(A_DSRV)).imag)))


def _ratio(theta: float, q: float) -> str:
    return f"{abs(theta) / abs(q):.1f}"


def _notes_a(f: Finding) -> list[str]:
    lit, n = f.literal, f.numbers
    return [f"Every SIFLC-A here has K_s root-found (scipy's brentq) so that its mission ITAE equals VD-SIFLC's "
            f"(e^{f.facts['log_itae_vdsiflc']:.4f}), as section 3.2 sets SIFLC-A up; only the row 'for the paper's q' "
            "does not.",
            f"theta is the integral of q; VD-SIFLC's q peaks {f.facts['q_peak_time']:.2f} s after the step, on the "
            f"short-period oscillation of the plant's pitch ({_short_period():.2f} s period), so theta measures the "
            "width of that first swing. Its ratio to q [deg per rad/s] is the paper's for our SIFLC and not for our "
            f"VD-SIFLC: SIFLC-A {_ratio(lit[1], lit[0])} (order 1) against the paper's "
            f"{_ratio(n[1].paper, n[0].paper)}; VD-SIFLC {_ratio(lit[5], lit[4])} against "
            f"{_ratio(n[5].paper, n[4].paper)}. The plant's pitch dynamics are therefore not what differs; the shape "
            "of VD-SIFLC's first second (its order switching) is.", _theta_readings(f)]


def _span(xs: list[float], digits: int) -> str:
    lo, hi = min(xs), max(xs)
    return f"{lo:.{digits}f}" if round(lo, digits) == round(hi, digits) else f"{lo:.{digits}f} to {hi:.{digits}f}"


def _theta_readings(f: Finding) -> str:
    """What the readings of VD-SIFLC's first second give, group by group, from their numbers."""
    paper = f.numbers[6].paper
    groups = "; ".join(f"{g}: {_span([r['theta_per_q'] for r in rs], 1)} at q {_span([r['q'] for r in rs], 3)}"
                       for g, rs in f.facts["theta_readings"].items())
    readings = [r for rs in f.facts["theta_readings"].values() for r in rs]
    ratio = [matches(f.numbers[6], r["theta_per_q"], f.facts["about"]) for r in readings]
    q = [matches(f.numbers[4], r["q"], f.facts["about"]) for r in readings]
    reach = [r["reading"] for r, a, b in zip(readings, ratio, q, strict=True) if a and not b]
    both = [r["reading"] for r, a, b in zip(readings, ratio, q, strict=True) if a and b]
    rev = {True: "reverses", False: "does not reverse"}
    return (f"VD-SIFLC's theta/q [deg per rad/s] under the readings of its first second, against the paper's "
            f"{paper:.1f} at q {f.numbers[4].paper:.3f}: {groups}. "
            + (f"Those that reach the paper's ratio lose its q ({', '.join(reach)}). " if reach else "")
            + (f"Both together: {', '.join(both)}. " if both else "None gives the ratio and q together. ")
            + f"With the derivative of -z the command {rev[f.facts['reverses_minus_z']]} in its first 2 s (the "
            f"literal reading's {rev[f.facts['reverses_literal']]}), while the paper says orders above 1 reverse "
            "the propeller. What stays open: the shapes of the membership functions and singletons, which the "
            "paper shows only as Figures 3-4 (ours: docs/models.md 2.3); the first second's command runs through "
            "them.")


def _notes_b(f: Finding) -> list[str]:
    n = f.numbers
    return ["Our loop is odd-symmetric: the plant is linear and every part of the controller uses |e|, |x| and "
            "odd fuzzy sets, so an ascent is a dive mirrored. Only something that is not (the sea, a bias, the "
            "metric, the history or the mission itself) can make step 3 differ; the rows test one of each that "
            "the paper's text leaves room for.",
            f"Table 6's step 3 has a pitch rate {n[1].paper:.1%} above its dives' for VD-SIFLC and "
            f"{n[2].paper:.1%} for SIFLC-A: nearly one excess for two controllers whose q differ by a factor "
            "of two. A larger step does that (fitted on VD-SIFLC, the longer ascent gives SIFLC-A "
            f"{f.facts['siflc_a_excess_longer']:.1%}); a current or the memory do not.",
            f"But the same step 3 has a pitch angle {n[3].paper:.1%} above the dives' for VD-SIFLC and only "
            f"{n[4].paper:.1%} for SIFLC-A, which a larger step cannot give: the fitted ascent has "
            f"{f.facts['theta_excess_longer']:.1%} and {f.facts['siflc_a_theta_excess_longer']:.1%}. So it explains "
            "the pitch rates, not the pitch angles. (A row that took each number from whichever of several seas "
            "came nearest the paper is gone: it compared a different run per number, a rule biased toward "
            "passing.)",
            f"SIFLC-A is Table 6's in every row (order 1, K_s = {f.facts['k_a']:.4f}). The literal reading's steps "
            "settle in " + ", ".join(f"{ts:.2f}" for ts in f.facts["settling_times"]) + " s."]


def _calm_alpha3(f: Finding, bound: float) -> str:
    low, own = f.facts["calm_low"], f.facts["calm_own"]
    return (f"On the calm 20 m dive, alpha3 = {bound:g} gives VD-SIFLC q {low['q']:.3f} rad/s and theta "
            f"{low['theta_deg']:.2f} deg (Pareto solution 1's own alpha3: {own['q']:.3f}, {own['theta_deg']:.2f} deg; "
            f"the paper's VD-SIFLC: -0.645, -10.63 deg), with t_s {low['t_s']:.1f} s instead of {own['t_s']:.1f}: "
            f"its pitch-angle peak comes at {low['theta_peak_time']:.2f} s.")


def _notes_c(f: Finding) -> list[str]:
    bound = f.facts["bound"]
    full_l, short_l = CONTROLLER.variable("d_range").start, load_config("paper_L20").fixed["d_range"]
    return [f"alpha3 acts only outside the order selector's window [t_c, t_c + tau], tau = "
            f"{CONTROLLER.variable('tau').start:g} s (section 2.1.2). The pitch-rate extremum comes "
            f"{f.facts['q_peak_time']:.2f} s after the step, inside it, so alpha3 cannot change "
            "|q|_max, while a lower alpha3 lowers t_s and ITAE ('smaller orders will perform better on ITAE', "
            "the paper's own section 2.1.2). A lower bound that betters every solution makes NSGA-II's front "
            "collapse onto it.",
            *(f"{label} has alpha3 in [{min(front):.4f}, {max(front):.4f}], {sum(a <= 2 * bound for a in front)} of "
              f"its {len(front)} solutions at the bound (alpha3 <= {2 * bound:g})."
              for label, front in f.facts["fronts"].items()),
            "The section of the paper that says 'smaller orders will perform better on ITAE' also says that the "
            "settling time falls as the order grows, the trade-off that would keep alpha3 off its bound. On the "
            "fixed orders' calm dives (Figures 5-6): " + "; ".join(f"'{claim}': {verdict}"
                                                                   for claim, verdict in f.facts["order_statements"])
            + ".",
            _calm_alpha3(f, bound),
            f"With the objectives over the whole mission, solution 1's ITAE is e^{f.facts['mission_log_itae']:.4f} "
            f"against Table 5's e^{f.facts['paper_log_itae']:g}: {f.facts['mission_itae_ratio']:.2f} times the "
            f"paper's, {'within' if f.facts['mission_itae_matches'] else 'not within'} {f.facts['about']:.0%} (ITAE "
            "itself is compared, not its logarithm, whose band of the same width would be a factor of 9).",
            f"In a full reproduce the Table 5 run is {DEFAULT_POP} x {DEFAULT_GENS} at L = {full_l:g} m, and a second "
            f"one at L = {short_l:g} m follows; a --quick one has a {QUICK_TUNING[0]} x {QUICK_TUNING[1]} run only, "
            "too short to find the bound."]


def _notes_d(f: Finding) -> list[str]:
    x_e = 100 * CONTROLLER.variable("x_e").start
    return [f"VD-SIFLC and SIFLC-B use the same gain, b, once the step has settled (x <= x_e); they differ in the "
            f"windows only where the internal wave pushes x past x_e = {x_e:g} % and the selector lowers r_c, in "
            "jumps at x_e and x_p (docs/models.md 2.5)."]


def notes(f: Finding) -> list[str]:
    """The computed facts a finding's verdicts rest on, in words."""
    return {"a": _notes_a, "b": _notes_b, "c": _notes_c, "d": _notes_d}[f.key](f)


def finding_data(f: Finding, about: float) -> dict:
    """A Finding as tables.json keeps it: every number and verdict of its table."""
    return {"key": f.key, "title": f.title,
            "numbers": [{"label": n.label, "paper": n.paper, "count": n.count, "log": n.log} for n in f.numbers],
            "literal": f.literal,
            "hypotheses": [{"label": h.label, "why": h.why, "values": h.values, "fitted": h.fitted,
                            "verdict": hypothesis_verdict(f, h.values, about)} for h in f.hypotheses],
            "unexplained": unexplained(f, about), "notes": notes(f), "facts": f.facts}


def shipped(found: list[Finding], about: float) -> str:
    """Which setting ships, and why: stated once here, with the verdicts it rests on computed."""
    whole = [f"{h.label} ({f.key})" for f in found for h in f.hypotheses
             if hypothesis_verdict(f, h.values, about).startswith("explains")]
    return (
        "What ships by default: the literal reading, the first row of every table. SIFLC of order 1 "
        "(alpha_siflc = 1: the signed-distance SIFLC with e and de/dt that section 2.1.1 builds on), scale_tau = 0 "
        "(the selector as its formula reads), current = 0, the settling band 2 % of the step, the ISE of q over "
        "the internal-wave window (Table 7's formula), sigma_w_strong = 5 and noise_psd = 0.01 (docs/models.md "
        "1.2). None of the hypotheses is stated by the paper, and "
        + (f"only {', '.join(whole)} explains its difference whole" if whole else
           "none explains its difference whole: each that matches a number misses or loses another, or was fitted")
        + ", so no default changes. Each is one start value away (alpha_siflc, K_s, k, scale_tau, a1 = a2 = b, "
        "memory, d_range; plant current, noise_psd, sigma_w_strong, seed: `vdsiflc simulate --set`), a scenario "
        "change, or a metric reading (metrics.json has ise_q_blocks beside ise_q; "
        "mission_metrics(..., band_of='final')). docs/paper.md says the same.")


def _whys(f: Finding) -> list[str]:
    """Each hypothesis's reason, once for the readings of a sweep that share it."""
    labels: dict[str, list[str]] = {}
    for h in f.hypotheses:
        labels.setdefault(h.why, []).append(h.label)
    return [f"{'; '.join(names)}: {why}." for why, names in labels.items()]


def section(doc: Document, found: list[Finding], orders: list[list[str]], about: float) -> None:
    """One table per difference: the literal reading (ours before), each hypothesis (ours after),
    the paper; with the verdict computed from them, and what stays unexplained said plainly."""
    doc.add(Heading("The four differences from the paper, tested"), Paragraph(
        "Each table holds the numbers a difference concerns: ours under the literal reading (the default), ours "
        "under each hypothesis, and the paper's, all recomputed from runs of the FMUs on every reproduce. A number "
        f"'matches' within {about:.0%} of the paper's (a count: when equal; a logarithm such as ln ITAE when the "
        f"quantity itself does, |d ln| <= ln {1 + about:g}) and is 'closer' when its gap to the "
        "paper is at most half the literal reading's. A hypothesis 'explains' a difference when every number the "
        "literal reading misses then matches and none it matched is lost; 'partly' when some move to or toward the "
        "paper. A reading marked fitted had one of its values chosen to meet a number of the paper's; it shows "
        "what could explain a difference, and a number only it matches stays unexplained."))
    for f in found:
        rows = [["literal reading (the default)", *(fmt(n, v) for n, v in zip(f.numbers, f.literal, strict=True)), ""]]
        rows += [[h.label, *(fmt(n, v) for n, v in zip(f.numbers, h.values, strict=True)),
                  hypothesis_verdict(f, h.values, about)] for h in f.hypotheses]
        rows.append(["the paper", *(fmt(n, n.paper) for n in f.numbers), ""])
        doc.add(Heading(f"({f.key}) {f.title}", 3), Table(["reading", *(n.label for n in f.numbers), "verdict"], rows),
                Bullets(_whys(f)), Paragraph(" ".join(notes(f))))
        if f.key == "a":
            doc.add(Table(["SIFLC order", "K_s (ITAE = VD-SIFLC's)", "q, step 1 [rad/s]", "theta, step 1 [deg]",
                           "t_s, step 1 [s]"], orders, "SIFLC-A over its fixed order, each with K_s root-found to "
                          "VD-SIFLC's mission ITAE."))
        missing = unexplained(f, about)
        doc.add(Paragraph("Unexplained: " + "; ".join(missing) + "." if missing else
                          "Each number of this difference is matched by some reading that loses no other; the "
                          "verdicts say which."))
    doc.add(Paragraph(shipped(found, about)))
