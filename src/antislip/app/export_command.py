"""``antislip export``: a weights file as C99 source ([`antislip.control.export_c`][]) or as
an ONNX graph of the frozen action network ([`antislip.control.export_onnx`][])."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from antislip.app.commands import COMMANDS
from antislip.app.exits import EXIT_OK

FORMATS = ("c", "onnx")


def add_export_parser(sub: Any) -> None:
    """The ``export`` subcommand's flags."""
    ex = sub.add_parser("export", help=COMMANDS["export"])
    ex.add_argument(
        "--weights", required=True, metavar="W.npz",
        help="weights file (antislip learn writes one; DHPController.save)",
    )  # fmt: skip
    ex.add_argument(
        "--format", required=True, choices=FORMATS,
        help="c: NAME.h, NAME.c and README.md; onnx: action_network.onnx (needs antislip[onnx])",
    )  # fmt: skip
    ex.add_argument("--out", required=True, metavar="DIR", help="output folder")
    ex.add_argument(
        "--name", default="antislip_ctrl", help="C files' and identifiers' prefix (antislip_ctrl)"
    )


def export_command(args: argparse.Namespace) -> int:
    """Check the weights file whole, write the export into ``--out``, list what was written."""
    from antislip.control.export_c import check_exportable
    from antislip.control.weights_file import parse_weights, read_bounded
    from antislip.io import check_writable_dir

    content = parse_weights(read_bounded(args.weights), args.weights)
    check_exportable(content, args.weights)
    origin = f"from {args.weights}"
    if args.format == "c":
        from antislip.control.export_c import c_sources
        from antislip.writers.export_files import export_c

        c_sources(content, args.name, origin)  # every refusal before the folder is made
        check_writable_dir(args.out)
        paths = export_c(content, args.out, args.name, origin)
    else:
        from antislip.control.export_onnx import action_graph
        from antislip.writers.export_files import export_onnx

        action_graph(content, origin)
        check_writable_dir(args.out)
        paths = export_onnx(content, args.out, origin)
    for path in paths:
        print(path, file=sys.stdout)
    return EXIT_OK
