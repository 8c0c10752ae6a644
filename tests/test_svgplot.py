"""The feedback page's SVG charts: well-formed, faithful to the data, robust to what a student returns."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from grading.svgplot import MAX_POINTS, Line, Panel, _label, _ticks, figure

NS = "{http://www.w3.org/2000/svg}"


def _parse(svg: str) -> ET.Element:
    return ET.fromstring(svg)


def _polylines(root: ET.Element) -> list[np.ndarray]:
    out = []
    for el in root.iter(NS + "polyline"):
        pts = [tuple(map(float, p.split(","))) for p in el.get("points").split()]
        out.append(np.array(pts))
    return out


def test_a_line_maps_its_samples_monotonically_into_its_panel():
    t = np.linspace(0, 1, 101)
    root = _parse(figure([Panel(lines=[Line(t ** 2, t, label="y")])]))
    (pts,) = _polylines(root)
    assert len(pts) == 101
    assert np.all(np.diff(pts[:, 0]) > 0)  # x grows to the right
    assert np.all(np.diff(pts[:, 1]) <= 0) and pts[-1, 1] < pts[0, 1] - 100  # y grows upwards (SVG's y points down)
    width, height = map(float, root.get("viewBox").split()[2:])
    assert 0 < pts[:, 0].min() and pts[:, 0].max() < width and 0 < pts[:, 1].min() and pts[:, 1].max() < height


def test_non_finite_samples_leave_gaps_and_a_log_axis_leaves_out_what_is_not_positive():
    t = np.linspace(0, 1, 10)
    y = np.ones(10)
    y[3] = np.nan
    y[6] = np.inf
    root = _parse(figure([Panel(lines=[Line(y, t)])]))
    assert [len(p) for p in _polylines(root)] == [3, 2, 3]
    e = np.array([1e-3, 1e-2, 0.0, 1e-1, -1.0, 1.0])
    root = _parse(figure([Panel(log_y=True, lines=[Line(e, np.arange(6.0))])]))
    assert [len(p) for p in _polylines(root)] == [2]  # 1e-1 and 1.0 are lone points between the gaps
    assert len(list(root.iter(NS + "circle"))) == 2


def test_a_diverging_series_cannot_write_absurd_coordinates():
    t = np.linspace(0, 1, 5)
    root = _parse(figure([Panel(lines=[Line(np.array([0, 1, 1e300, 2, 3.0]), t), Line(t, t)])]))
    for pts in _polylines(root):
        assert np.all(np.abs(pts) <= 1e4)


def test_long_series_are_thinned_and_keep_their_last_sample():
    t = np.linspace(0, 10, 50_001)
    (pts,) = _polylines(_parse(figure([Panel(lines=[Line(np.sin(t), t)])])))
    assert len(pts) <= MAX_POINTS + 1
    # the same x range, two samples: its last point is where t = 10 s lands in the panel
    (ends,) = _polylines(_parse(figure([Panel(lines=[Line(np.zeros(2), np.array([0.0, 10.0]))])])))
    assert pts[-1, 0] == ends[-1, 0] and pts[0, 0] == ends[0, 0]


def test_tick_labels_are_the_nice_values_inside_the_range():
    ticks = _ticks(-0.05, 1.05, False)
    assert [label for _, label in ticks] == ["0", "0.25", "0.50", "0.75", "1.00"]
    assert [label for _, label in _ticks(-3.2, 5.1, False)][:2] == ["−2", "0"]
    logs = _ticks(-4.3, -2.1, True)
    assert [v for v, _ in logs] == [-4.0, -3.0]
    assert all("10<tspan" in label for _, label in logs)
    assert _label(0.5, 0.5) == "0.5" and _label(2e-5, 1e-5) == "2e−05" and _label(-0.0, 0.1) == "0"


def test_constant_and_empty_data_still_give_an_axis():
    for y in (np.full(5, 3.0), np.full(5, np.nan), np.zeros(5)):
        root = _parse(figure([Panel(lines=[Line(y, np.arange(5.0))]), Panel(log_y=True, lines=[Line(y, np.arange(5.0))])]))
        assert len(list(root.iter(NS + "text"))) >= 4


def test_horizontal_and_vertical_lines_and_the_legend_avoids_the_data():
    t = np.linspace(0, 1, 200)
    panel = Panel(lines=[Line(t, t, label="rising"), Line(0.5, at="h", label="half"), Line(0.2, at="v")])
    root = _parse(figure([panel]))
    lines = [el for el in root.iter(NS + "line") if el.get("stroke-dasharray") is None and el.get("stroke") != "#333"]
    assert lines  # the h/v lines and the legend's samples
    rect = next(el for el in root.iter(NS + "rect") if el.get("fill") == "white")
    # the data rise from lower left to upper right: the legend sits in one of the other corners
    (pts,) = _polylines(root)
    x, y, w, h = (float(rect.get(k)) for k in ("x", "y", "width", "height"))
    inside = (pts[:, 0] >= x) & (pts[:, 0] <= x + w) & (pts[:, 1] >= y) & (pts[:, 1] <= y + h)
    assert not inside.any()


def test_labels_are_escaped_and_clip_paths_are_unique_per_figure():
    a = figure([Panel(xlabel="t < 1 & s", lines=[Line(np.ones(3), np.arange(3.0), label="<b>")])], uid="one")
    b = figure([Panel(lines=[Line(np.ones(3), np.arange(3.0))])], uid="two")
    assert "&lt;b&gt;" in a and "t &lt; 1 &amp; s" in a
    ids = [el.get("id") for s in (a, b) for el in _parse(s).iter(NS + "clipPath")]
    assert len(ids) == len(set(ids)) == 2
