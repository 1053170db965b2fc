"""The sweep's page (``pareto.html``): one HTML file, no script, no external
resource: the counts, the Pareto front of peak force against workspace share
as an inline SVG (every design that solves its motions a dot, the front a
line, designs that break a limit hollow), and the front's designs as a
table with their parameters.
"""

from __future__ import annotations

import html
import math
from typing import Any, Sequence

from ..csvio import format_f64
from .config import PARAMETERS
from .table import Table

W, H = 760, 460
LEFT, RIGHT, TOP, BOTTOM = 70, 20, 20, 50


def _ticks(lo: float, hi: float, n: int = 6) -> list[float]:
    if not hi > lo:
        hi = lo + 1.0
    raw = (hi - lo) / n
    mag = 10 ** math.floor(math.log10(raw))
    step = min((s * mag for s in (1, 2, 5, 10) if s * mag >= raw), default=raw)
    first = math.ceil(lo / step) * step
    return [first + k * step for k in range(int((hi - first) / step + 1e-9) + 1)]


def _num(v: float) -> str:
    return f"{v:.4g}"


def scatter(xs: Sequence[float], ys: Sequence[float], front: Sequence[bool], ok: Sequence[bool],
            labels: Sequence[str], x_label: str, y_label: str) -> str:
    """An SVG scatter plot of (x, y) with the front drawn as a step line."""
    pts = [(x, y) for x, y in zip(xs, ys) if math.isfinite(x) and math.isfinite(y)]
    x0, x1 = (min(p[0] for p in pts), max(p[0] for p in pts)) if pts else (0.0, 1.0)
    y0, y1 = (min(p[1] for p in pts), max(p[1] for p in pts)) if pts else (0.0, 1.0)
    padx = (x1 - x0) * 0.05 or max(abs(x0) * 0.05, 1e-9)
    pady = (y1 - y0) * 0.05 or max(abs(y0) * 0.05, 1e-9)
    x0, x1, y0, y1 = x0 - padx, x1 + padx, y0 - pady, y1 + pady

    def px(x: float) -> float:
        return LEFT + (x - x0) / (x1 - x0) * (W - LEFT - RIGHT)

    def py(y: float) -> float:
        return H - BOTTOM - (y - y0) / (y1 - y0) * (H - TOP - BOTTOM)

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" '
           f'role="img" aria-label="{html.escape(y_label)} against {html.escape(x_label)}">',
           f'<rect x="{LEFT}" y="{TOP}" width="{W - LEFT - RIGHT}" height="{H - TOP - BOTTOM}" '
           'fill="#fafafa" stroke="#999"/>']
    for t in _ticks(x0, x1):
        out.append(f'<line x1="{px(t):.1f}" y1="{TOP}" x2="{px(t):.1f}" y2="{H - BOTTOM}" stroke="#e4e4e4"/>'
                   f'<text x="{px(t):.1f}" y="{H - BOTTOM + 16}" text-anchor="middle" font-size="12">{_num(t)}</text>')
    for t in _ticks(y0, y1):
        out.append(f'<line x1="{LEFT}" y1="{py(t):.1f}" x2="{W - RIGHT}" y2="{py(t):.1f}" stroke="#e4e4e4"/>'
                   f'<text x="{LEFT - 6}" y="{py(t) + 4:.1f}" text-anchor="end" font-size="12">{_num(t)}</text>')
    out.append(f'<text x="{(LEFT + W - RIGHT) / 2}" y="{H - 10}" text-anchor="middle" font-size="13">'
               f'{html.escape(x_label)}</text>')
    out.append(f'<text transform="translate(16 {(TOP + H - BOTTOM) / 2}) rotate(-90)" text-anchor="middle" '
               f'font-size="13">{html.escape(y_label)}</text>')
    line = sorted((x, y) for x, y, f in zip(xs, ys, front) if f)
    if line:
        path = [f"M{px(line[0][0]):.1f},{py(line[0][1]):.1f}"]
        for (xa, ya), (xb, yb) in zip(line, line[1:]):
            path.append(f"L{px(xb):.1f},{py(ya):.1f}L{px(xb):.1f},{py(yb):.1f}")
        out.append(f'<path d="{"".join(path)}" fill="none" stroke="#1f5fbf" stroke-width="1.5"/>')
    for x, y, f, good, label in zip(xs, ys, front, ok, labels):
        if not (math.isfinite(x) and math.isfinite(y)):
            continue
        colour = "#1f5fbf" if f else "#888"
        fill = colour if good else "none"
        r = 4 if f else 2.5
        out.append(f'<circle cx="{px(x):.1f}" cy="{py(y):.1f}" r="{r}" fill="{fill}" stroke="{colour}">'
                   f'<title>{html.escape(label)}</title></circle>')
    out.append("</svg>")
    return "\n".join(out)


