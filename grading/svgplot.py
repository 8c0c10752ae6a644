"""Line charts written straight to SVG, for the feedback page.

Why not matplotlib here: a feedback page has one figure per visible case, and matplotlib's drawing (tick
objects, text layout) took about 150 ms a figure, a second per page — two thirds of grading a Python
submission (``pbm bench --only grading_throughput``).  These charts need only lines, a linear or log
axis, labels and a legend, so they are written as SVG elements directly (about 1 ms a figure).  The tick
positions still come from matplotlib's locators (:class:`~matplotlib.ticker.MaxNLocator`, pure
arithmetic); the HTML report (:mod:`reports.plots`) still draws with matplotlib.

Non-finite samples leave gaps (a NaN in a student's answer breaks the line there); a log axis leaves out
samples that are not positive.  Coordinates are clipped far outside the panel, so a diverging series
cannot write absurd numbers into the page.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from html import escape

import numpy as np

#: the colours of matplotlib's default cycle (C0, C1, …), so the page looks like the report
CYCLE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")
DASHES = {"--": "5,3", ":": "1.2,2.4", "-": None, None: None}
FONT = 8.5  # px (the page scales the SVG to its width)
MAX_POINTS = 2000  # a longer series is thinned to this many points (every k-th sample, the last one kept)


def color(c: str) -> str:
    """``"C3"`` → the cycle's fourth colour; anything else as given."""
    if len(c) == 2 and c[0] == "C" and c[1].isdigit():
        return CYCLE[int(c[1]) % len(CYCLE)]
    return c


@dataclass
class Line:
    """A series ``y(x)``, or with ``x`` None a horizontal line at ``y`` (``at="h"``) or a vertical one at
    ``y`` (``at="v"``)."""

    y: np.ndarray | float
    x: np.ndarray | None = None
    color: str = "C0"
    width: float = 1.0
    style: str | None = "-"  # "-", "--" or ":"
    alpha: float = 1.0
    label: str | None = None
    at: str = ""  # "" (a series), "h" or "v"


@dataclass
class Panel:
    xlabel: str = ""
    ylabel: str = ""
    log_y: bool = False
    lines: list[Line] = field(default_factory=list)
    legend_size: float = 7.5


def _finite(a: np.ndarray, log: bool) -> np.ndarray:
    ok = np.isfinite(a)
    return ok & (a > 0) if log else ok


def _limits(values: list[np.ndarray], log: bool) -> tuple[float, float]:
    """The axis range: the data's with 5 % margins (in log10 units on a log axis)."""
    pts = [v[_finite(v, log)] for v in values]
    pts = [p for p in pts if p.size]
    if not pts:
        return 0.0, 1.0
    lo, hi = min(float(p.min()) for p in pts), max(float(p.max()) for p in pts)
    if log:
        lo, hi = math.log10(lo), math.log10(hi)
    if hi - lo <= 1e-300 or not math.isfinite(hi - lo):
        pad = abs(lo) * 0.05 if lo and math.isfinite(lo) else 1.0
        return lo - pad, hi + pad
    m = 0.05 * (hi - lo)
    return lo - m, hi + m


def _ticks(lo: float, hi: float, log: bool) -> list[tuple[float, str]]:
    """(position in axis units, label) of the major ticks inside [lo, hi]."""
    from matplotlib.ticker import MaxNLocator

    if log:
        first, last = math.ceil(lo), math.floor(hi)
        if last < first:  # less than a decade: label the range's ends instead
            return [(lo, _num(10 ** lo)), (hi, _num(10 ** hi))]
        step = max(1, math.ceil((last - first + 1) / 6))
        return [(float(k), f"10<tspan dy='-3.5' font-size='{FONT - 2:g}'>{_minus(str(k))}</tspan>")
                for k in range(first, last + 1, step)]
    vals = MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
    vals = [v for v in vals if lo - 1e-9 * (hi - lo) <= v <= hi + 1e-9 * (hi - lo)]
    step = vals[1] - vals[0] if len(vals) > 1 else 1.0
    return [(v, _label(v, step)) for v in vals]


def _minus(s: str) -> str:
    return s.replace("-", "−")


def _num(v: float) -> str:
    return _minus(f"{v:.3g}")


