"""Export a learned action network, frozen, as an ONNX graph (the optional ``onnx`` package).

The graph is the action network of eqs. (24)-(27) with the weights of a weights file and,
for the ``deploy`` preset's error coordinates, its input scaling: input ``velocities``
(float64, shape (batch, 4): v [m/s], omega [rad/s], v_d [m/s], omega_d [rad/s]), output
``torques`` (float64, (batch, 2): [N m], left and right). It is the network alone: no
learning, no on-line model, no baseline. For the ``paper`` preset and ``deploy`` without a
baseline that is the controller's frozen torque; over a baseline (``base = "pi"`` or
``"traction"``) it is the residual u that the controller adds to the baseline's torques
before holding the sum within the baseline's limits (``docs/export.md``).

Nodes: ``MatMul`` by the 4 x 4 scaling (error coordinates only), ``Gemm`` + ``Tanh`` (the
hidden layer, eq. 26), ``Gemm`` + ``Tanh`` + ``Mul`` by the output gain (eq. 27).
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from antislip.control.dhp import S_WA
from antislip.control.export_c import check_exportable
from antislip.control.networks import (
    N_HIDDEN,
    N_IN,
    N_OUT,
    N_WEIGHTS,
    OFF_B1,
    OFF_B2,
    OFF_W1,
    OFF_W2,
)
from antislip.control.weights_file import WeightsContent
from antislip.errors import AntislipInputError

#: The ONNX operator set the graph is written for (every node is in opset 13).
OPSET = 13
INSTALL_HINT = "the onnx export needs the onnx package: pip install 'antislip[onnx]'"


def _onnx() -> Any:
    # imported by name: an optional package, which mypy (and CI) may not have
    try:
        onnx = importlib.import_module("onnx")
        importlib.import_module("onnx.numpy_helper")
    except ImportError:
        raise AntislipInputError(INSTALL_HINT) from None
    return onnx


def input_scaling(content: WeightsContent) -> np.ndarray | None:
    """The 4 x 4 matrix S with r = x S (x the velocities row), or None for the raw inputs.

    Error coordinates: r = (k_e (v_d - v), k_e' (omega_d - omega), k_c v_d, k_c' omega_d).
    """
    s = content.settings
    if s.preset != "deploy" or s.inputs != "error":
        return None
    m = np.zeros((N_IN, N_IN))
    m[0, 0], m[2, 0] = -s.error_scale_v, s.error_scale_v
    m[1, 1], m[3, 1] = -s.error_scale_omega, s.error_scale_omega
    m[2, 2] = s.command_scale_v
    m[3, 3] = s.command_scale_omega
    return m


def action_graph(content: WeightsContent, origin: str = "") -> Any:
    """The frozen action network (and its input scaling) as an ``onnx.ModelProto``."""
    onnx = _onnx()
    helper, numpy_helper, TensorProto = onnx.helper, onnx.numpy_helper, onnx.TensorProto

    check_exportable(content, "weights")
    w = content.state[S_WA : S_WA + N_WEIGHTS]
    w1 = w[OFF_W1:OFF_B1].reshape(N_HIDDEN, N_IN)
    w2 = w[OFF_W2:OFF_B2].reshape(N_OUT, N_HIDDEN)
    consts = {
        "W1": w1,
        "B1": w[OFF_B1:OFF_W2],
        "W2": w2,
        "B2": w[OFF_B2:N_WEIGHTS],
        "gain": np.array(content.settings.torque_limit),
    }
    nodes = []
    first = "velocities"
    scaling = input_scaling(content)
    if scaling is not None:
        consts["S"] = scaling
        nodes.append(helper.make_node("MatMul", ["velocities", "S"], ["r"], name="scaling"))
        first = "r"
    nodes += [
        helper.make_node("Gemm", [first, "W1", "B1"], ["net1"], name="hidden", transB=1),
        helper.make_node("Tanh", ["net1"], ["T"], name="f1"),
        helper.make_node("Gemm", ["T", "W2", "B2"], ["net2"], name="output", transB=1),
        helper.make_node("Tanh", ["net2"], ["t2"], name="f2"),
        helper.make_node("Mul", ["t2", "gain"], ["torques"], name="gain"),
    ]
    init = [numpy_helper.from_array(np.asarray(v, np.float64), k) for k, v in consts.items()]
    graph = helper.make_graph(
        nodes,
        "antislip_action_network",
        [helper.make_tensor_value_info("velocities", TensorProto.DOUBLE, ["batch", N_IN])],
        [helper.make_tensor_value_info("torques", TensorProto.DOUBLE, ["batch", N_OUT])],
        init,
    )
    model = helper.make_model(
        graph,
        opset_imports=[helper.make_opsetid("", OPSET)],
        producer_name="antislip",
        doc_string=f"antislip action network, preset {content.settings.preset} {origin}".strip(),
    )
    model.ir_version = 8  # readable by onnxruntime releases from 1.10 on
    onnx.checker.check_model(model)
    return model
