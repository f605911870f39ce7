"""Draw the FMUs' icons with their terminals into docs/img (the pictures the README shows).

The FMUs themselves get their icons at build time from the same drawing (tmpjump.fmi.icons); this
script writes, for each model, ``<Model>.svg`` and ``<Model>.png``: the icon with the terminals'
pictures placed where ``terminalsAndIcons.xml`` puts them. Run it after changing a drawing or a
terminal's place (tests/test_terminals.py compares docs/img with the drawing)::

    python tools/draw_icons.py [--out docs/img]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tmpjump.fmi import icons, interface


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "docs" / "img",
                        help="folder to write into (default docs/img)")
    out = parser.parse_args().out
    out.mkdir(parents=True, exist_ok=True)
    for model in interface.MODELS:
        (out / f"{model}.svg").write_text(icons.overview_svg(model))
        (out / f"{model}.png").write_bytes(icons.overview_png(model))
        print(out / f"{model}.svg", out / f"{model}.png")


if __name__ == "__main__":
    main()
