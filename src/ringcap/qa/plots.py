"""Plots as inline SVG (no plotting library, no files): heatmaps (a PNG raster inside an SVG with axes and a colour
key) and time series (polylines)."""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass
from typing import Mapping, Sequence

import cv2
import numpy as np

NAN_RGB = (235, 235, 235)
LEFT, RIGHT, TOP, BOTTOM = 110, 90, 22, 30  # SVG margins, user units (~px)


@dataclass(frozen=True)
class Category:
    """One value of a categorical heatmap: its label and colour (``#rrggbb``)."""

    label: str
    colour: str


def pool_columns(values: np.ndarray, max_columns: int) -> tuple[np.ndarray, np.ndarray]:
    """(R, T) -> ((R, T') with T' <= max_columns, (T',) first column index of each bin): NaN-aware max over bins,
    so a single bad frame still shows in a long bout."""
    values = np.asarray(values, dtype=np.float64)
    n = values.shape[1]
    if n <= max_columns:
        return values, np.arange(n)
    edges = np.linspace(0, n, max_columns + 1).astype(int)
    pooled = np.full((values.shape[0], max_columns), np.nan)
    for i, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        chunk = values[:, a:max(b, a + 1)]
        has = np.isfinite(chunk).any(axis=1)
        pooled[has, i] = np.nanmax(chunk[has], axis=1)
    return pooled, edges[:-1]


def _png_data_uri(rgb: np.ndarray) -> str:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb.astype(np.uint8), cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError("PNG encoding failed")
    return "data:image/png;base64," + base64.b64encode(buf.tobytes()).decode("ascii")


def _hex_rgb(colour: str) -> tuple[int, int, int]:
    return tuple(int(colour[i:i + 2], 16) for i in (1, 3, 5))  # type: ignore[return-value]


def colourise(values: np.ndarray, vmin: float, vmax: float) -> np.ndarray:
    """(R, T) -> (R, T, 3) uint8 RGB, viridis over [vmin, vmax], NaN light grey."""
    span = max(vmax - vmin, 1e-12)
    scaled = np.clip((np.nan_to_num(values, nan=vmin) - vmin) / span, 0.0, 1.0)
    levels = np.round(scaled * 255).astype(np.uint8).reshape(scaled.shape[0], -1)  # applyColorMap wants 2D
    bgr = cv2.applyColorMap(levels, cv2.COLORMAP_VIRIDIS)
    rgb = bgr[..., ::-1].copy()
    rgb[~np.isfinite(values)] = NAN_RGB
    return rgb


def _frame_ticks(frames: np.ndarray, columns: np.ndarray, width: float) -> str:
    if frames.size == 0:
        return ""
    n = len(columns)
    out = []
    for k in np.unique(np.round(np.linspace(0, n - 1, min(6, n))).astype(int)):
        x = LEFT + (k + 0.5) * width / n
        out.append(f"<line x1='{x:.1f}' x2='{x:.1f}' y1='0' y2='4' class='tick'/>"
                   f"<text x='{x:.1f}' y='16' text-anchor='middle'>{int(frames[columns[k]])}</text>")
    return "".join(out)


