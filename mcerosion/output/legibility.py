"""The legibility check of a figure: what a reader cannot read in it (:func:`legibility_problems`,
:func:`assert_legible`): text under :data:`MIN_FONT_SIZE`, overlapping text, legend entries that
differ only in colour, a legend over plotted data, error bars hidden by their markers without a
word about it (:func:`errorbars_hidden`), bands too faint to see, colour scales that clip the
data without marking it. The figures are drawn with :func:`mcerosion.output.plots.pyplot`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["MIN_FONT_SIZE", "errorbars_hidden", "legibility_problems", "assert_legible"]

#: Smallest type size [pt] of any text of a figure, at the figure's size.
MIN_FONT_SIZE = 8.0


def _renderer(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    with np.errstate(over="ignore", under="ignore"):  # see save_figure
        fig.draw_without_rendering()  # lays the figure out and places every text, no pixels
    return fig.canvas.get_renderer()


def _all_axes(fig):
    out = []

    def add(ax):
        out.append(ax)
        for child in getattr(ax, "child_axes", []):
            add(child)

    for ax in fig.axes:
        add(ax)
    return out


def _axes_name(ax) -> str:
    title = ""
    for get in ("get_title", "get_ylabel", "get_xlabel"):
        title = title or (getattr(ax, get)() if hasattr(ax, get) else "")
    return f"axes {title[:40]!r}" if title else "axes"


def _drawn_texts(fig):
    """``(description, Text, group)`` of every drawn, non-empty text of ``fig`` (group: the
    legend a text belongs to, else None)."""
    from matplotlib.text import Text

    found = []

    def add(desc, t, group=None):
        if t is not None and t.get_visible() and t.get_text().strip():
            found.append((desc, t, group))

    for t in fig.texts:
        add("figure text", t)
    for ax in _all_axes(fig):
        if not ax.get_visible():
            continue
        name = _axes_name(ax)
        for child in ax.get_children():
            if isinstance(child, Text):
                add(f"{name}: text", child)
        for axis, letter in ((ax.xaxis, "x"), (ax.yaxis, "y")):
            if not axis.get_visible():
                continue
            add(f"{name}: {letter} label", axis.label)
            add(f"{name}: {letter} offset", axis.get_offset_text())
            lo, hi = sorted(axis.get_view_interval())
            tol = 1e-9 * (hi - lo)
            k = 0 if letter == "x" else 1
            for t in axis.get_ticklabels(which="both"):
                # the labels of ticks outside the view are kept, not drawn
                if lo - tol <= t.get_position()[k] <= hi + tol:
                    add(f"{name}: {letter} tick label", t)
    for leg in _legends(fig):
        add("legend title", leg.get_title(), id(leg))
        for t in leg.texts:
            add("legend text", t, id(leg))
    return found


def _legends(fig):
    """Every visible legend: the axes' own, those added to axes as artists (a second legend),
    the figure's."""
    from matplotlib.legend import Legend

    legs = [ax.get_legend() for ax in _all_axes(fig)] + list(fig.legends)
    legs += [a for ax in _all_axes(fig) for a in ax.artists if isinstance(a, Legend)]
    return [leg for leg in legs if leg is not None and leg.get_visible()]


def _shrink(bbox, px):
    from matplotlib.transforms import Bbox

    return Bbox.from_extents(bbox.x0 + px, bbox.y0 + px, bbox.x1 - px, bbox.y1 - px)


def _text_problems(fig, renderer, min_fontsize):
    problems = []
    texts = _drawn_texts(fig)
    boxes = []
    for desc, t, group in texts:
        size = t.get_fontsize()
        if size < min_fontsize - 1e-9:
            problems.append(f"{desc} {t.get_text()[:40]!r}: {size:.3g} pt < "
                            f"{min_fontsize:g} pt")
        bb = t.get_window_extent(renderer)
        if bb.width > 0 and bb.height > 0 and np.all(np.isfinite(bb.extents)):
            boxes.append((f"{desc} {t.get_text()[:30]!r}", _shrink(bb, 1.0), group))
    for leg in _legends(fig):
        boxes.append((f"legend of {len(leg.texts)} entries", _shrink(leg.get_window_extent(
            renderer), 1.0), id(leg)))
    if len(boxes) > 1:
        ext = np.array([b.extents for _, b, _ in boxes])
        w = np.minimum(ext[:, None, 2], ext[None, :, 2]) - np.maximum(ext[:, None, 0],
                                                                      ext[None, :, 0])
        h = np.minimum(ext[:, None, 3], ext[None, :, 3]) - np.maximum(ext[:, None, 1],
                                                                      ext[None, :, 1])
        area = np.where((w > 0) & (h > 0), w * h, 0.0)
        groups = [g for _, _, g in boxes]
        for i, j in zip(*np.nonzero(np.triu(area > 2.0, 1))):
            if groups[i] is not None and groups[i] == groups[j]:
                continue
            problems.append(f"{boxes[i][0]} overlaps {boxes[j][0]}")
    return problems


