"""The ONNX export of the frozen action network, run by onnxruntime against the compiled one.

Skipped where onnx or onnxruntime is not installed (both optional: ``antislip[onnx]``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.control.dhp_deploy import S_RES
from antislip.control.weights_file import parse_weights, read_bounded
from antislip.writers.export_files import export_onnx

pytest.importorskip("onnx")
ort = pytest.importorskip("onnxruntime")

SETTINGS = {
    "paper": DHPSettings(),
    "deploy-error-inputs": DHPSettings.from_preset("deploy", "tyre", init_scale=1.0),
    "deploy-over-traction": DHPSettings.from_preset("deploy", "tyre", base="traction"),
}


@pytest.mark.parametrize("name", list(SETTINGS))
def test_onnx_graph_gives_the_frozen_network_output(name: str, tmp_path: Path) -> None:
    ctrl = DHPController(SETTINGS[name], seed=7)
    rng = np.random.default_rng(0)
    # learn a little first, so the output layer of a residual network is not its zeros
    for _ in range(300):
        v, w, vd, wd = rng.normal(size=4)
        ctrl.step(v, w, vd, wd, True, 10 * v, 10 * v)
    path = ctrl.save(tmp_path / "w.npz")
    (onnx_file,) = export_onnx(parse_weights(read_bounded(path), path), tmp_path / "out")
    x = rng.normal(size=(500, 4)) * np.array([1.0, 1.0, 2.0, 1.0])
    sess = ort.InferenceSession(str(onnx_file), providers=["CPUExecutionProvider"])
    (got,) = sess.run(["torques"], {"velocities": x})
    frozen = DHPController.load(path)
    want = np.empty_like(got)
    for i, row in enumerate(x):
        frozen.reset()
        want[i] = frozen.step(*row, learn=False, wl=0.0, wr=0.0)
        if frozen.settings.base != "none":  # the graph is the residual alone
            want[i] = frozen.state[S_RES : S_RES + 2]
    assert np.max(np.abs(want)) > 0.1  # a graph of zeros would pass nothing
    assert np.max(np.abs(got - want)) <= 1e-6, np.max(np.abs(got - want))
