"""The FMUs' icons, drawn from the model's geometry, as SVG and PNG.

One drawing (a list of :class:`Shape` in the icon's coordinate system of
:data:`tmpjump.fmi.terminals.COORDINATES`, y up) is written twice: as SVG text and rasterised to a
PNG by matplotlib's Agg renderer (no text, so no fonts; no time stamp or software tag, so the bytes
depend only on the drawing and matplotlib's renderer).

The drawings (a side view, to the scale of the ``nonlinear`` preset whose values are the FMUs'
start values):

* TMPSpringDamper: the bellow between two plates. ``N`` unit cells of height ``H0 / N``; each cell's
  fold bulges out by ``(d / 2) cos(theta_M0)`` (two panels of slant ``d / 2`` at the resting
  main-fold angle); the plates are ``l + m + c`` wide (the main folds' crease length of a side).
* TMPJumper: the same bellow between the two masses m1 and m2 (blocks whose areas are in the ratio
  of the masses), m1 resting on the hatched ground.

The terminals are not part of the model's icon (FMI 3.0.2, 2.4.9.1.3: "the terminals should not be
visible in the image"); each terminal kind has its own small picture, placed by the importer at the
terminal's extent (Modelica's colours: translational flanges green, signals blue).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from tmpjump.fmi import interface, terminals
from tmpjump.model.presets import preset_jumper

Point = tuple[float, float]

GREEN = "#007f00"   # Modelica.Mechanics.Translational flanges
BLUE = "#0000ff"    # Modelica.Blocks signals
GREY = "#808080"
PAPER = "#f4ead2"   # the folded sheet
INK = "#4d3a1a"
STEEL = "#a0a8b0"
WHITE = "#ffffff"
NONE = "none"

ICON_PIXELS = 200
"""Width and height of the model icons' PNG (FMI recommends no size; 100 px is what checkers ask for)."""
TERMINAL_PIXELS = 40


@dataclass(frozen=True)
class Shape:
    """A closed polygon (``closed``) or an open polyline, in icon coordinates.

    ``width`` is the stroke width in icon units (``0``: no stroke); ``fill`` a colour or ``"none"``.
    """

    points: tuple[Point, ...]
    fill: str = NONE
    stroke: str = NONE
    width: float = 0.0
    closed: bool = True


def _rect(x1: float, y1: float, x2: float, y2: float, **style: object) -> Shape:
    return Shape(((x1, y1), (x2, y1), (x2, y2), (x1, y2)), **style)  # type: ignore[arg-type]


@dataclass(frozen=True)
class BellowGeometry:
    """The side view of the bellow, in metres: cells, cell height, fold bulge and plate width."""

    cells: int
    cell_height: float
    bulge: float
    plate_width: float

    @property
    def height(self) -> float:
        """The resting height H0, m."""
        return self.cells * self.cell_height


def bellow_geometry(preset: str = interface.DEFAULT_PRESET) -> BellowGeometry:
    """The drawn geometry of ``preset``'s bellow at rest (module docstring)."""
    jumper = preset_jumper(preset)
    design = jumper.design
    return BellowGeometry(cells=int(design.N), cell_height=jumper.H0 / design.N,
                          bulge=0.5 * design.d * math.cos(design.theta_M0),
                          plate_width=design.l + design.m + design.c)


def _bellow(geometry: BellowGeometry, bottom: float, top: float, scale: float) -> list[Shape]:
    """The folded sheet between heights ``bottom`` and ``top`` (icon units), centred on x = 0."""
    half = 0.5 * geometry.plate_width * scale
    bulge = geometry.bulge * scale
    cell = (top - bottom) / geometry.cells
    right: list[Point] = [(half, bottom)]
    for k in range(geometry.cells):
        right += [(half + bulge, bottom + (k + 0.5) * cell), (half, bottom + (k + 1) * cell)]
    left = [(-x, y) for x, y in reversed(right)]
    outline = Shape(tuple(right + left), fill=PAPER, stroke=INK, width=2.0)
    folds = [Shape(((-x, y), (x, y)), stroke=INK, width=1.0, closed=False)
             for x, y in right[1:-1]]  # the main folds seen edge-on
    return [outline, *folds]


