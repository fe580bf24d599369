"""The export folders of ``antislip export``: a learned controller as C99 or as ONNX.

The sources and the graph are made in [`antislip.control.export_c`][] and
[`antislip.control.export_onnx`][] (which write nothing); this module writes them, each file
atomically ([`antislip.io`][]).
"""

from __future__ import annotations

import os
from pathlib import Path

from antislip.control.export_c import DEFAULT_NAME, c_sources, compiled_sizes
from antislip.control.weights_file import WeightsContent
from antislip.io import write_bytes, write_text


def export_c(
    content: WeightsContent,
    out_dir: str | os.PathLike[str],
    name: str = DEFAULT_NAME,
    origin: str = "",
) -> list[Path]:
    """Write ``{name}.h``, ``{name}.c`` and ``README.md`` into ``out_dir`` (each atomically)."""
    from antislip.control.export_readme import readme_text

    files = c_sources(content, name, origin)
    sizes = compiled_sizes(files, name)
    paths = [write_text(Path(out_dir, fname), text) for fname, text in files.items()]
    readme = readme_text(content, name, sizes, origin)
    paths.append(write_text(Path(out_dir, "README.md"), readme))
    return paths


def export_onnx(
    content: WeightsContent, out_dir: str | os.PathLike[str], origin: str = ""
) -> list[Path]:
    """Write ``action_network.onnx`` into ``out_dir`` (atomically)."""
    from antislip.control.export_onnx import action_graph

    model = action_graph(content, origin)
    return [write_bytes(Path(out_dir, "action_network.onnx"), model.SerializeToString())]


__all__ = ["export_c", "export_onnx"]
