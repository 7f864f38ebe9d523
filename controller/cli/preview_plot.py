"""Draw a preview: one row per joint, position | velocity [| torque] over time, as a matplotlib Figure.

The input is plain data in display units (:class:`~servotween.controller.session.preview_data.Preview`),
built by :func:`servotween.controller.session.preview.build_preview`; this module only draws. matplotlib is
imported inside :func:`render` (Agg canvas, no display, no pyplot state), so importing this module costs nothing.

What the figure shows, per row: the planned curve coloured by the interpolation method of each segment
(grey where the joint holds, before its first or after its last key), its keys marked by ease (circle:
none; ▶ ``in``, flat side arriving; ◀ ``out``; ■ ``in_out``; a non-default ease curve is named above
the key), the regions beyond the robot's limits shaded, the parts of a curve beyond a limit in red with
the worst point marked and described, what playback adds (the velocity as played while the clock slows
in and out, dotted; the loop join after the last key, dotted), and a recorded run (reference dashed,
measured in orange). An animation with modifiers or layers also has its curve as keyed (before them: the
keys lie on it) drawn thin and dotted beneath the curve as played.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Sequence

import numpy as np

from servotween.controller.session.preview_data import Key, Preview, Row, Segment

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

DPI = 100
"""Dots per inch of the written PNG."""
ROW_HEIGHT = 1.8
"""Inches per joint row."""
TOP, BOTTOM, LEGEND_ROW = 0.66, 0.5, 0.22
"""Inches above the rows (title, column titles), below them (time axis) and per line of the legend."""
LEFT, RIGHT, COLUMN_GAP, ROW_GAP = 0.95, 0.15, 0.72, 0.12
"""Inches left of the first column (joint names), right of the last, between columns and between rows."""
WIDTH = {2: 12.0, 3: 16.0}
"""Figure width (inches) for 2 columns (position, velocity) or 3 (and torque)."""

METHOD_COLOURS = ("#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#393b79")
"""Colours of interpolation methods, in order of first appearance (no red: violations; no orange:
measured motion)."""
HOLD_COLOUR = "#9a9a9a"
VIOLATION_COLOUR = "#d62728"
LIMIT_FILL = "#f6d5d5"
LIMIT_LINE = "#c77"
MEASURED_COLOUR = "#ff7f0e"
REFERENCE_COLOUR = "#222222"
KEY_LINE = "#e4e4e4"
PLAYED_COLOUR = "#6a3d9a"
KEYED_COLOUR = "#555555"
KEYED_STYLE = (0, (1, 1.6))
"""The curve as keyed (before modifiers and layers): thin, dotted, beneath the curve as played."""

EASE_MARKERS = {None: ("o", "key"), "in": (">", "ease in (arrives at rest)"),
                "out": ("<", "ease out (leaves at rest)"), "in_out": ("s", "ease in_out (at rest)")}
"""Marker and legend text per ease type: the flat side of the marker is the side where the joint rests."""
DEFAULT_EASE_CURVE = "min_jerk"
"""Ease curve that is not named on the figure (the default)."""
NEAR_LIMIT = 0.35
"""A limit within this share of the data's range beyond it is brought into view; farther ones are
named in the corner instead, so the curve keeps the height of its row."""
FLAT = 1e-6
"""Data that varies by less than this (display units) is still: its axis spans ±1 unit around it (±0.01
for metres), not the rounding noise of its samples."""
TORQUE_SPAN = 0.1
"""A torque axis spans at least this share of the actuator's range (−limit … limit): a joint that barely
moves needs ~10⁻⁴ N·m from the others' motion, drawn near zero rather than filling its row."""


def figure_size(n_rows: int, torque: bool, legend_rows: int = 1) -> tuple[float, float]:
    """Width and height in inches of a preview of ``n_rows`` joints (with or without the torque column)
    whose legend takes ``legend_rows`` lines."""
    return WIDTH[3 if torque else 2], TOP + _bottom(legend_rows) + ROW_HEIGHT * max(n_rows, 1)


def _bottom(legend_rows: int) -> float:
    return BOTTOM + LEGEND_ROW * legend_rows


