"""Export a learned adaptive critic to C99: one header and one source file, no heap, libm only.

[`c_sources`][] fills the templates of [`antislip.control.export_c_source`][] with the
state and config offsets of the Python kernels (so the layouts are declared once, here in
Python), the packed settings and the state of a weights file as exact hexadecimal
floating constants; [`export_c`][] writes them, with a README giving the calling
convention and the sizes, into a folder. The presets exported are ``paper``
([`antislip.control.dhp.dhp_step`][]) and ``deploy``
([`antislip.control.dhp_deploy.deploy_step`][]), learning on line (switchable off per call)
with the deploy preset's divergence guard; a file of any other preset, or with a setting
this exporter does not know, is refused with one line.
"""

from __future__ import annotations

import shutil
import struct
import subprocess
import tempfile
from dataclasses import fields
from pathlib import Path
from string import Template
from types import ModuleType

import numpy as np

from antislip.control import baselines, dhp, dhp_deploy, networks, traction, vehicle_model
from antislip.control.dhp_settings import DHPSettings
from antislip.control.export_c_deploy import DEPLOY_KERNEL
from antislip.control.export_c_source import C_FLAGS, HEADER, SOURCE
from antislip.control.weights_file import WeightsContent
from antislip.errors import AntislipInputError

#: The presets whose step the C template implements.
EXPORTED_PRESETS = ("paper", "deploy")
#: The settings the C template knows; a file with another one (set away from its default) is
#: refused, as its kernel may compute something the template does not.
KNOWN_SETTINGS = frozenset(
    """sigma_v sigma_omega gamma alpha eta copy_period torque_limit model forgetting cov_init
    cov_max init_scale preset inputs error_scale_v error_scale_omega command_scale_v
    command_scale_omega base base_design torque_penalty normalized weight_bound gain_floor
    gain_ceiling""".split()
)
DEFAULT_NAME = "antislip_ctrl"
C_KEYWORDS = frozenset(
    """auto break case char const continue default do double else enum extern float for goto
    if inline int long register restrict return short signed sizeof static struct switch
    typedef union unsigned void volatile while _Bool _Complex _Imaginary""".split()
)

# The offsets the template reads, by module: the Python kernels' own constants.
_LAYOUT: tuple[tuple[ModuleType, str], ...] = (
    (networks, "N_IN N_HIDDEN N_OUT OFF_W1 OFF_B1 OFF_W2 OFF_B2 N_WEIGHTS"),
    (vehicle_model, "N_THETA"),
    (dhp, "S_WA S_WV S_WC S_THETA S_COV S_K S_PREV S_HA S_HC S_HV S_GRAD MODEL_RLS"),
    (dhp, "C_SIGMA_V C_SIGMA_W C_GAMMA C_ALPHA C_ETA C_PERIOD C_TAU_MAX C_MODEL C_FORGET"),
    (dhp, "C_COV_MAX"),
    (dhp_deploy, "P_INPUTS P_KE_V P_KE_W P_KC_V P_KC_W P_RHO_U P_W_BOUND P_NORMALIZED"),
    (dhp_deploy, "P_BASE P_GAIN_LO P_GAIN_HI P_THETA0 P_BASE_PARAMS INPUTS_ERROR"),
    (dhp_deploy, "BASE_NONE BASE_PI BASE_TRACTION S_BASE S_FROZEN S_FROZEN_AT S_RES"),
    (baselines, "PI_KP_V PI_KI_V PI_KP_W PI_KI_W PI_BETA_V PI_BETA_W PI_TAU_MAX PI_T"),
    (baselines, "PI_STATE_IV PI_STATE_IW PI_STATE_SCALE"),
    (traction, "TC_THRESHOLD TC_CUT_RATE TC_RESTORE_RATE TC_V_GUARD TC_R TC_B"),
    (traction, "TC_STATE_LIM_L TC_STATE_LIM_R TC_STATE_TAU_L TC_STATE_TAU_R"),
    (traction, "TC_STATE_SLIP_L TC_STATE_SLIP_R"),
)


def layout() -> dict[str, int]:
    """Every offset and code the C template uses, read from the Python kernels."""
    return {name: int(getattr(mod, name)) for mod, names in _LAYOUT for name in names.split()}


def check_exportable(content: WeightsContent, where: object) -> None:
    """Raise one line unless the weights' preset and settings are ones the template computes."""
    s = content.settings
    if s.preset not in EXPORTED_PRESETS:
        raise AntislipInputError(
            f"{where}: preset {s.preset!r} cannot be exported; antislip export supports "
            f"{', '.join(EXPORTED_PRESETS)}"
        )
    for f in fields(DHPSettings):
        if f.name not in KNOWN_SETTINGS and getattr(s, f.name) != f.default:
            raise AntislipInputError(
                f"{where}: setting {f.name} = {getattr(s, f.name)!r} is not supported by the "
                "C export (it knows the paper and deploy presets' settings)"
            )


def _c_double(x: float) -> str:
    if not np.isfinite(x):  # a checked weights file holds none; never write one silently
        raise AntislipInputError(f"non-finite constant {x!r} in the exported controller")
    return float(x).hex()


def _c_array(values: np.ndarray, labels: dict[int, str]) -> str:
    lines = []
    for i, x in enumerate(values):
        note = f" {labels[i]}" if i in labels else ""
        lines.append(f"    {_c_double(float(x))}, /* [{i}]{note} {float(x)!r} */")
    return "\n".join(lines)


