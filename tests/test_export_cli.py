"""``antislip export``: what it writes, and one line with exit 2 for what it cannot export."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from antislip.app.cli import main
from antislip.control import export_c
from antislip.control.dhp_controller import DHPController, DHPSettings, checksum
from antislip.control.weights_file import WEIGHTS_FORMAT, WEIGHTS_VERSION
from antislip.io import write_npz


def _weights(tmp_path: Path, settings: DHPSettings | None = None) -> Path:
    return DHPController(settings or DHPSettings.from_preset("deploy", "tyre"), seed=2).save(
        tmp_path / "w.npz"
    )


def _fails(capsys: pytest.CaptureFixture[str], argv: list[str], match: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err, err


def test_c_export_writes_header_source_and_readme(tmp_path: Path) -> None:
    w = _weights(tmp_path)
    assert main(["export", "--weights", str(w), "--format", "c", "--out", str(tmp_path / "o")]) == 0
    names = sorted(p.name for p in (tmp_path / "o").iterdir())
    assert names == ["README.md", "antislip_ctrl.c", "antislip_ctrl.h"]
    readme = (tmp_path / "o" / "README.md").read_text()
    assert "1280 bytes" in readme and "antislip_ctrl_step(&ctrl" in readme  # 160 doubles
    src = (tmp_path / "o" / "antislip_ctrl.c").read_text()
    assert "malloc" not in src and "#include <math.h>" in src


def test_a_truncated_or_missing_file_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    w = _weights(tmp_path)
    cut = tmp_path / "cut.npz"
    cut.write_bytes(w.read_bytes()[:2000])
    out = str(tmp_path / "o")
    _fails(capsys, ["export", "--weights", str(cut), "--format", "c", "--out", out], "cut.npz")
    missing = str(tmp_path / "none.npz")
    _fails(capsys, ["export", "--weights", missing, "--format", "c", "--out", out], "no such")
    assert not (tmp_path / "o").exists()


def test_a_preset_from_the_future_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ctrl = DHPController(DHPSettings.from_preset("deploy", "tyre"), seed=2)
    meta = json.loads(ctrl._meta())
    meta["settings"]["preset"] = "slip-aware"
    text = json.dumps(meta, sort_keys=True)
    w = write_npz(
        tmp_path / "future.npz",
        {
            "format": np.array(WEIGHTS_FORMAT),
            "version": np.array(WEIGHTS_VERSION),
            "meta": np.array(text),
            "state": ctrl.state,
            "checksum": np.array(checksum(ctrl.state, text)),
        },
    )
    argv = ["export", "--weights", str(w), "--format", "c", "--out", str(tmp_path / "o")]
    _fails(capsys, argv, "slip-aware")


def test_a_preset_or_setting_the_exporter_does_not_know_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """As a preset or setting added to DHPSettings after the exporter was written reads."""
    w = str(_weights(tmp_path, DHPSettings.from_preset("deploy", "tyre", gain_floor=0.5)))
    out = str(tmp_path / "o")
    monkeypatch.setattr(export_c, "EXPORTED_PRESETS", ("paper",))
    _fails(capsys, ["export", "--weights", w, "--format", "c", "--out", out], "preset 'deploy'")
    monkeypatch.setattr(export_c, "EXPORTED_PRESETS", ("paper", "deploy"))
    monkeypatch.setattr(export_c, "KNOWN_SETTINGS", export_c.KNOWN_SETTINGS - {"gain_floor"})
    _fails(capsys, ["export", "--weights", w, "--format", "c", "--out", out], "gain_floor")
    assert not (tmp_path / "o").exists()


def test_a_bad_name_and_a_missing_onnx_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    w = str(_weights(tmp_path))
    out = str(tmp_path / "o")
    argv = ["export", "--weights", w, "--format", "c", "--out", out, "--name", "my-ctrl"]
    _fails(capsys, argv, "not a C identifier")
    monkeypatch.setitem(sys.modules, "onnx", None)  # import onnx raises ImportError
    _fails(capsys, ["export", "--weights", w, "--format", "onnx", "--out", out], "antislip[onnx]")