def render(preview: Preview, dpi: float = DPI) -> Figure:
    """The preview as a Figure on an Agg canvas (``fig.savefig`` writes it; nothing is shown).

    The margins are fixed in inches (no layout engine: it would cost more than drawing the figure).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    ncols = 3 if preview.torque else 2
    n = len(preview.rows)
    colours = {m: METHOD_COLOURS[i % len(METHOD_COLOURS)] for i, m in enumerate(preview.methods)}
    handles, ncol, legend_rows = _legend_layout(_legend(preview, colours), WIDTH[ncols])
    width, height = figure_size(n, preview.torque, legend_rows)
    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    axes_height = (ROW_HEIGHT * n - ROW_GAP * (n - 1)) / n
    axes_width = (width - LEFT - RIGHT - COLUMN_GAP * (ncols - 1)) / ncols
    fig.subplots_adjust(left=LEFT / width, right=1 - RIGHT / width, top=1 - TOP / height,
                        bottom=_bottom(legend_rows) / height, hspace=ROW_GAP / axes_height,
                        wspace=COLUMN_GAP / axes_width)
    ratios = [1.35, 1.0, 1.0][:ncols]
    axes = fig.subplots(len(preview.rows), ncols, sharex=True, squeeze=False,
                        gridspec_kw={"width_ratios": ratios})
    titles = ["position", "velocity", "torque (inverse dynamics)"]
    for c in range(ncols):
        axes[0, c].set_title(titles[c], fontsize=10, loc="left", fontweight="bold")
    for r, row in enumerate(preview.rows):
        _row(axes[r], row, colours, preview.torque)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)", fontsize=9)
    if preview.time_range is not None:
        axes[0, 0].set_xlim(*preview.time_range)
    for r, row in enumerate(preview.rows):        # last: the text boxes go where the curves leave room
        _marks(axes[r], row, preview.torque, (width, height))
    fig.suptitle(preview.title, fontsize=13, fontweight="bold", y=1 - 0.06 / height, va="top",
                 color=VIOLATION_COLOUR if preview.alarm else "black")
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.04 / height), ncol=ncol,
               fontsize=8.5, frameon=False, handlelength=2.4, columnspacing=1.6, borderaxespad=0.0)
    return fig


# ------------------------------------------------------------------------------------------------ rows

def _row(axes: Sequence[Axes], row: Row, colours: dict, torque: bool) -> None:
    from matplotlib.ticker import MaxNLocator

    pos_ax, vel_ax = axes[0], axes[1]
    for ax in axes:
        for k in row.keys:
            ax.axvline(k.t, color=KEY_LINE, lw=0.8, zorder=0)
        ax.tick_params(labelsize=8)
        ax.ticklabel_format(axis="y", useOffset=False)   # values as they are, not "+3.64e2" and small steps
        ax.yaxis.set_major_locator(MaxNLocator(nbins=5))
        ax.grid(axis="y", color="#f0f0f0", lw=0.6)
        ax.set_axisbelow(True)
    alarm = bool(row.marks)
    pos_ax.set_ylabel(f"{row.joint}\n({row.unit})", fontsize=10, fontweight="bold",
                      color=VIOLATION_COLOUR if alarm else "black")
    vel_ax.set_ylabel(f"{row.unit}/s", fontsize=8.5)

    data = [row.position] + ([row.recorded.reference, row.recorded.measured] if row.recorded else [])
    lo, hi = row.limits if row.limits is not None else (-math.inf, math.inf)
    if row.keyed is not None:
        pos_ax.plot(row.t, row.keyed, color=KEYED_COLOUR, lw=0.9, ls=KEYED_STYLE, zorder=1.5, gid="keyed")
        data.append(row.keyed)
    _curve(pos_ax, row.t, row.position, row.segments, colours)
    if row.recorded is not None:
        rec = row.recorded
        pos_ax.plot(rec.time, rec.reference, color=REFERENCE_COLOUR, lw=0.9, ls=(0, (4, 2.5)), zorder=3,
                    gid="run:reference")
        pos_ax.plot(rec.time, rec.measured, color=MEASURED_COLOUR, lw=1.2, zorder=3, alpha=0.9, gid="run:measured")
    _beyond(pos_ax, row.t, row.position, lo, hi)
    for p in row.played:
        if p.position is not None:
            pos_ax.plot(p.t, p.position, color=PLAYED_COLOUR, lw=1.4, ls=":", zorder=3, gid=f"played:{p.kind}")
            _beyond(pos_ax, p.t, p.position, lo, hi)
            data.append(p.position)
    still = _fit(pos_ax, data + [np.array([k.value for k in row.keys])],
                 (lo, hi) if row.limits is not None else None, row.unit)
    _keys(pos_ax, row.keys)

    v = row.velocity_limit
    vel_data = [row.velocity]
    _curve(vel_ax, row.t, row.velocity, row.segments, colours)
    if row.recorded is not None and row.recorded.time.size > 2:
        speed = np.gradient(row.recorded.measured, row.recorded.time)
        vel_ax.plot(row.recorded.time, speed, color=MEASURED_COLOUR, lw=0.9, zorder=3, alpha=0.8,
                    gid="run:measured")
        vel_data.append(speed)
    if v is not None:
        _beyond(vel_ax, row.t, row.velocity, -v, v)
    for p in row.played:
        vel_ax.plot(p.t, p.velocity, color=PLAYED_COLOUR, lw=1.4, ls=":", zorder=3, gid=f"played:{p.kind}")
        if v is not None:
            _beyond(vel_ax, p.t, p.velocity, -v, v)
        vel_data.append(p.velocity)
    _fit(vel_ax, vel_data, (-v, v) if v is not None else None, f"{row.unit}/s", still=still)   # a still joint: rounding

    if torque:
        tq_ax = axes[2]
        tq_ax.set_ylabel(row.torque_unit, fontsize=8.5)
        if row.torque is not None and row.torque_t is not None:
            tq_ax.plot(row.torque_t, row.torque, color="#444444", lw=1.3, zorder=2, gid="torque")
            lim = row.torque_limit if row.torque_limit is not None else math.inf
            _beyond(tq_ax, row.torque_t, row.torque, -lim, lim)
            _fit(tq_ax, [row.torque], (-lim, lim) if math.isfinite(lim) else None, row.torque_unit,
                 least=2 * TORQUE_SPAN * lim if math.isfinite(lim) else 0.0)
        else:
            tq_ax.text(0.5, 0.5, "not animated", transform=tq_ax.transAxes, ha="center", va="center",
                       fontsize=8, color="gray")


def _curve(ax: Axes, t: np.ndarray, y: np.ndarray, segments: Sequence[Segment], colours: dict) -> None:
    """The curve in the colour of each segment's method, grey outside every segment (holding)."""
    for s in segments:
        inside = (t >= s.t0) & (t <= s.t1)
        ax.plot(t[inside], y[inside], color=colours[s.method], lw=1.8, zorder=2, solid_capstyle="butt",
                gid=f"method:{s.method}")
    if not segments:
        parts = [np.ones(t.size, dtype=bool)]
    else:
        parts = [t <= min(s.t0 for s in segments), t >= max(s.t1 for s in segments)]
    for part in parts:
        if part.sum() > 1:
            ax.plot(t[part], y[part], color=HOLD_COLOUR, lw=1.2, zorder=1, gid="hold")