def _config_labels(lay: dict[str, int], deploy: bool, n: int) -> dict[int, str]:
    names = {v: k for k, v in lay.items() if k.startswith("C_") or (deploy and k[:2] == "P_")}
    if deploy:
        base = lay["P_BASE_PARAMS"]
        for k, v in lay.items():
            if (k.startswith(("PI_", "TC_"))) and "STATE" not in k and base + v < n:
                names[base + v] = f"base {k}"
    return names


def _state_labels(lay: dict[str, int], deploy: bool) -> dict[int, str]:
    keys = ["S_WA", "S_WV", "S_WC", "S_THETA", "S_COV", "S_K", "S_PREV", "S_HA", "S_GRAD"]
    keys += ["S_BASE", "S_FROZEN", "S_FROZEN_AT", "S_RES"] if deploy else []
    return {lay[k]: k for k in keys}


def c_sources(
    content: WeightsContent, name: str = DEFAULT_NAME, origin: str = ""
) -> dict[str, str]:
    """The header and source text (``{name}.h``, ``{name}.c``) of the exported controller.

    ``name`` prefixes the C identifiers and the file names (a C identifier);
    ``origin`` is a line saying where the weights came from (written as a comment).
    """
    if not name.isidentifier() or not name.isascii() or name in C_KEYWORDS:
        raise AntislipInputError(f"name {name!r} is not a C identifier")
    check_exportable(content, "weights")
    deploy = content.settings.preset == "deploy"
    cfg = content.settings.packed(content.vehicle, content.T)
    lay = layout()
    want = dhp_deploy.N_DEPLOY_STATE if deploy else dhp.N_STATE
    if content.state.shape != (want,):
        raise AntislipInputError(f"{origin}: a state of {content.state.shape} for {want}")
    wheels = deploy and content.settings.base == "traction"
    defines = "\n".join(f"#define {k} {v}" for k, v in lay.items())
    # a comment line: printable ASCII, and no "*/" to end the comment early
    text = "".join(c if c.isprintable() and c.isascii() else "?" for c in origin)
    text = text.replace("*/", "* /")
    values = {
        "guard": name.upper(),
        "prefix": name,
        "layout": defines,
        "n_state": str(want),
        "n_config": str(cfg.shape[0]),
        "preset": content.settings.preset,
        "deploy": "1" if deploy else "0",
        "wheels": "1" if wheels else "0",
        "config": _c_array(cfg, _config_labels(lay, deploy, cfg.shape[0])),
        "state0": _c_array(content.state, _state_labels(lay, deploy)),
        "origin": text or "from a weights file",
        "deploy_kernel": DEPLOY_KERNEL if deploy else "/* (not part of a paper export) */",
    }
    return {
        f"{name}.h": Template(HEADER).substitute(values),
        f"{name}.c": Template(SOURCE).substitute(values),
    }


# -- sizes ----------------------------------------------------------------------------------


def elf_section_sizes(data: bytes) -> dict[str, int]:
    """Sizes [bytes] of the sections of a 64-bit little-endian ELF object (``.text`` ...)."""
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        return {}
    shoff = struct.unpack_from("<Q", data, 0x28)[0]
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)
    headers = [struct.unpack_from("<IIQQQQ", data, shoff + i * shentsize) for i in range(shnum)]
    strtab = headers[shstrndx][4]
    sizes: dict[str, int] = {}
    for name_off, kind, _flags, _addr, _off, size in headers:
        end = data.index(b"\0", strtab + name_off)
        label = data[strtab + name_off : end].decode()
        if kind != 8 or label == ".bss":  # SHT_NOBITS holds no bytes in flash, bss aside
            sizes[label] = sizes.get(label, 0) + int(size)
    return sizes


# -- the folder -----------------------------------------------------------------------------


def compiled_sizes(files: dict[str, str], name: str = DEFAULT_NAME) -> dict[str, int] | None:
    """Code and data sizes of the exported ``files`` compiled here with ``cc`` (`C_FLAGS`).

    Keys: ``text`` (machine code) and ``rodata`` (the constant settings and initial state)
    [bytes], and ``stack`` (the sum of every function's frame [bytes], a bound on the
    deepest call chain, if the compiler takes ``-fstack-usage``). None without a ``cc``
    or an ELF object to read.
    """
    cc = shutil.which("cc")
    if cc is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for fname, text in files.items():
            (folder / fname).write_text(text)
        src, obj = folder / f"{name}.c", folder / f"{name}.o"
        for extra in (["-fstack-usage"], []):
            cmd = [cc, *C_FLAGS, *extra, "-c", str(src), "-o", str(obj)]
            if subprocess.run(cmd, capture_output=True, check=False, cwd=folder).returncode == 0:
                break
        else:
            return None
        secs = elf_section_sizes(obj.read_bytes())
        if not secs:
            return None
        out = {
            "text": sum(v for k, v in secs.items() if k.startswith(".text")),
            "rodata": sum(v for k, v in secs.items() if k.startswith(".rodata")),
        }
        su = folder / f"{name}.su"
        if su.exists():
            frames = [int(line.split("\t")[1]) for line in su.read_text().splitlines() if line]
            out["stack"] = sum(frames)
        return out
