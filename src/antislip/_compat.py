"""The flat modules of the first layout, declared once: where each name now lives.

Each flat module (``antislip.params``, ``antislip.batch``, ...) is a docstring and one call of
[`flat_module`][], which reads its row of `FLAT_MODULES`: the module it moved to
(named in the deprecation warning), the modules its old names now come from, and the names
the layout redesign retired (index constants of the old logs, the loops that became one
kernel), whose access says what replaced them. A name is looked up when it is first used
(PEP 562), so importing a flat module costs its warning only.
"""

from __future__ import annotations

import importlib
import sys
import warnings
from collections.abc import Callable

#: The release that removes the flat import paths (``antislip.params`` and the others).
REMOVED_IN = "0.3.0"

#: Flat module -> (its new home, {source module: its old names}, the retired names).
FLAT_MODULES: dict[str, tuple[str, dict[str, str], str]] = {
    "params": (
        "antislip.model.params",
        {
            "antislip.model.params": (
                "N_PACKED P_B P_CAP_L P_CAP_R P_D P_FRICTION P_I P_IW P_M P_MC P_R VARIANTS "
                "VehicleParams variant_code"
            ),
        },
        "",
    ),
    "roads": (
        "antislip.model.roads",
        {
            "antislip.model.roads": (
                "AntiSlipField FIVE_BAND_EDGES F_HEADER Polygon ROAD_ZONE_VALUES Rectangle "
                "constant_field contacts_from_heading field_value five_band_field parse_road road "
                "wheel_contacts"
            ),
        },
        "",
    ),
    "slip": (
        "antislip.model.slip",
        {
            "antislip.model.slip": (
                "PAPER P_B P_D P_FRICTION P_I P_IW P_M P_MC P_R TRACTION accelerations "
                "coriolis_matrix friction_term input_matrix mass_matrix reduced_accelerations "
                "wheel_speeds"
            ),
        },
        "",
    ),
    "plant": (
        "antislip.model.plant",
        {
            "antislip.model.plant": (
                "N_STATE PlantConfig Trajectory constant_torques initial_state parse_steps "
                "read_torque_csv simulate stepped_torques trajectory_from_states"
            ),
        },
        "",
    ),
    "controller": (
        "antislip.control.dhp_controller",
        {
            "antislip.control.dhp": (
                "C_ALPHA C_COV_MAX C_ETA C_FORGET C_GAMMA C_MODEL C_PERIOD C_SIGMA_V C_SIGMA_W "
                "C_TAU_MAX MODEL_FIXED MODEL_RLS N_CONFIG N_STATE S_COV S_K S_THETA S_WA S_WC S_WV"
            ),
            "antislip.control.dhp_controller": (
                "DHPController DHPSettings MODELS NETWORK_SHAPES WEIGHTS_FORMAT WEIGHTS_VERSION "
                "initial_state"
            ),
            "antislip.control.networks": "N_HIDDEN N_IN N_OUT N_WEIGHTS",
            "antislip.control.vehicle_model": "N_THETA",
        },
        "",
    ),
    "learn": (
        "antislip.experiments.learning",
        {
            "antislip.experiments.learning": (
                "LearningRun N_WEIGHTS SETTLE_FROM SETTLE_TOL SETTLE_WINDOW SUCCESS_RMS "
                "learning_metrics run_learning simulation1 simulation1_commands "
                "weights_settled_step"
            ),
            "antislip.writers.run_files": "write_learning_files",
            "antislip.loops.kernel": "N_DIAG",
            "antislip.loops.step": "STATUS_OK S_WA S_WV VC_DHP",
        },
        ("LOG_NAMES L_T L_TL L_TR L_U L_V L_VD L_W L_WD N_LOG velocity_learning_loop"),
    ),
    "tracking": (
        "antislip.experiments.tracking",
        {
            "antislip.control.dhp": "N_STATE",
            "antislip.experiments.tracking": (
                "CONTROLLER_CODES LOG_COLUMNS N_LOG TrackingConfig TrackingResult VC_DHP VC_FUZZY "
                "VC_PI VelocityControllerSpec controller_by_name dhp_controller_spec "
                "fuzzy_controller path_deviation path_point pi_controller track velocity_response"
            ),
            "antislip.loops.step": "STATUS_OK",
        },
        (
            "L_EX L_EY L_OMEGA L_RL L_RR L_T L_THETA L_TL L_TR L_V L_VD L_WD L_X L_XREF L_Y L_YREF "
            "run_tracking run_velocity_loop"
        ),
    ),
    "batch": (
        "antislip.experiments.batch",
        {
            "antislip.experiments.batch": (
                "BatchResult BatchRun BatchSummary DECIMATION N_LOG N_SUMMARY SETTLE_FROM "
                "STATUS_OK SUCCESS_RMS TASKS batch_kernel dhp_controller run_batch "
                "simulation1_batch simulation1_runs"
            ),
            "antislip.loops.kernel": (
                "N_DIAG SETTLE_TOL SETTLE_WINDOW S_MAX_DEV S_MAX_DIST S_MAX_TAU S_MAX_V "
                "S_MAX_W S_N_ERR S_SETTLED S_SSE_V S_SSE_V1000 S_SSE_W S_SSE_W1000 S_STATUS "
                "S_STEPS S_X_END S_Y_END"
            ),
            "antislip.loops.step": "N_WEIGHTS S_WA VC_DHP distance_to_path",
        },
        (
            "I_CMD I_CODE I_DEC I_LOG I_REF I_REFLEN I_STEPS I_SUBSTEPS I_TASK I_VARIANT L_TL L_TR "
            "N_ISPEC TASK_SIM1 TASK_TRACKING run_one"
        ),
    ),
}