def _keys(ax: Axes, keys: Sequence[Key]) -> None:
    for ease, (marker, _) in EASE_MARKERS.items():
        chosen = [k for k in keys if k.ease == ease]
        if chosen:
            ax.plot([k.t for k in chosen], [k.value for k in chosen], ls="none", marker=marker, ms=6.5,
                    mfc="white", mec="black", mew=1.1, zorder=5, gid=f"keys:{ease}")
    y0, y1 = ax.get_ylim()
    for k in keys:
        if k.ease is not None and k.curve not in (None, DEFAULT_EASE_CURVE):
            high = (k.value - y0) > 0.7 * (y1 - y0)           # name it below a key near the top
            ax.annotate(k.curve, (k.t, k.value), xytext=(0, -7 if high else 6), textcoords="offset points",
                        ha="center", va="top" if high else "bottom", fontsize=7, color="#555555", zorder=6)


def _beyond(ax: Axes, t: np.ndarray, y: np.ndarray, lo: float, hi: float) -> None:
    """Draw the parts of the curve beyond the limits in red."""
    for bound, side in ((hi, 1.0), (lo, -1.0)):
        if not math.isfinite(bound):
            continue
        out = side * (y - bound) > 0
        if not out.any():
            continue
        # Each run of samples beyond the bound, from and to the limit line where the curve crosses it
        # (linear interpolation between the samples either side), runs separated by NaN.
        starts = np.flatnonzero(out & ~np.concatenate([[False], out[:-1]]))
        ends = np.flatnonzero(out & ~np.concatenate([out[1:], [False]]))
        tt: list[float] = []
        yy: list[float] = []
        for i, j in zip(starts, ends):
            if i > 0:
                tt.append(_crossing(t, y, int(i) - 1, bound))
                yy.append(bound)
            tt.extend(t[i:j + 1])
            yy.extend(y[i:j + 1])
            if j + 1 < t.size:
                tt.append(_crossing(t, y, int(j), bound))
                yy.append(bound)
            tt.append(math.nan)
            yy.append(math.nan)
        ax.plot(tt, yy, color=VIOLATION_COLOUR, lw=2.6, zorder=4, gid="beyond")