def _label(v: float, step: float) -> str:
    """A tick label with as many decimals as the step needs (0.25 → 2), plain up to 10⁵."""
    if v == 0 or abs(step) < 1e-300:
        return "0"
    big = max(abs(v), abs(step))
    if big >= 1e5 or big < 1e-3:
        return _num(v)
    decimals = max(0, -math.floor(math.log10(abs(step)) + 1e-9))
    scaled = abs(step) * 10 ** decimals
    decimals += abs(scaled - round(scaled)) > 1e-6 * scaled  # a step of 0.25 needs two decimals, not one
    text = f"{v:.{decimals}f}"
    if abs(float(text)) == 0:
        text = "0"
    return _minus(text)


def _thin(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if x.size <= MAX_POINTS:
        return x, y
    k = math.ceil(x.size / MAX_POINTS)
    idx = np.r_[np.arange(0, x.size, k), x.size - 1]
    return x[idx], y[idx]


def _polylines(px: np.ndarray, py: np.ndarray, ok: np.ndarray, attrs: str) -> list[str]:
    """One ``<polyline>`` per run of plottable samples."""
    out = []
    edges = np.flatnonzero(np.diff(np.r_[0, ok.astype(np.int8), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        if b - a == 1:
            out.append(f"<circle cx='{px[a]:.1f}' cy='{py[a]:.1f}' r='1' {attrs.replace('stroke=', 'fill=', 1)}/>")
            continue
        pts = " ".join(f"{u:.1f},{v:.1f}" for u, v in zip(px[a:b], py[a:b]))
        out.append(f"<polyline points='{pts}' fill='none' {attrs}/>")
    return out


def _panel(p: Panel, x0: float, y0: float, w: float, h: float, clip: str) -> list[str]:
    """The SVG elements of one panel whose plotting area is the box (x0, y0, w, h) in px, its lines clipped
    to that box by the clip path ``clip``."""
    series = [ln for ln in p.lines if not ln.at]
    xs = [np.asarray(ln.x, dtype=float) for ln in series] + [np.atleast_1d(float(ln.y)) for ln in p.lines if ln.at == "v"]
    ys = [np.asarray(ln.y, dtype=float) for ln in series] + [np.atleast_1d(float(ln.y)) for ln in p.lines if ln.at == "h"]
    xlo, xhi = _limits(xs, False)
    ylo, yhi = _limits(ys, p.log_y)

    def X(v: np.ndarray) -> np.ndarray:
        return np.clip(x0 + (v - xlo) / (xhi - xlo) * w, -1e4, 1e4)

    def Y(v: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.log10(v) if p.log_y else v
        return np.clip(y0 + h - (u - ylo) / (yhi - ylo) * h, -1e4, 1e4)

    el = [f"<clipPath id='{clip}'><rect x='{x0:.1f}' y='{y0:.1f}' width='{w:.1f}' height='{h:.1f}'/></clipPath>"]
    axis = "stroke='#333' stroke-width='0.8'"
    el.append(f"<line x1='{x0:.1f}' y1='{y0 + h:.1f}' x2='{x0 + w:.1f}' y2='{y0 + h:.1f}' {axis}/>")
    el.append(f"<line x1='{x0:.1f}' y1='{y0:.1f}' x2='{x0:.1f}' y2='{y0 + h:.1f}' {axis}/>")
    for v, text in _ticks(xlo, xhi, False):
        u = float(X(np.array(v)))
        el.append(f"<line x1='{u:.1f}' y1='{y0 + h:.1f}' x2='{u:.1f}' y2='{y0 + h + 3.5:.1f}' {axis}/>")
        el.append(f"<text x='{u:.1f}' y='{y0 + h + 12:.1f}' text-anchor='middle'>{text}</text>")
    for v, text in _ticks(ylo, yhi, p.log_y):
        u = float(y0 + h - (v - ylo) / (yhi - ylo) * h)
        el.append(f"<line x1='{x0 - 3.5:.1f}' y1='{u:.1f}' x2='{x0:.1f}' y2='{u:.1f}' {axis}/>")
        el.append(f"<text x='{x0 - 5:.1f}' y='{u + 3:.1f}' text-anchor='end'>{text}</text>")
    el.append(f"<text x='{x0 + w / 2:.1f}' y='{y0 + h + 24:.1f}' text-anchor='middle'>{escape(p.xlabel)}</text>")
    size = min(FONT, (h + 20) / (0.56 * max(len(p.ylabel), 1)))  # a long label is set smaller, not cut off
    el.append(f"<text transform='translate({x0 - 38:.1f},{y0 + h / 2:.1f}) rotate(-90)' text-anchor='middle'"
              f" font-size='{size:.2g}'>{escape(p.ylabel)}</text>")
    body: list[str] = []
    drawn: list[tuple[np.ndarray, np.ndarray]] = []  # the points of every line, in px (for the legend's place)
    for ln in p.lines:
        dash = DASHES.get(ln.style)
        attrs = (f"stroke='{color(ln.color)}' stroke-width='{ln.width:g}'" + (f" stroke-dasharray='{dash}'" if dash else "")
                 + (f" opacity='{ln.alpha:g}'" if ln.alpha < 1 else ""))
        if ln.at == "h":
            u = float(Y(np.array(float(ln.y))))
            body.append(f"<line x1='{x0:.1f}' y1='{u:.1f}' x2='{x0 + w:.1f}' y2='{u:.1f}' {attrs}/>")
            drawn.append((np.linspace(x0, x0 + w, 50), np.full(50, u)))
        elif ln.at == "v":
            u = float(X(np.array(float(ln.y))))
            body.append(f"<line x1='{u:.1f}' y1='{y0:.1f}' x2='{u:.1f}' y2='{y0 + h:.1f}' {attrs}/>")
            drawn.append((np.full(50, u), np.linspace(y0, y0 + h, 50)))
        else:
            x, y = _thin(np.asarray(ln.x, dtype=float), np.asarray(ln.y, dtype=float))
            ok = np.isfinite(x) & _finite(y, p.log_y)
            px, py = X(x), Y(y)
            body.extend(_polylines(px, py, ok, attrs))
            drawn.append((px[ok], py[ok]))
    el.append(f"<g clip-path='url(#{clip})'>" + "".join(body) + "</g>")
    labelled = [ln for ln in p.lines if ln.label]
    if labelled:
        lh = p.legend_size + 3
        bw = 26 + max(len(ln.label) for ln in labelled) * p.legend_size * 0.56
        bh = lh * len(labelled) + 3
        lx, ly = _legend_corner(drawn, x0, y0, w, h, bw, bh)
        el.append(f"<rect x='{lx - 2:.1f}' y='{ly:.1f}' width='{bw:.1f}' height='{bh:.1f}' fill='white' opacity='0.8'/>")
        for i, ln in enumerate(labelled):
            yy = ly + lh * (i + 0.5) + 1.5
            dash = DASHES.get(ln.style)
            el.append(f"<line x1='{lx:.1f}' y1='{yy:.1f}' x2='{lx + 18:.1f}' y2='{yy:.1f}' stroke='{color(ln.color)}'"
                      f" stroke-width='{max(ln.width, 1):g}'" + (f" stroke-dasharray='{dash}'" if dash else "")
                      + (f" opacity='{ln.alpha:g}'" if ln.alpha < 1 else "") + "/>")
            el.append(f"<text x='{lx + 22:.1f}' y='{yy + p.legend_size * 0.35:.1f}' font-size='{p.legend_size:g}'>"
                      f"{escape(ln.label)}</text>")
    return el


def _legend_corner(drawn: list[tuple[np.ndarray, np.ndarray]], x0: float, y0: float, w: float, h: float,
                   bw: float, bh: float) -> tuple[float, float]:
    """The corner of the panel where a legend box of bw × bh px covers the fewest drawn points (upper right
    first on a tie), as matplotlib's ``loc="best"``."""
    m = 4.0
    corners = [(x0 + w - bw - m, y0 + m), (x0 + m + 2, y0 + m), (x0 + w - bw - m, y0 + h - bh - m),
               (x0 + m + 2, y0 + h - bh - m)]
    def covered(c: tuple[float, float]) -> int:
        return sum(int(np.count_nonzero((px >= c[0] - 2) & (px <= c[0] + bw) & (py >= c[1]) & (py <= c[1] + bh)))
                   for px, py in drawn)
    return min(corners, key=covered)


def figure(panels: Sequence[Panel], width: float = 518.0, height: float = 180.0, uid: str = "p") -> str:
    """An ``<svg>`` element with ``panels`` side by side.  ``uid`` keeps the clip paths of several figures
    on one page apart."""
    left, right, top, bottom, gap = 47.0, 8.0, 7.0, 31.0, 50.0
    w = (width - left - right - gap * (len(panels) - 1)) / len(panels)
    h = height - top - bottom
    out = [f"<svg xmlns='http://www.w3.org/2000/svg' viewBox='0 0 {width:g} {height:g}' width='{width:g}pt'"
           f" height='{height:g}pt' font-family='DejaVu Sans, Arial, sans-serif' font-size='{FONT:g}' fill='#222'>"]
    for i, p in enumerate(panels):
        out.extend(_panel(p, left + i * (w + gap), top, w, h, clip=f"{uid}-{i}"))
    out.append("</svg>")
    return "".join(out)