def _caller_stacklevel() -> int:
    """The stack level of the first frame outside the import machinery and this package.

    A module-level warning raised during ``import antislip.params`` would otherwise point at
    this package, where Python's default filters hide a ``DeprecationWarning``; pointing at
    the importing script shows it there (a ``__main__`` frame), as intended. The frozen
    import frames are not counted: ``warnings.warn`` skips them itself.
    """
    level = 1
    frame = sys._getframe(2)  # the caller of warn_moved
    while frame is not None:
        name = frame.f_code.co_filename
        module = frame.f_globals.get("__name__", "")
        if "importlib" in name and name.startswith("<frozen"):
            frame = frame.f_back  # type: ignore[assignment]
            continue
        level += 1
        if not (module == "importlib" or module.startswith("antislip")):
            return level
        frame = frame.f_back  # type: ignore[assignment]
    return level


def warn_moved(old: str, new: str) -> None:
    """Warn once, at import, that module ``old`` is a compatibility path for ``new``."""
    warnings.warn(
        f"{old} is deprecated: import from {new} instead ({old} is removed in {REMOVED_IN})",
        DeprecationWarning,
        stacklevel=_caller_stacklevel(),
    )


def retired_attribute(module: str, retired: frozenset[str]) -> Callable[[str], object]:
    """A module ``__getattr__`` that explains the names the layout redesign retired."""

    def __getattr__(name: str) -> object:
        if name in retired:
            raise AttributeError(
                f"{module}.{name} was retired in the layout redesign: logs are read by "
                "series name (RunResult.series), and every closed loop runs in "
                "antislip.loops.kernel.run_loop"
            )
        raise AttributeError(f"module {module!r} has no attribute {name!r}")

    return __getattr__


def flat_module(
    module: str,
) -> tuple[Callable[[str], object], Callable[[], list[str]], list[str], frozenset[str]]:
    """``(__getattr__, __dir__, __all__, RETIRED)`` of the flat module named ``module``.

    Warns that it is deprecated (pointing at the importing file). Its ``__getattr__`` finds
    an old name in the module it now comes from, and explains a retired one.
    """
    flat = module.rsplit(".", 1)[1]
    home, sources, retired_text = FLAT_MODULES[flat]
    where = {name: src for src, names in sources.items() for name in names.split()}
    retired = frozenset(retired_text.split())
    explain = retired_attribute(module, retired)

    def __getattr__(name: str) -> object:
        if name in where:
            return getattr(importlib.import_module(where[name]), name)
        return explain(name)

    names = sorted(where)
    warn_moved(module, home)
    return __getattr__, lambda: names, names, retired
