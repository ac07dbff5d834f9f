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


def _ink_columns(img: Image.Image, top: int, bottom: int) -> list[int]:
    """x of every column holding a non-white pixel between rows top and bottom."""
    a = np.asarray(img.convert("RGB"))[top:bottom]
    return [int(x) for x in np.nonzero((a < 250).any(axis=2).any(axis=0))[0]]


def test_a_long_caption_wraps_inside_the_canvas_and_ends_in_dots():
    c = Canvas((0.0, 0.0, 1.0, 1.0), width_px=300, title="t")
    c.caption("posts/lander block sight lines; walls, divider, mounds (0.1 m) do not")
    c.caption("move(v0, q(v0: 1.80, -1.70, -3.06), t(v0: 4 wps, 2.76 m), q(v0: 1.14, 0.98, 2.06)) " * 3)
    img = c.image()
    cols = _ink_columns(img, 22, 70)  # the caption lines, between the title and the drawing
    assert cols and max(cols) < 300 - 20  # nothing cut at the right edge: it wrapped
    assert _ink_columns(img, 52, 70)  # a third line was used


def test_legend_adds_a_band_with_swatches_and_labels():
    c = Canvas((0.0, 0.0, 1.0, 1.0), width_px=300)
    height = c.image().height
    c.legend([("box", "goal region: plate", "limegreen", "dimgray"), ("line", "base path", "royalblue"),
              ("dot", "base stop", "navy"), ("box", "final pose", None, "darkorange")])
    img = c.image().convert("RGB")
    assert img.height > height + 30  # two rows: the four entries do not fit in 300 px
    band = np.asarray(img)[height:]
    assert ((band == (50, 205, 50)).all(axis=2)).any()  # the limegreen swatch is drawn
    assert max(_ink_columns(img, height, img.height)) < 300 - 20


def test_plan_picture_has_a_legend_and_draws_green1_green(tmp_path):
    from llmtamp.domains import make_domain
    from llmtamp.domains.pick_place.render import block_fill

    domain = make_domain("blocked", 0)
    scene = domain.scene
    assert block_fill(scene.blocks["green1"]) == "seagreen" and block_fill(scene.blocks["red"]) == "firebrick"
    plain = Image.open(domain.render(tmp_path / "scene.png"))
    assert plain.height > 0
    canvas_height = Canvas(scene.view, width_px=1000, title="x").image().height
    img = np.asarray(plain.convert("RGB"))
    band = img[canvas_height:canvas_height + 60]  # the legend band under the main view
    assert ((band == (46, 139, 87)).all(axis=2)).any()  # seagreen swatch for green1, green2
