"""The ``pipeline`` command line: ``pipeline render``, ``pipeline info``."""

from __future__ import annotations

import argparse
import sys


def _render(args: argparse.Namespace) -> int:
    print(f"pipeline render: cannot render {args.scene} yet: scene files are not supported yet. "
          "From Python, pipeline.draw.draw() already renders any mesh through the whole pipeline "
          "(see the README).", file=sys.stderr)
    return 2


def _info(args: argparse.Namespace) -> int:
    from pipeline.reference import describe, reference_context

    print(f"reference GL: {describe(reference_context(args.backend))}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``pipeline`` console script."""
    parser = argparse.ArgumentParser(prog="pipeline", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    render = commands.add_parser("render", help="render a scene file to a PNG")
    render.add_argument("scene", help="scene file (.toml)")
    render.add_argument("-o", "--output", required=True, help="PNG to write")
    render.set_defaults(run=_render)
    info = commands.add_parser("info", help="show the reference OpenGL this machine provides")
    info.add_argument("--backend", choices=["osmesa", "egl"], default=None,
                      help="force a backend (default: OSMesa if present, else EGL)")
    info.set_defaults(run=_info)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