def _crossing(t: np.ndarray, y: np.ndarray, i: int, bound: float) -> float:
    """Time where the straight line from sample i to i + 1 meets ``bound``."""
    w = (bound - y[i]) / (y[i + 1] - y[i])
    return float(t[i] + w * (t[i + 1] - t[i]))


def _fit(ax: Axes, data: Sequence[np.ndarray], limits: tuple[float, float] | None, unit: str,
         least: float = 0.0, still: bool = False) -> bool:
    """Y range: the data, padded, over at least ``least``, or ±1 unit around it when it is ``still`` or
    varies by less than :data:`FLAT`; a limit close to the data is brought into view (and what lies beyond
    it shaded), a far one is only named. Returns whether the data was drawn as still."""
    values = np.concatenate([np.asarray(d, dtype=float).ravel() for d in data])
    values = values[np.isfinite(values)]
    lo, hi = (float(values.min()), float(values.max())) if values.size else (0.0, 0.0)
    still = still or hi - lo < FLAT
    if still:
        least = max(least, 0.02 if unit in ("m", "m/s") else 2.0)
    if hi - lo < least:
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 0.5 * least, mid + 0.5 * least
    span = hi - lo
    pad = 0.0 if still else 0.08 * span
    view_lo, view_hi = lo - pad, hi + pad
    hidden = []
    if limits is not None:
        for bound in limits:
            if not math.isfinite(bound):
                continue
            if lo - NEAR_LIMIT * span <= bound <= hi + NEAR_LIMIT * span:
                view_lo, view_hi = min(view_lo, bound - 0.04 * span), max(view_hi, bound + 0.04 * span)
            else:
                hidden.append(bound)
    ax.set_ylim(view_lo, view_hi)
    if limits is not None:
        a, b = limits
        for bound, edge in ((b, view_hi), (a, view_lo)):      # shade what lies beyond a limit in view
            if math.isfinite(bound) and view_lo < bound < view_hi:
                ax.axhspan(min(bound, edge), max(bound, edge), color=LIMIT_FILL, zorder=0, lw=0)
                ax.axhline(bound, color=LIMIT_LINE, lw=0.8, ls=(0, (5, 3)), zorder=1)
        text = f"limit ±{_num(b)}" if math.isfinite(b) and a == -b else f"limits {_num(a)} … {_num(b)}"
        ax.text(0.994, 0.965, f"{text} {unit}", transform=ax.transAxes, ha="right", va="top", fontsize=7,
                color="#a44" if not hidden else "#777777", zorder=7,
                bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.7})
    return still


def _marks(axes: Sequence[Axes], row: Row, torque: bool, size: tuple[float, float]) -> None:
    """Each violation: a red cross at its worst point (a red line for a jump) and its line of text."""
    texts: dict[int, list[str]] = {}
    for m in row.marks:
        c = {"position": 0, "velocity": 1, "acceleration": 1, "torque": 2}[m.kind]
        if c == 2 and not torque:
            continue
        ax = axes[c]
        texts.setdefault(c, []).append(m.text)
        if m.jump:
            ax.axvline(m.time, color=VIOLATION_COLOUR, lw=1.6, alpha=0.8, zorder=4,
                       gid=f"violation:{m.kind}")
            continue
        if m.point is not None:
            x, y = m.point
        elif m.kind == "acceleration":   # where the velocity changes too fast: mark the velocity curve
            x, y = m.time, float(np.interp(m.time, row.t, row.velocity))
        else:
            x, y = m.time, m.value
        ax.plot([x], [y], ls="none", marker="X", ms=9, mfc=VIOLATION_COLOUR, mec="white", mew=0.8,
                zorder=8, gid=f"violation:{m.kind}")
    for c, lines in texts.items():
        ax = axes[c]
        x, y, ha, va = _free_corner(ax, lines, size)
        ax.text(x, y, "\n".join(lines), transform=ax.transAxes, ha=ha, va=va, fontsize=7,
                color=VIOLATION_COLOUR, zorder=9,
                bbox={"boxstyle": "round,pad=0.25", "fc": "white", "ec": VIOLATION_COLOUR, "alpha": 0.85})