def _cell(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return _num(v) if math.isfinite(v) else format_f64(v)
    return html.escape(str(v))


def write(table: Table, out_path: str, run_note: str = "") -> None:
    """Writes the page of a finished table."""
    c = table.columns
    cfg = table.cfg
    params = [k for k, _ in cfg.axes]
    n = cfg.designs
    valid = sum(c["valid"])
    solved = sum(1 for v, f in zip(c["valid"], c["failed"]) if v and f == 0)
    limits_ok = sum(c["limits_ok"])
    front = [i for i in range(n) if c["pareto"][i]]
    front.sort(key=lambda i: c["peak_tau"][i])
    eligible = [v and f == 0 for v, f in zip(c["valid"], c["failed"])]
    xs = [c["peak_tau"][i] if eligible[i] else math.nan for i in range(n)]
    ys = [100.0 * c["workspace_share"][i] if eligible[i] else math.nan for i in range(n)]
    labels = [f"design {i}: " + ", ".join(f"{k} = {_num(c[k][i])}" for k in params)
              + f"; peak |tau| {_num(c['peak_tau'][i])} N, workspace {_num(100 * c['workspace_share'][i])} %"
              for i in range(n)]
    svg = scatter(xs, ys, c["pareto"], c["limits_ok"], labels, "peak |tau_i| over the motions (N)",
                  "reachable share of the workspace grid (%)")
    head = ["design", *params, "peak |tau| (N)", "workspace (%)", "peak |d'| (m/s)", "stroke used",
            "worst condition", "limits hold"]
    rows = []
    for i in front:
        cells = [str(i), *(_cell(c[k][i]) for k in params), _cell(c["peak_tau"][i]),
                 _cell(100 * c["workspace_share"][i]), _cell(c["peak_speed"][i]), _cell(c["stroke_used"][i]),
                 _cell(c["worst_condition"][i]), _cell(c["limits_ok"][i])]
        rows.append("<tr>" + "".join(f"<td>{x}</td>" for x in cells) + "</tr>")
    units = ", ".join(f"{k} ({PARAMETERS[k]})" for k in params)
    motions = ", ".join(m.name for m in cfg.motions)
    g = cfg.workspace
    page = f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>sgp sweep: {html.escape(cfg.origin)}</title>
<style>
body {{ font-family: sans-serif; margin: 1.5em; max-width: 1200px; color: #222; }}
table {{ border-collapse: collapse; font-size: 13px; }}
td, th {{ border: 1px solid #ccc; padding: 2px 6px; text-align: right; }}
th {{ background: #eee; }}
figure {{ margin: 1em 0; }}
.note {{ color: #555; font-size: 13px; }}
</style>
</head>
<body>
<h1>Design sweep: {html.escape(cfg.origin)}</h1>
<p>Base platform <b>{html.escape(cfg.base)}</b>; {n} designs over {html.escape(units)};
motions {html.escape(motions)}; workspace grid of {g.points} poses at rest.
{valid} valid, {solved} solve every motion sample, {limits_ok} within every limit;
{len(front)} on the Pareto front.</p>
<figure>
<svg-placeholder/>
<figcaption class="note">Each dot a design that solves every motion sample (hollow: it breaks a design
limit); blue: the Pareto front of low peak force and high workspace share. Hover a dot for its parameters.</figcaption>
</figure>
<h2>The Pareto front</h2>
<table>
<tr>{"".join(f"<th>{html.escape(h)}</th>" for h in head)}</tr>
{chr(10).join(rows)}
</table>
<p class="note">{html.escape(run_note)} The whole table: designs.csv, designs.parquet (docs/sweep.md).</p>
</body>
</html>
"""
    with open(out_path, "w", encoding="utf-8") as f:
        f.write(page.replace("<svg-placeholder/>", svg))


__all__ = ["scatter", "write"]