def spring_damper_drawing(preset: str = interface.DEFAULT_PRESET) -> list[Shape]:
    """TMPSpringDamper's icon: the bellow between two plates."""
    g = bellow_geometry(preset)
    plate = 12.0
    bottom, top = -88.0 + plate, 88.0 - plate
    scale = (top - bottom) / g.height
    half_plate = 0.5 * g.plate_width * scale + g.bulge * scale + 6.0
    return [_rect(-half_plate, -88.0, half_plate, bottom, fill=STEEL, stroke=INK, width=2.0),
            _rect(-half_plate, top, half_plate, 88.0, fill=STEEL, stroke=INK, width=2.0),
            *_bellow(g, bottom, top, scale)]


def jumper_drawing(preset: str = interface.DEFAULT_PRESET) -> list[Shape]:
    """TMPJumper's icon: the bellow between the masses m1 (on the ground) and m2."""
    g = bellow_geometry(preset)
    jumper = preset_jumper(preset)
    ground = -80.0
    block = 18.0  # height of the lighter mass's block; widths in the ratio of the masses
    bottom, top = ground + block, 88.0 - block
    scale = (top - bottom) / g.height
    base = 0.5 * g.plate_width * scale + g.bulge * scale + 8.0
    lighter = min(jumper.m1, jumper.m2)
    half1, half2 = base * jumper.m1 / lighter, base * jumper.m2 / lighter
    hatch = [Shape(((x, ground), (x - 10.0, ground - 12.0)), stroke=INK, width=1.5, closed=False)
             for x in range(-80, 100, 16)]
    return [Shape(((-95.0, ground), (95.0, ground)), stroke=INK, width=2.5, closed=False), *hatch,
            _rect(-half1, ground, half1, bottom, fill=STEEL, stroke=INK, width=2.0),
            _rect(-half2, top, half2, 88.0, fill=STEEL, stroke=INK, width=2.0),
            *_bellow(g, bottom, top, scale)]


MODEL_DRAWINGS = {interface.SPRING: spring_damper_drawing, interface.JUMPER: jumper_drawing}


def terminal_drawing(icon: str) -> list[Shape]:
    """The picture of a terminal kind (an ``iconBaseName`` of :mod:`tmpjump.fmi.terminals`)."""
    if icon == "flange_a":  # Modelica's Flange_a: a filled green square
        return [_rect(-90, -90, 90, 90, fill=GREEN, stroke=GREEN, width=10.0)]
    if icon == "flange_b":  # Flange_b: the same square, open
        return [_rect(-85, -85, 85, 85, fill=WHITE, stroke=GREEN, width=20.0)]
    if icon == "signal_input":  # RealInput: a filled blue triangle pointing into the block
        return [Shape(((-90, 90), (90, 0), (-90, -90)), fill=BLUE, stroke=BLUE, width=8.0)]
    if icon == "signal_output":  # RealOutput: an open blue triangle pointing out of the block
        return [Shape(((-85, 85), (85, 0), (-85, -85)), fill=WHITE, stroke=BLUE, width=14.0)]
    if icon == "parameters":  # parameters: a grey diamond
        return [Shape(((0, 90), (90, 0), (0, -90), (-90, 0)), fill=GREY, stroke=GREY, width=8.0)]
    raise KeyError(f"no drawing for the terminal icon {icon!r}")


def _num(x: float) -> str:
    return f"{x:.3f}".rstrip("0").rstrip(".")


def svg(shapes: list[Shape], extent: tuple[float, float, float, float] = terminals.COORDINATES) -> str:
    """The drawing as SVG; the viewport maps (x1, y1) to the lower left corner, (x2, y2) to the upper right."""
    x1, y1, x2, y2 = extent
    w, h = x2 - x1, y2 - y1
    body = []
    for s in shapes:
        points = " ".join(f"{_num(x)},{_num(y)}" for x, y in s.points)
        tag = "polygon" if s.closed else "polyline"
        stroke = f' stroke={quoteattr(s.stroke)} stroke-width="{_num(s.width)}" stroke-linejoin="round"' \
            if s.width > 0 and s.stroke != NONE else ""
        body.append(f'    <{tag} points="{points}" fill={quoteattr(s.fill)}{stroke}/>')
    return "\n".join([
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_num(w)}" height="{_num(h)}" '
        f'viewBox="{_num(x1)} {_num(-y2)} {_num(w)} {_num(h)}">',
        '  <g transform="scale(1,-1)">', *body, "  </g>", "</svg>", ""])