def _luma(rgba) -> float:
    """Grey level (0 black, 1 white) of a colour drawn over white."""
    r, g, b, a = rgba
    r, g, b = (a * c + (1.0 - a) for c in (r, g, b))
    return 0.299 * r + 0.587 * g + 0.114 * b


def _no_line(ls) -> bool:
    return ls in (None, "None", "none", "", " ")


def _no_marker(m) -> bool:
    return m in (None, "None", "none", "", " ") or (isinstance(m, str) and m.isspace())


def _entry_look(artists):
    """``(grey look, colour)`` of a legend entry from the artists its handle box draws: the
    look is what tells entries apart in grey (markers, their fill, line styles, patches,
    bars); the colour is the entry's first one."""
    from matplotlib import colors as mcolors
    from matplotlib.collections import Collection, LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    look, colour = [], None
    for a in artists:
        if not a.get_visible():
            continue
        if isinstance(a, Line2D):
            if not _no_line(a.get_linestyle()):
                ls = a.get_linestyle()
                look.append(("line", ls, round(a.get_linewidth(), 1)))
                colour = colour or mcolors.to_rgba(a.get_color(), a.get_alpha())
            if not _no_marker(a.get_marker()):
                filled = a.get_fillstyle() != "none" and not (
                    isinstance(a.get_markerfacecolor(), str)
                    and a.get_markerfacecolor().lower() == "none")
                look.append(("marker", str(a.get_marker()), filled))
                colour = colour or mcolors.to_rgba(
                    a.get_markerfacecolor() if filled else a.get_markeredgecolor(),
                    a.get_alpha())
        elif isinstance(a, Patch):
            look.append(("patch", a.get_hatch() or ""))
            colour = colour or mcolors.to_rgba(a.get_facecolor())
        elif isinstance(a, LineCollection):
            look.append(("bars",))
        elif isinstance(a, Collection):
            look.append(("collection",))
            fc = a.get_facecolor()
            if len(fc):
                colour = colour or tuple(fc[0])
    return tuple(sorted(look, key=repr)), colour


def _legend_entries(leg):
    """``(text, artists)`` of each entry of a legend (walking its boxes)."""
    from matplotlib.offsetbox import DrawingArea, TextArea

    entries = []

    def walk(box):
        children = box.get_children() if hasattr(box, "get_children") else []
        kinds = [type(c) for c in children]
        if len(children) == 2 and DrawingArea in kinds and TextArea in kinds:
            area = children[kinds.index(DrawingArea)]
            text = children[kinds.index(TextArea)]
            entries.append((text.get_text(), list(area.get_children())))
            return
        for c in children:
            if not isinstance(c, (DrawingArea, TextArea)):
                walk(c)

    for child in leg.get_children():
        walk(child)
    return entries


def _series_problems(leg):
    problems = []
    # an entry whose handle draws nothing is a note, not a series
    looks = [(text, look, colour) for text, artists in _legend_entries(leg)
             for look, colour in [_entry_look(artists)] if look]
    for i in range(len(looks)):
        for j in range(i + 1, len(looks)):
            ta, la, ca = looks[i]
            tb, lb, cb = looks[j]
            if la != lb:
                continue
            if ca is None or cb is None or abs(_luma(ca) - _luma(cb)) < 0.25:
                problems.append(f"legend entries {ta[:40]!r} and {tb[:40]!r} differ only in "
                                "colour (give them different markers or line styles)")
    return problems