def heatmap_svg(values: np.ndarray, row_labels: Sequence[str], frames: np.ndarray, title: str, *,
                unit: str = "", vmin: float | None = None, vmax: float | None = None,
                categories: Mapping[int, Category] | None = None, max_columns: int = 600,
                width: int = 760, row_height: int = 11) -> str:
    """An (R, T) array over frames as an SVG heatmap (rows labelled, frame axis below, colour key on the right).

    Continuous: viridis from ``vmin`` to ``vmax`` (default: the finite range), NaN grey. Categorical: integer codes
    -> :class:`Category` colours; pooling over long bouts keeps the highest code, so order codes by severity.
    """
    values = np.asarray(values, dtype=np.float64)
    pooled, columns = pool_columns(values, max_columns)
    if categories:
        rgb = np.full(pooled.shape + (3,), NAN_RGB, np.uint8)
        for code, cat in categories.items():
            rgb[pooled == code] = _hex_rgb(cat.colour)
    else:
        finite = pooled[np.isfinite(pooled)]
        lo = float(vmin) if vmin is not None else (float(finite.min()) if finite.size else 0.0)
        hi = float(vmax) if vmax is not None else (float(finite.max()) if finite.size else 1.0)
        rgb = colourise(pooled, lo, hi)
    plot_h = row_height * len(row_labels)
    total_w, total_h = LEFT + width + RIGHT, TOP + plot_h + BOTTOM
    rows = "".join(f"<text x='{LEFT - 4}' y='{TOP + (i + 0.75) * row_height:.1f}' text-anchor='end'>"
                   f"{html.escape(label)}</text>" for i, label in enumerate(row_labels))
    key_x = LEFT + width + 10
    if categories:
        key = "".join(f"<rect x='{key_x}' y='{TOP + 14 * i}' width='10' height='10' fill='{c.colour}'/>"
                      f"<text x='{key_x + 14}' y='{TOP + 14 * i + 9}'>{html.escape(c.label)}</text>"
                      for i, c in enumerate(categories.values()))
    else:
        ramp = colourise(np.linspace(hi, lo, 64)[:, None], lo, hi)
        key = (f"<image x='{key_x}' y='{TOP}' width='12' height='{plot_h}' preserveAspectRatio='none' "
               f"style='image-rendering:pixelated' href='{_png_data_uri(ramp)}'/>"
               f"<text x='{key_x + 16}' y='{TOP + 9}'>{hi:.3g}</text>"
               f"<text x='{key_x + 16}' y='{TOP + plot_h}'>{lo:.3g}</text>"
               f"<text x='{key_x + 16}' y='{TOP + plot_h / 2 + 4:.1f}'>{html.escape(unit)}</text>")
    image = (f"<image x='{LEFT}' y='{TOP}' width='{width}' height='{plot_h}' preserveAspectRatio='none' "
             f"style='image-rendering:pixelated' href='{_png_data_uri(rgb)}'/>")
    axis = f"<g transform='translate(0,{TOP + plot_h})'>{_frame_ticks(np.asarray(frames), columns, width)}</g>"
    return (f"<figure class='plot'><svg xmlns='http://www.w3.org/2000/svg' class='heatmap' "
            f"viewBox='0 0 {total_w} {total_h}' width='{total_w}' height='{total_h}'>"
            f"<text x='{LEFT}' y='14' class='title'>{html.escape(title)}</text>{rows}{image}{axis}{key}"
            f"<text x='{LEFT + width / 2}' y='{total_h - 2}' text-anchor='middle' class='muted'>frame</text>"
            f"</svg></figure>")


def timeseries_svg(frames: np.ndarray, series: Sequence[tuple[str, np.ndarray, str]], title: str, *,
                   unit: str = "", max_points: int = 1000, width: int = 760, height: int = 150) -> str:
    """Lines over frames: ``series`` = (label, (T,) values, ``#rrggbb``); NaN breaks a line. Long series are
    max-pooled to ``max_points``. The value axis spans 0 (or the lowest value, if negative) to the highest."""
    frames = np.asarray(frames)
    stacked = np.array([np.asarray(v, dtype=np.float64) for _, v, _ in series]).reshape(len(series), -1)
    pooled, columns = pool_columns(stacked, max_points)
    finite = pooled[np.isfinite(pooled)]
    lo = min(0.0, float(finite.min())) if finite.size else 0.0  # zero in view; negative values too (below floor)
    hi = float(finite.max()) if finite.size else 1.0
    hi = hi if hi > lo else lo + 1.0
    n = max(pooled.shape[1], 1)
    lines = []
    for (label, _, colour), ys in zip(series, pooled):
        parts, current = [], []
        for k, y in enumerate(ys):
            if np.isfinite(y):
                current.append(f"{LEFT + (k + 0.5) * width / n:.1f},{TOP + height * (1 - (y - lo) / (hi - lo)):.1f}")
            elif current:
                parts.append(current)
                current = []
        parts.append(current)
        lines += [f"<polyline fill='none' stroke='{colour}' stroke-width='1.5' points='{' '.join(p)}'/>"
                  for p in parts if p]
    legend = "".join(f"<rect x='{LEFT + width + 10}' y='{TOP + 14 * i}' width='10' height='10' fill='{c}'/>"
                     f"<text x='{LEFT + width + 24}' y='{TOP + 14 * i + 9}'>{html.escape(label)}</text>"
                     for i, (label, _, c) in enumerate(series))
    total_w, total_h = LEFT + width + RIGHT, TOP + height + BOTTOM
    y_axis = (f"<text x='{LEFT - 4}' y='{TOP + 9}' text-anchor='end'>{hi:.3g}</text>"
              f"<text x='{LEFT - 4}' y='{TOP + height}' text-anchor='end'>{lo:.3g}</text>"
              f"<text x='{LEFT - 4}' y='{TOP + height / 2 + 4:.1f}' text-anchor='end'>{html.escape(unit)}</text>"
              f"<rect x='{LEFT}' y='{TOP}' width='{width}' height='{height}' class='frame'/>")
    axis = f"<g transform='translate(0,{TOP + height})'>{_frame_ticks(frames, columns, width)}</g>"
    return (f"<figure class='plot'><svg xmlns='http://www.w3.org/2000/svg' class='timeseries' "
            f"viewBox='0 0 {total_w} {total_h}' width='{total_w}' height='{total_h}'>"
            f"<text x='{LEFT}' y='14' class='title'>{html.escape(title)}</text>{y_axis}{''.join(lines)}{axis}"
            f"{legend}</svg></figure>")
