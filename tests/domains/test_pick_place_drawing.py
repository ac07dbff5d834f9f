"""The generic drawing layer writes real PNG/GIF files whose pixels reflect what was drawn."""

import numpy as np
import pytest
from PIL import Image

from llmtamp.domains.drawing import Canvas, write_gif
from llmtamp.geometry.shapes import Box, Disc, Polygon


def test_canvas_draws_shapes_where_they_are(tmp_path):
    c = Canvas((0.0, 0.0, 2.0, 1.0), width_px=400, title="t")
    c.box(Box.from_size(0.5, 0.5, 0.4, 0.4, 0, 1), fill="red", label="b")
    c.disc(Disc(1.5, 0.5, 0.1, 0, 1), fill=(0, 0, 255), alpha=0.5)
    c.polygon(Polygon(np.array([[1.0, 0.1], [1.2, 0.1], [1.1, 0.3]]), 0, 1), fill="green")
    c.polyline(np.array([[0.1, 0.9], [1.9, 0.9]]), "black", arrow=True, label="path")
    c.heading(0.2, 0.2, 0.0, 0.2, "purple")
    c.point(1.0, 0.6, "orange", label="q0")
    c.caption("cost 3.0")
    path = c.save(tmp_path / "sub" / "s.png")
    img = Image.open(path).convert("RGB")
    assert img.width == 400
    x, y = c.px(0.4, 0.4)
    assert img.getpixel((int(x), int(y))) == (255, 0, 0)
    x, y = c.px(1.5, 0.5)
    r, g, b = img.getpixel((int(x), int(y)))
    assert b > 200 and r < 200  # translucent blue over white
    x, y = c.px(1.9, 0.1)
    assert img.getpixel((int(x), int(y))) == (255, 255, 255)


def test_gif_has_every_frame(tmp_path):
    frames = []
    for i in range(3):
        c = Canvas((0, 0, 1, 1), width_px=200)
        c.box(Box.from_size(0.2 + 0.3 * i, 0.5, 0.1, 0.1, 0, 1), fill="blue")
        frames.append(c.image())
    path = write_gif(tmp_path / "a.gif", frames, duration_ms=100)
    gif = Image.open(path)
    assert gif.n_frames == 3
    with pytest.raises(ValueError):
        write_gif(tmp_path / "b.gif", [])
    with pytest.raises(ValueError):
        Canvas((0, 0, 0, 1))