def png(shapes: list[Shape], pixels: int,
        extent: tuple[float, float, float, float] = terminals.COORDINATES) -> bytes:
    """The drawing as a ``pixels`` x ``pixels`` PNG with a transparent background."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon

    dpi = 100
    figure = Figure(figsize=(pixels / dpi, pixels / dpi), dpi=dpi)
    FigureCanvasAgg(figure)
    axes = figure.add_axes((0.0, 0.0, 1.0, 1.0))
    x1, y1, x2, y2 = extent
    axes.set_xlim(x1, x2)
    axes.set_ylim(y1, y2)
    axes.set_axis_off()
    points_per_unit = pixels / (x2 - x1) * 72.0 / dpi  # a stroke of `width` units, in points
    for s in shapes:
        patch = Polygon(list(s.points), closed=s.closed, joinstyle="round",
                        facecolor=s.fill if s.closed else NONE,
                        edgecolor=s.stroke if s.width > 0 else NONE,
                        linewidth=s.width * points_per_unit)
        axes.add_patch(patch)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi, transparent=True, metadata={"Software": None})
    return buffer.getvalue()


def model_icon(model: str) -> tuple[str, bytes]:
    """(SVG text, PNG bytes) of ``model``'s icon."""
    shapes = MODEL_DRAWINGS[model]()
    return svg(shapes), png(shapes, ICON_PIXELS)


def icon_entries(model: str, fmi: int) -> dict[str, bytes]:
    """The FMU archive members of the icons: FMI 3 ``terminalsAndIcons/`` (model and terminal
    pictures), FMI 2 ``model.png`` at the archive root (the convention FMI 2 importers read)."""
    svg_text, png_bytes = model_icon(model)
    if fmi == 2:
        return {"model.png": png_bytes}
    entries = {"terminalsAndIcons/icon.svg": svg_text.encode(), "terminalsAndIcons/icon.png": png_bytes}
    for name in terminals.terminal_icon_names(model):
        shapes = terminal_drawing(name)
        entries[f"terminalsAndIcons/{name}.svg"] = svg(shapes).encode()
        entries[f"terminalsAndIcons/{name}.png"] = png(shapes, TERMINAL_PIXELS)
    return entries


def terminals_and_icons_entries(model: str) -> dict[str, bytes]:
    """Every ``terminalsAndIcons/`` member of ``model``'s FMI 3 FMU: the XML and the pictures."""
    entries = icon_entries(model, 3)
    entries[terminals.XML_PATH] = terminals.terminals_and_icons_xml(model).encode()
    return entries


OVERVIEW_EXTENT = (-120.0, -120.0, 120.0, 120.0)
"""The overview's extent: the icon's and the terminals' placed just outside it."""


def overview_drawing(model: str) -> list[Shape]:
    """The icon with each terminal's picture placed at its extent, as an importer would show the FMU."""
    shapes = list(MODEL_DRAWINGS[model]())
    for t in terminals.TERMINALS[model]:
        tx1, ty1, tx2, ty2 = t.extent
        sx, sy = (tx2 - tx1) / 200.0, (ty2 - ty1) / 200.0  # a terminal's picture spans -100 ... 100
        cx, cy = (tx1 + tx2) / 2.0, (ty1 + ty2) / 2.0
        for s in terminal_drawing(t.icon):
            shapes.append(Shape(tuple((cx + x * sx, cy + y * sy) for x, y in s.points), s.fill, s.stroke,
                                s.width * sx, s.closed))
    return shapes


def overview_svg(model: str) -> str:
    """:func:`overview_drawing` as SVG (docs/img, shown in the README)."""
    return svg(overview_drawing(model), OVERVIEW_EXTENT)


def overview_png(model: str, pixels: int = 240) -> bytes:
    """:func:`overview_drawing` as PNG."""
    return png(overview_drawing(model), pixels, OVERVIEW_EXTENT)