def _free_corner(ax: Axes, lines: Sequence[str], size: tuple[float, float]) -> tuple[float, float, str, str]:
    """The corner (not the top right, where the limits are named) whose box of this text covers the
    fewest points of the lines drawn: axes coordinates and alignment for ``ax.text``. ``size``: the
    figure's width and height (inches)."""
    fig_width, fig_height = size
    width_in = ax.get_position().width * fig_width
    height_in = ax.get_position().height * fig_height
    w = min(1.0, max(len(s) for s in lines) * 0.052 / max(width_in, 1e-3))     # 7 pt text, in axes units
    h = min(1.0, (0.11 * len(lines) + 0.04) / max(height_in, 1e-3))
    points = [ax.transLimits.transform(np.asarray(line.get_xydata())) for line in ax.get_lines()
              if line.get_gid() and np.size(line.get_xdata())]        # curves and keys, not the rules
    xy = np.concatenate(points) if points else np.empty((0, 2))
    corners = [(0.006, 0.965, "left", "top"), (0.006, 0.035, "left", "bottom"), (0.994, 0.035, "right", "bottom")]

    def covered(corner) -> int:
        x, y, ha, va = corner
        x0 = x if ha == "left" else x - w
        y0 = y - h if va == "top" else y
        return int(np.sum((xy[:, 0] >= x0) & (xy[:, 0] <= x0 + w) & (xy[:, 1] >= y0) & (xy[:, 1] <= y0 + h)))

    return min(corners, key=covered)


def _legend(preview: Preview, colours: dict) -> list:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles: list = [Line2D([], [], color=colours[m], lw=2, label=m) for m in preview.methods]
    handles.append(Line2D([], [], color=HOLD_COLOUR, lw=1.2, label="hold"))
    used = {k.ease for row in preview.rows for k in row.keys}
    for ease, (marker, text) in EASE_MARKERS.items():
        if ease is None or ease in used:
            handles.append(Line2D([], [], ls="none", marker=marker, ms=6.5, mfc="white", mec="black",
                                  label=text))
    if any(row.keyed is not None for row in preview.rows):
        handles.append(Line2D([], [], color=KEYED_COLOUR, lw=0.9, ls=KEYED_STYLE,
                              label="as keyed (before modifiers and layers)"))
    if any(row.limits is not None for row in preview.rows):
        handles.append(Patch(fc=LIMIT_FILL, ec=LIMIT_LINE, ls="--", label="beyond the robot's limits"))
    kinds = {p.kind for row in preview.rows for p in row.played}
    if kinds:
        what = [name for kind, name in (("easing in", "slow-in"), ("easing out", "slow-out")) if kind in kinds]
        text = "as played: " + " and ".join(([" / ".join(what) + " of the clock"] if what else []) +
                                            (["loop join"] if "loop join" in kinds else []))
        handles.append(Line2D([], [], color=PLAYED_COLOUR, lw=1.4, ls=":", label=text))
    if any(row.marks for row in preview.rows):
        handles.append(Line2D([], [], color=VIOLATION_COLOUR, lw=2.6, marker="X", ms=8, mec="white",
                              label="violation (worst point)"))
    if preview.recorded_label is not None:
        note = f" {preview.recorded_note}" if preview.recorded_note else ""
        handles.append(Line2D([], [], color=REFERENCE_COLOUR, lw=0.9, ls=(0, (4, 2.5)),
                              label=preview.recorded_label))
        handles.append(Line2D([], [], color=MEASURED_COLOUR, lw=1.2, label=f"run: measured{note}"))
    return handles


def _legend_layout(handles: list, width: float) -> tuple[list, int, int]:
    """One row of legend entries if they fit the figure's width (inches), else rows read left to right
    (matplotlib fills a legend column by column, so the entries are reordered and padded).

    Returns the handles, the number of columns and of rows."""
    from matplotlib.lines import Line2D

    need = sum(0.62 + 0.068 * len(h.get_label()) for h in handles)     # 8.5 pt text, handle and spacing
    rows = max(1, math.ceil(need / (0.92 * width)))
    if rows == 1:
        return handles, len(handles), 1
    ncol = math.ceil(len(handles) / rows)
    padded = handles + [Line2D([], [], ls="none", label=" ")] * (rows * ncol - len(handles))
    return [padded[r * ncol + c] for c in range(ncol) for r in range(rows)], ncol, rows


def _num(x: float) -> str:
    return f"{x:.4g}".replace("-", "−")