def _densify(xy: np.ndarray, step: float = 3.0) -> np.ndarray:
    """Points along the polyline ``xy`` (display coordinates) at most ``step`` px apart
    (segments with a non-finite end are left out)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(xy) < 2:
        return xy[np.all(np.isfinite(xy), axis=1)]
    a, b = xy[:-1], xy[1:]
    ok = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
    a, b = a[ok], b[ok]
    if len(a) == 0:
        return xy[np.all(np.isfinite(xy), axis=1)]
    with np.errstate(all="ignore"):
        length = np.hypot(*(b - a).T)
    n = np.clip(np.nan_to_num(np.ceil(length / step), nan=1.0, posinf=1e4), 1, 10_000)
    n = n.astype(np.int64)
    seg = np.repeat(np.arange(len(a)), n)
    k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n) + 1
    t = (k / n[seg])[:, None]
    return np.concatenate([a[:1], a[seg] + t * (b[seg] - a[seg])])


def _data_points(ax):
    """Display coordinates of what ``ax`` draws as data: line vertices (densified where a line
    is drawn between them), scatter offsets, error bars and band outlines, bar outlines."""
    from matplotlib.collections import LineCollection, PathCollection, PolyCollection
    from matplotlib.patches import Rectangle

    pts = []
    for line in ax.lines:
        if not line.get_visible():
            continue
        with np.errstate(all="ignore"):
            xy = line.get_transform().transform(np.asarray(line.get_xydata(), dtype=float))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if not _no_marker(line.get_marker()):
            pts.append(xy)
        if not _no_line(line.get_linestyle()):
            pts.append(_densify(xy))
    for coll in ax.collections:
        if not coll.get_visible():
            continue
        with np.errstate(all="ignore"):
            if isinstance(coll, PathCollection):
                offs = np.asarray(coll.get_offsets(), dtype=float)
                if offs.size:
                    pts.append(coll.get_offset_transform().transform(offs))
            elif isinstance(coll, (LineCollection, PolyCollection)):
                tr = coll.get_transform()
                for path in coll.get_paths():
                    v = np.asarray(path.vertices, dtype=float)
                    if v.size:
                        pts.append(_densify(tr.transform(v)))
    for patch in ax.patches:
        if isinstance(patch, Rectangle) and patch.get_visible():
            with np.errstate(all="ignore"):
                v = patch.get_transform().transform(
                    np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], dtype=float))
            pts.append(_densify(v))
    if not pts:
        return np.zeros((0, 2))
    xy = np.concatenate([p for p in pts if len(p)]) if any(len(p) for p in pts) else np.zeros(
        (0, 2))
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    box = ax.bbox
    inside = ((xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1) & (xy[:, 1] >= box.y0)
              & (xy[:, 1] <= box.y1))
    return xy[inside]  # what the axes clip away is not drawn


def _legend_over_data(fig, renderer):
    problems = []
    legends = _legends(fig)
    if not legends:
        return problems
    points = [(ax, _data_points(ax)) for ax in _all_axes(fig) if ax.get_visible()]
    for leg in legends:
        bb = _shrink(leg.get_window_extent(renderer), 2.0)
        for ax, xy in points:
            n = int(np.sum((xy[:, 0] > bb.x0) & (xy[:, 0] < bb.x1) & (xy[:, 1] > bb.y0)
                           & (xy[:, 1] < bb.y1))) if len(xy) else 0
            if n:
                problems.append(f"legend ({len(leg.texts)} entries) covers {n} plotted "
                                f"points of {_axes_name(ax)}")
    return problems


def errorbars_hidden(container, fig=None) -> bool:
    """Whether the error bars of ``container`` (what ``ax.errorbar`` returns) are hidden: none
    is finite, or the longest is no longer than the marker (than 4 px for a cross marker with
    caps, whose caps show past it). ``fig``: draw it first, so that
    the sizes are those of the laid-out figure."""
    if fig is not None:
        _renderer(fig)
    data_line, caps, barcols = container.lines
    dpi = (fig or (barcols[0].figure if barcols else data_line.figure)).dpi
    marker_px = 0.0
    if data_line is not None and not _no_marker(data_line.get_marker()):
        marker_px = data_line.get_markersize() * dpi / 72.0
        # a cross ('+', 'x') hides no cap: the caps show the interval beyond a few pixels
        if (str(data_line.get_marker()) in ("+", "x", "1", "2", "3", "4")
                and any(c.get_visible() for c in caps)):
            marker_px = min(marker_px, 4.0)
    longest = 0.0
    for coll in barcols:
        tr = coll.get_transform()
        for seg in coll.get_segments():
            seg = np.asarray(seg, dtype=float)
            if seg.shape[0] < 2:
                continue
            with np.errstate(all="ignore"):
                xy = tr.transform(seg)
            length = float(np.hypot(*(xy[-1] - xy[0])))
            if math.isfinite(length):
                longest = max(longest, length)
    return longest <= max(marker_px, 1.0)


def _errorbar_problems(ax, fig):
    from matplotlib.container import ErrorbarContainer

    problems = []
    said = " ".join([ax.get_title(loc) for loc in ("center", "left", "right")
                     if hasattr(ax, "get_title")]
                    + [t.get_text() for leg in _legends(fig) for t in leg.texts]
                    + [t.get_text() for t in fig.texts] + [t.get_text() for t in ax.texts])
    for c in ax.containers:
        if not isinstance(c, ErrorbarContainer) or not c.lines[2]:
            continue
        if errorbars_hidden(c) and "smaller than" not in (said + " " + (c.get_label() or "")):
            problems.append(f"{_axes_name(ax)}: error bars of {c.get_label()!r} are hidden by "
                            "their markers and nothing says so ('... smaller than the markers')")
    return problems


def _band_problems(ax):
    from matplotlib.collections import PolyCollection

    problems = []
    for coll in ax.collections:
        if not isinstance(coll, PolyCollection) or not coll.get_visible():
            continue
        fc = np.asarray(coll.get_facecolor(), dtype=float)
        if fc.size == 0 or coll.get_hatch():
            continue
        darkness = max(1.0 - _luma(tuple(c)) for c in fc)
        if darkness < 0.08:
            problems.append(f"{_axes_name(ax)}: band {coll.get_label()!r} is barely visible "
                            f"on white (contrast {darkness:.2f})")
    return problems


def _colorbar_problems(ax):
    from matplotlib.colors import LogNorm

    problems = []
    for m in list(ax.images) + list(ax.collections):
        cb = getattr(m, "colorbar", None)
        if cb is None or m.get_array() is None:
            continue
        data = np.asarray(np.ma.filled(np.ma.asarray(m.get_array(), dtype=float), np.nan))
        data = data[np.isfinite(data)]
        norm = m.norm
        if data.size == 0 or norm.vmin is None or norm.vmax is None:
            continue
        if isinstance(norm, LogNorm):
            data = data[data > 0]
        span = abs(norm.vmax - norm.vmin) or 1.0
        low = data.size and data.min() < norm.vmin - 1e-9 * span
        high = data.size and data.max() > norm.vmax + 1e-9 * span
        extend = cb.extend
        if low and extend not in ("min", "both"):
            problems.append(f"{_axes_name(ax)}: data below the colour scale "
                            f"({data.min():.3g} < {norm.vmin:.3g}) and the colorbar does not "
                            "mark it (extend='min' or 'both')")
        if high and extend not in ("max", "both"):
            problems.append(f"{_axes_name(ax)}: data above the colour scale "
                            f"({data.max():.3g} > {norm.vmax:.3g}) and the colorbar does not "
                            "mark it (extend='max' or 'both')")
    return problems


def legibility_problems(fig, *, min_fontsize: float = MIN_FONT_SIZE) -> list[str]:
    """What a reader cannot read in ``fig``, one sentence each (empty: none found).

    The figure is drawn (Agg) and checked for: text (titles, labels, tick labels, legends,
    annotations) under ``min_fontsize`` pt at the figure's size; text or legends overlapping
    one another; legend entries that differ only in colour (they cannot be told apart in grey);
    a legend covering plotted data (line vertices and the lines between them, markers, error
    bars, band outlines, bars) of any axes; error bars no longer than their markers where no
    text of the axes says so ("smaller than"); bands too faint on white; colour scales whose
    data run past the colorbar without ``extend`` marking it.
    """
    renderer = _renderer(fig)
    problems = _text_problems(fig, renderer, min_fontsize)
    for leg in _legends(fig):
        problems += _series_problems(leg)
    problems += _legend_over_data(fig, renderer)
    for ax in _all_axes(fig):
        problems += _errorbar_problems(ax, fig)
        problems += _band_problems(ax)
        problems += _colorbar_problems(ax)
    return problems


def assert_legible(fig, *, min_fontsize: float = MIN_FONT_SIZE) -> None:
    """Raise ``AssertionError`` listing :func:`legibility_problems` of ``fig``, if any."""
    problems = legibility_problems(fig, min_fontsize=min_fontsize)
    if problems:
        raise AssertionError("figure not legible:\n  " + "\n  ".join(problems))
