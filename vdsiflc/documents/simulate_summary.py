"""What `vdsiflc simulate` prints: the metrics per depth step as a table, next to the paper's
Tables 6-7 for the paper mission and next to the SIFLC-B baseline when it was run."""

from __future__ import annotations

import math


def _fmt(x: float, digits: int = 3) -> str:
    return "inf" if math.isinf(x) else f"{x:.{digits}f}"


def summary(metrics: dict, calm: dict, base: dict | None, base_calm: dict | None, paper: dict | None) -> str:
    """The metrics as a table; the paper's numbers beside them for the paper mission, and the
    SIFLC-B baseline's when it was run."""
    t6 = (paper or {}).get("table6", {})
    t7 = (paper or {}).get("table7", {})
    pick = lambda table, key, i: table[key][i] if i < len(table.get(key, [])) else math.nan
    head = f"{'step':>4} {'t_s':>8} {'t_s calm':>8}" + (f" {'paper':>8}" if paper else "") + \
        f" | {'q_ext':>7}" + (f" {'paper':>7}" if paper else "") + f" | {'theta_ext':>9}" + \
        (f" {'paper':>8}" if paper else "") + \
        (f" || {'SIFLC t_s':>9} {'calm':>7} {'q_ext':>7} {'theta':>7}" if base else "")
    note = (" (ours | paper Table 6, whose baseline is SIFLC-A" + ("; ours is SIFLC-B: K_s = b)" if base else ")")
            if paper else "")
    lines = ["", "Per depth step" + note, head]
    for i, (blk, cb) in enumerate(zip(metrics["blocks"], calm["blocks"], strict=True)):
        line = f"{blk['block']:>4} {_fmt(blk['settling_time'], 2):>8} {_fmt(cb['settling_time'], 2):>8}"
        line += f" {_fmt(pick(t6, 'settling_time_vdsiflc', i), 2):>8}" if paper else ""
        line += f" | {blk['q_extremum']:7.3f}" + (f" {pick(t6, 'q_extremum_vdsiflc', i):7.3f}" if paper else "")
        line += f" | {blk['theta_extremum_deg']:9.2f}" + (f" {pick(t6, 'theta_extremum_deg_vdsiflc', i):8.2f}"
                                                          if paper else "")
        if base:
            bb, bcb = base["blocks"][i], base_calm["blocks"][i]
            line += (f" || {_fmt(bb['settling_time'], 2):>9} {_fmt(bcb['settling_time'], 2):>7} "
                     f"{bb['q_extremum']:7.3f} {bb['theta_extremum_deg']:7.2f}")
        lines.append(line)
    itae_line = f"ITAE: e^{metrics['log_itae']:.4f} ({metrics['itae']:.6g})"
    if paper:
        itae_line += f"; paper VD-SIFLC e^{t6.get('log_itae_vdsiflc', math.nan)}"
    if base:
        itae_line += f"; SIFLC-B e^{base['log_itae']:.4f}"
    lines.append(itae_line)
    if metrics["ise_q"]:
        lines.append("ISE of q per internal-wave window: VD-SIFLC" + (", SIFLC-B" if base else "") +
                     (" | paper Table 7: VD-SIFLC, SIFLC-B" if paper else ""))
        for i, w in enumerate(metrics["ise_q"]):
            line = f"  [{w['window'][0]:6.0f}, {w['window'][1]:6.0f}] s: {w['ise']:.4f}"
            line += f" {base['ise_q'][i]['ise']:.4f}" if base else ""
            line += f" | {pick(t7, 'ise_q_vdsiflc', i)} {pick(t7, 'ise_q_siflc_b', i)}" if paper else ""
            lines.append(line)
        if paper:
            lines.append("  (docs/models.md 1.2: the paper's ISE needs an internal wave ~10x stronger than its stated "
                         "sigma_w = 5)")
    return "\n".join(lines)
