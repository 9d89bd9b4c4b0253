"""The paper's headline claims (models/paper/tables.toml [claims]) judged against our mission
runs, each with a computed verdict."""

from __future__ import annotations

from vdsiflc.analysis.findings import STRONG_X10


def _percent_span(xs: list[float]) -> str:
    return f"{min(xs):.0%}" if max(xs) - min(xs) < 0.005 else f"{min(xs):.0%}-{max(xs):.0%}"


def ratio_verdict(ratios: list[float], claimed: float, about: float) -> str:
    """'smaller: yes; about 60 %: no (88 %)': whether every ratio is below 1, and whether every
    one lies within `about` (relative) of the claimed value."""
    smaller = all(r < 1 for r in ratios)
    near = all(abs(r - claimed) <= about * claimed for r in ratios)
    return (f"smaller: {'yes' if smaller else 'no'}; about {claimed:.0%}: "
            f"{'yes' if near else 'no'} ({_percent_span(ratios)})")


def parts_verdict(parts: dict[str, tuple[list[float], list[float]]], about: float) -> str:
    """A ratio's parts against the paper's (per step): 'parts within 15% of Table 6: no (VD-SIFLC
    -30%, SIFLC-A -49%)'. A ratio that matches only because its two parts miss alike is two
    misses cancelling, not a match."""
    shown, ok = [], True
    for name, (ours, paper) in parts.items():
        dev = [abs(o) / abs(p) - 1 for o, p in zip(ours, paper, strict=True)]
        ok = ok and all(abs(d) <= about for d in dev)
        lo, hi = (f"{x:+.0%}" if round(100 * x) else "0%" for x in (min(dev), max(dev)))
        shown.append(f"{name} {lo}" if lo == hi else f"{name} {lo} to {hi}")
    return f"parts within {about:.0%} of Table 6: {'yes' if ok else 'no'} ({', '.join(shown)})"


def count_verdict(flags: list[bool], claimed: int) -> str:
    verdict = "yes" if sum(flags) >= claimed else "no"
    return f"{sum(flags)} of {len(flags)}: {verdict} (claimed {claimed} of {len(flags)})"


def claims(data: dict, paper: dict) -> list[list[str]]:
    """The paper's headline claims (tables.toml [claims]) against this run's metrics, each with a
    computed verdict."""
    c, t6, m = paper["claims"], paper["table6"], data["metrics"]

    def ratios(ours: str, base: str, key: str) -> list[float]:
        return [abs(v[key]) / abs(a[key]) for v, a in zip(m[ours]["blocks"], m[base]["blocks"], strict=True)]

    def lower(ours: str, base: str) -> list[bool]:
        return [v["ise"] < b["ise"] for v, b in zip(m[ours]["ise_q"], m[base]["ise_q"], strict=True)]

    paper_q = [abs(a) / abs(b) for a, b in zip(t6["q_extremum_vdsiflc"], t6["q_extremum_siflc_a"], strict=True)]
    paper_th = [abs(a) / abs(b)
                for a, b in zip(t6["theta_extremum_deg_vdsiflc"], t6["theta_extremum_deg_siflc_a"], strict=True)]
    q, th = ratios("vdsiflc", "siflc_a", "q_extremum"), ratios("vdsiflc", "siflc_a", "theta_extremum_deg")

    def parts(key: str) -> str:  # the ratio's two parts, each against Table 6
        return parts_verdict({name: ([b[key] for b in m[run]["blocks"]], t6[f"{key}_{run}"])
                              for name, run in (("VD-SIFLC", "vdsiflc"), ("SIFLC-A", "siflc_a"))}, c["about"])

    n = c["ise_windows_lower"]
    factor = data["real_time_factor"]
    rows = [
        ["pitch-rate extremum, VD-SIFLC / SIFLC-A", f"about {c['q_extremum_ratio']:.0%} (text); "
         f"{_percent_span(paper_q)} (Table 6)", _percent_span(q),
         f"{ratio_verdict(q, c['q_extremum_ratio'], c['about'])}; {parts('q_extremum')}"],
        ["pitch-angle extremum, VD-SIFLC / SIFLC-A", f"about {c['theta_extremum_ratio']:.0%} (text); "
         f"{_percent_span(paper_th)} (Table 6)", _percent_span(th),
         f"{ratio_verdict(th, c['theta_extremum_ratio'], c['about'])}; {parts('theta_extremum_deg')}"],
    ]
    for label, ours, base in (
            ("ISE of q below SIFLC-B's in every window: literal selector, sigma_w_strong = 5", "vdsiflc", "siflc_b"),
            (f"the same, sigma_w_strong = {STRONG_X10:g}", "vdsiflc_strong50", "siflc_b_strong50"),
            ("the same with scale_tau = 1 s, sigma_w_strong = 5", "vdsiflc_lag", "siflc_b"),
            (f"the same with scale_tau = 1 s, sigma_w_strong = {STRONG_X10:g}", "vdsiflc_lag_strong50",
             "siflc_b_strong50")):
        flags = lower(ours, base)
        rows.append([label, f"{n} of {len(flags)} (Table 7)", f"{sum(flags)} of {len(flags)}", count_verdict(flags, n)])
    rows.append(["simulation faster than real time", f"about {c['real_time_factor']:g} x (MATLAB)", f"{factor:.0f} x",
                 f"faster: {'yes' if factor > 1 else 'no'}; about {c['real_time_factor']:g} x: "
                 f"{'yes' if abs(factor - c['real_time_factor']) <= c['about'] * c['real_time_factor'] else 'no'} "
                 f"({factor:.0f} x: compiled FMUs, not MATLAB)"])
    return rows
