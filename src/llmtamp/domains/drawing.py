"""Top-down pictures of 2.5D scenes (PIL only, so pictures need no plotting stack) and animated GIFs.

API:

- ``Canvas(bounds=(xmin, ymin, xmax, ymax), width_px=900, title="")``: a world-to-pixel mapping (y up) with
  a light metre grid. Drawing calls take world coordinates and a colour (a name, ``#rrggbb`` or an RGB(A)
  tuple; ``alpha`` in [0, 1] makes fills translucent):

  - ``box(Box, fill, outline="black", alpha=1.0, label=None)``
  - ``disc(Disc, ...)``, ``polygon(Polygon or (N, 2) array, ...)``, ``shape(any of those, ...)``
  - ``polyline(points (N, 2), color, width=2, label=None, arrow=False)``: paths, trajectories
  - ``point(x, y, color, radius_px=4, label=None)``, ``heading(x, y, yaw, length, color)``: base poses
  - ``text(x, y, text, color="black")``, ``caption(text)``: text under the title, wrapped to the width (at most
    three lines; what does not fit ends in "...")
  - ``legend(entries)``: a key in a band added under the drawing, each entry ``(kind, label, colour)`` or
    ``(kind, label, fill, outline)`` with kind ``box`` (a swatch), ``line`` (a path) or ``dot`` (a point)
  - ``image() -> PIL.Image.Image``, ``save(path) -> Path`` (PNG)

- ``write_gif(path, frames, duration_ms=500) -> Path``: an animated GIF from PIL images (e.g. one Canvas per
  plan step); the last frame is held three times longer.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image, ImageColor, ImageDraw, ImageFont

from llmtamp.geometry.shapes import Box, Disc, Polygon

Color = str | tuple[int, ...]

_TITLE_PX = 40
_PAD_PX = 34
_CAPTION_LINES = 3  # caption lines fit between the title and the drawing (the title band plus the top padding)


def _caption_y(line: int) -> int:
    return 24 + 15 * line


def _rgba(color: Color, alpha: float = 1.0) -> tuple[int, int, int, int]:
    rgb = ImageColor.getrgb(color) if isinstance(color, str) else tuple(color)
    base_alpha = rgb[3] if len(rgb) == 4 else 255
    return (int(rgb[0]), int(rgb[1]), int(rgb[2]), int(round(base_alpha * max(0.0, min(1.0, alpha)))))


def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1 has no sized default font
        return ImageFont.load_default()


def _grid_step(span: float) -> float:
    for step in (0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 5.0):
        if span / step <= 12:
            return step
    return 10.0


class Canvas:
    """A top-down drawing surface in world coordinates (metres, y up)."""

    def __init__(self, bounds: tuple[float, float, float, float], width_px: int = 900, title: str = ""):
        xmin, ymin, xmax, ymax = (float(b) for b in bounds)
        if not (xmax > xmin and ymax > ymin):
            raise ValueError(f"empty drawing bounds {bounds}")
        self.bounds = (xmin, ymin, xmax, ymax)
        self.scale = (width_px - 2 * _PAD_PX) / (xmax - xmin)
        height_px = int(round((ymax - ymin) * self.scale)) + 2 * _PAD_PX + _TITLE_PX
        self._img = Image.new("RGB", (width_px, height_px), "white")
        self._draw = ImageDraw.Draw(self._img, "RGBA")
        self._font = _font(13)
        self._small = _font(10)
        self._caption_x = float(_PAD_PX)
        self._caption_line = 0
        if title:
            self._draw.text((_PAD_PX, 6), title, fill="black", font=_font(16))
        self._grid()

    # -------------------------------------------------------------------- coordinates
    def px(self, x: float, y: float) -> tuple[float, float]:
        xmin, _, _, ymax = self.bounds
        return ((x - xmin) * self.scale + _PAD_PX, (ymax - y) * self.scale + _PAD_PX + _TITLE_PX)

    def _pts(self, points: np.ndarray) -> list[tuple[float, float]]:
        return [self.px(float(x), float(y)) for x, y in np.asarray(points, dtype=float).reshape(-1, 2)]

    def _grid(self) -> None:
        xmin, ymin, xmax, ymax = self.bounds
        step = _grid_step(max(xmax - xmin, ymax - ymin))
        for x in np.arange(math.ceil(xmin / step) * step, xmax + 1e-9, step):
            (px0, py0), (_, py1) = self.px(x, ymin), self.px(x, ymax)
            self._draw.line([(px0, py0), (px0, py1)], fill=(225, 225, 225, 255), width=1)
            self._draw.text((px0 - 8, py0 + 4), f"{x:g}", fill="gray", font=self._small)
        for y in np.arange(math.ceil(ymin / step) * step, ymax + 1e-9, step):
            (px0, py0), (px1, _) = self.px(xmin, y), self.px(xmax, y)
            self._draw.line([(px0, py0), (px1, py0)], fill=(225, 225, 225, 255), width=1)
            self._draw.text((px0 - 28, py0 - 6), f"{y:g}", fill="gray", font=self._small)
        self._draw.rectangle([self.px(xmin, ymax), self.px(xmax, ymin)], outline=(160, 160, 160, 255))

    # -------------------------------------------------------------------- primitives
    def polygon(
        self,
        shape: Polygon | np.ndarray,
        fill: Color | None,
        outline: Color | None = "black",
        alpha: float = 1.0,
        label: str | None = None,
        width: int = 1,
    ) -> None:
        vertices = shape.vertices if isinstance(shape, Polygon) else np.asarray(shape, dtype=float)
        self._draw.polygon(
            self._pts(vertices),
            fill=None if fill is None else _rgba(fill, alpha),
            outline=None if outline is None else _rgba(outline),
            width=width,
        )
        if label:
            cx, cy = vertices.mean(axis=0)
            self.text(float(cx), float(cy), label)

    def box(self, box: Box, fill: Color | None, outline: Color | None = "black", alpha: float = 1.0,
            label: str | None = None, width: int = 1) -> None:
        self.polygon(box.corners(), fill, outline, alpha, None, width)
        if label:
            self.text(box.x, box.y, label)

    def disc(self, disc: Disc, fill: Color | None, outline: Color | None = "black", alpha: float = 1.0,
             label: str | None = None, width: int = 1) -> None:
        (x0, y0), (x1, y1) = self.px(disc.x - disc.r, disc.y + disc.r), self.px(disc.x + disc.r, disc.y - disc.r)
        self._draw.ellipse(
            [x0, y0, x1, y1],
            fill=None if fill is None else _rgba(fill, alpha),
            outline=None if outline is None else _rgba(outline),
            width=width,
        )
        if label:
            self.text(disc.x, disc.y, label)

    def shape(self, shape: Box | Disc | Polygon, fill: Color | None, outline: Color | None = "black",
              alpha: float = 1.0, label: str | None = None, width: int = 1) -> None:
        if isinstance(shape, Box):
            self.box(shape, fill, outline, alpha, label, width)
        elif isinstance(shape, Disc):
            self.disc(shape, fill, outline, alpha, label, width)
        else:
            self.polygon(shape, fill, outline, alpha, label, width)

    def polyline(self, points: np.ndarray, color: Color, width: int = 2, label: str | None = None,
                 arrow: bool = False, alpha: float = 1.0) -> None:
        pts = self._pts(points)
        if len(pts) >= 2:
            self._draw.line(pts, fill=_rgba(color, alpha), width=width, joint="curve")
        if arrow and len(pts) >= 2:
            self._arrow_head(pts[-2], pts[-1], _rgba(color, alpha))
        if label and pts:
            mid = np.asarray(points, dtype=float).reshape(-1, 2)[len(pts) // 2]
            self.text(float(mid[0]), float(mid[1]), label, color=color)

    def _arrow_head(self, a: tuple[float, float], b: tuple[float, float], color: tuple) -> None:
        ang = math.atan2(b[1] - a[1], b[0] - a[0])
        size = 9.0
        left = (b[0] - size * math.cos(ang - 0.45), b[1] - size * math.sin(ang - 0.45))
        right = (b[0] - size * math.cos(ang + 0.45), b[1] - size * math.sin(ang + 0.45))
        self._draw.polygon([b, left, right], fill=color)

    def point(self, x: float, y: float, color: Color, radius_px: float = 4, label: str | None = None) -> None:
        px, py = self.px(x, y)
        self._draw.ellipse([px - radius_px, py - radius_px, px + radius_px, py + radius_px], fill=_rgba(color))
        if label:
            self._draw.text((px + radius_px + 2, py - 6), label, fill=_rgba(color), font=self._font)

    def heading(self, x: float, y: float, yaw: float, length: float, color: Color, width: int = 2) -> None:
        end = np.array([[x, y], [x + length * math.cos(yaw), y + length * math.sin(yaw)]])
        self.polyline(end, color, width=width, arrow=True)

    def text(self, x: float, y: float, text: str, color: Color = "black") -> None:
        px, py = self.px(x, y)
        left, top, right, bottom = self._draw.textbbox((0, 0), text, font=self._font)
        self._draw.text((px - (right - left) / 2, py - (bottom - top) / 2 - top), text, fill=_rgba(color),
                        font=self._font)

    def caption(self, text: str) -> None:
        """Text under the title; successive captions continue the line, wrapping at words onto at most
        _CAPTION_LINES lines (the space above the drawing); the rest is cut with "..."."""
        right = self._img.width - _PAD_PX
        for word in text.split(" "):
            if not word:
                continue
            width = self._draw.textlength(word, font=self._font)
            if self._caption_x + width > right and self._caption_x > _PAD_PX:
                if self._caption_line + 1 >= _CAPTION_LINES:
                    self._draw.text((min(self._caption_x, right - 16), _caption_y(self._caption_line)), "...",
                                    fill="dimgray", font=self._font)
                    self._caption_x = float(right)  # full: later captions add nothing
                    return
                self._caption_line += 1
                self._caption_x = float(_PAD_PX)
            while width > right - self._caption_x and len(word) > 1:  # one word wider than the canvas
                word = word[:-2] + "\u2026"
                width = self._draw.textlength(word, font=self._font)
            self._draw.text((self._caption_x, _caption_y(self._caption_line)), word, fill="dimgray", font=self._font)
            self._caption_x += width + self._draw.textlength(" ", font=self._font)
        self._caption_x += 14

    def legend(self, entries: Sequence[tuple]) -> None:
        """A key under the drawing: the image grows by a band of rows of swatches with their labels."""
        swatch, gap, row_h = 22, 16, 20
        right = self._img.width - _PAD_PX
        placed, x, row = [], float(_PAD_PX), 0
        for entry in entries:
            width = swatch + 6 + self._draw.textlength(entry[1], font=self._font)
            if x + width > right and x > _PAD_PX:
                x, row = float(_PAD_PX), row + 1
            placed.append((x, row, entry))
            x += width + gap
        top = self._img.height
        grown = Image.new("RGB", (self._img.width, top + (row + 1) * row_h + 12), "white")
        grown.paste(self._img, (0, 0))
        self._img, self._draw = grown, ImageDraw.Draw(grown, "RGBA")
        for x, row, (kind, label, *colours) in placed:
            y = top + 4 + row * row_h
            fill, outline = colours[0], colours[1] if len(colours) > 1 else "black"
            if kind == "line":
                self._draw.line([(x, y + 8), (x + swatch, y + 8)], fill=_rgba(fill), width=3)
            elif kind == "dot":
                self._draw.ellipse([x + swatch / 2 - 4, y + 4, x + swatch / 2 + 4, y + 12], fill=_rgba(fill))
            else:
                self._draw.rectangle([x, y + 1, x + swatch, y + 15], fill=None if fill is None else _rgba(fill),
                                     outline=None if outline is None else _rgba(outline), width=2 if fill is None else 1)
            self._draw.text((x + swatch + 6, y + 1), label, fill="black", font=self._font)

    # -------------------------------------------------------------------- output
    def image(self) -> Image.Image:
        return self._img.copy()

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self._img.save(path, format="PNG")
        return path


def write_gif(path: str | Path, frames: Sequence[Image.Image], duration_ms: int = 500) -> Path:
    """Animated GIF of `frames` (looping); the last frame is held three times longer."""
    if not frames:
        raise ValueError("a GIF needs at least one frame")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    size = frames[0].size
    images = [f.convert("RGB").resize(size) if f.size != size else f.convert("RGB") for f in frames]
    # to GIF's palette by octree: the default (median cut) took 5.7 of a packing-3 solve's 12.7 s (37 frames);
    # the drawings are flat colours, which 256 octree colours keep
    images = [im.quantize(colors=256, method=Image.Quantize.FASTOCTREE) for im in images]
    durations = [duration_ms] * (len(images) - 1) + [3 * duration_ms]
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:], duration=durations, loop=0)
    return path
