"""Compile an exported C controller and drive it from Python (ctypes), for the export tests.

Skips (pytest) with the reason when there is no C compiler `cc` on PATH.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from antislip.control.dhp_controller import DHPController
from antislip.control.export_c import C_FLAGS, DEFAULT_NAME
from antislip.control.weights_file import parse_weights, read_bounded
from antislip.writers.export_files import export_c

#: Warnings are errors in the C the tests compile: the export must compile clean.
STRICT = ("-Wall", "-Wextra", "-Werror", "-pedantic")


def need_cc() -> str:
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler `cc` on PATH: the exported C cannot be compiled here")
    return cc


def export_folder(ctrl: DHPController, folder: Path) -> Path:
    """Save ``ctrl``'s weights into ``folder`` and export them to C in ``folder / "c"``."""
    weights = ctrl.save(folder / "weights.npz")
    content = parse_weights(read_bounded(weights), weights)
    export_c(content, folder / "c", origin=f"from {weights.name}")
    return folder / "c"


class CController:
    """The exported step, compiled into a shared library and called through ctypes."""

    #: The closed loop gives it the encoders (an export that does not read them ignores them).
    measures_wheels = True

    def __init__(
        self,
        folder: Path,
        n_state: int,
        name: str = DEFAULT_NAME,
        flags: tuple[str, ...] = C_FLAGS,
    ) -> None:
        cc = need_cc()
        lib = folder / f"lib{name}{abs(hash(flags))}.so"
        cmd = [cc, *flags, *STRICT, "-shared", "-fPIC", "-o", str(lib), str(folder / f"{name}.c")]
        subprocess.run([*cmd, "-lm"], check=True, capture_output=True)
        self._lib = ctypes.CDLL(str(lib))

        class Ctrl(ctypes.Structure):
            _fields_ = [("st", ctypes.c_double * n_state)]

        d = ctypes.c_double
        self._ctrl = Ctrl()
        self._tau = (d * 2)()
        self._step = getattr(self._lib, f"{name}_step")
        self._step.argtypes = [ctypes.POINTER(Ctrl), d, d, d, d, d, d, ctypes.c_int, d * 2]
        self._step.restype = ctypes.c_int
        self._init = getattr(self._lib, f"{name}_init")
        self.state = np.frombuffer(self._ctrl.st, dtype=np.float64)  # a view, not a copy
        self.learn = 1
        self.reset()

    def reset(self) -> None:
        self._init(ctypes.byref(self._ctrl))

    def step(
        self,
        v: float,
        omega: float,
        v_d: float,
        omega_d: float,
        wl: float = np.nan,
        wr: float = np.nan,
    ) -> tuple[float, float]:
        rc = self._step(
            ctypes.byref(self._ctrl), v, omega, v_d, omega_d, wl, wr, self.learn, self._tau
        )
        if rc != 0:
            raise ValueError(f"the C step refused its inputs ({v}, {omega}, {v_d}, {omega_d})")
        return self._tau[0], self._tau[1]
