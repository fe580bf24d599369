"""The README written beside an exported C controller: calling convention, RAM and flash."""

from __future__ import annotations

from antislip.control.export_c_source import C_FLAGS
from antislip.control.weights_file import WeightsContent


def readme_text(
    content: WeightsContent, name: str, sizes: dict[str, int] | None, origin: str
) -> str:
    """The README of an export folder holding ``{name}.h`` and ``{name}.c``.

    ``sizes`` are those [`antislip.control.export_c.compiled_sizes`][] measured here
    (None: no compiler was found, and the code size is left to the reader's toolchain).
    """
    s = content.settings
    deploy = s.preset == "deploy"
    wheels = deploy and s.base == "traction"
    n_state = content.state.shape[0]
    n_cfg = content.settings.packed(content.vehicle, content.T).shape[0]
    state_bytes = 8 * n_state
    const_bytes = 8 * (n_state + n_cfg)
    flags = " ".join(C_FLAGS)
    up = name.upper()
    if sizes is None:
        measured = (
            "No C compiler was found when this folder was written: compile "
            f"`{name}.c` with your toolchain and read its size (`size {name}.o`)."
        )
    else:
        stack = (
            f", and at most {sizes['stack']} bytes of stack (the sum of every function's "
            "frame, gcc's `-fstack-usage`)"
            if "stack" in sizes
            else ""
        )
        measured = (
            f"Compiled here (`cc {flags}`, this machine's architecture): {sizes['text']} bytes "
            f"of code (`.text`) and {sizes['rodata']} bytes of constants (`.rodata`){stack}. "
            "Another target's code size differs; the constants do not."
        )
    base = {"none": "none (the network gives the whole torque)", "pi": "the PI"}.get(
        s.base, "traction control (the PI with its slip limiter)"
    )
    preset = (
        f"`deploy` (the residual adaptive critic; inputs `{s.inputs}`, baseline {base}, "
        f"divergence guard {'at |w| > ' + repr(s.weight_bound) if s.weight_bound else 'off'})"
        if deploy
        else "`paper` (the controller of Section 3 of the paper, as printed)"
    )
    wheel_note = (
        "It reads the wheel encoders: `wheel_l`, `wheel_r` must be finite."
        if wheels
        else "It does not read the wheel encoders: pass anything (e.g. `NAN`) as "
        "`wheel_l`, `wheel_r`."
    )
    return f"""# `{name}`: the exported adaptive critic

Exported by `antislip export` {origin}. Preset {preset}, model `{s.model}`,
sampling interval T = {content.T!r} s: call the step once every T seconds.

Files: `{name}.h` (the interface) and `{name}.c` (the step, the settings and the learned
weights as constants). C99, no heap allocation, no dependency beyond the C maths library.

## Build

    cc {flags} -c {name}.c
    cc {flags} your_main.c {name}.o -lm

`-ffp-contract=off` and no `-ffast-math` keep the step's arithmetic, operation for
operation, that of antislip's compiled kernel: with them it gives the same bits (antislip's
tests check it over 10^5 closed-loop steps). A compiler that fuses multiply-adds or
reorders sums gives results that differ in the last bits, and so drift apart while learning.

## Calling convention

    #include "{name}.h"

    static {name}_t ctrl;              /* {state_bytes} bytes: all the controller remembers */
    {name}_init(&ctrl);                /* the exported weights and model */
    /* every T seconds: */
    double tau[2];
    if ({name}_step(&ctrl, v, omega, v_d, omega_d, wheel_l, wheel_r, learn, tau) != 0)
        /* an input was not finite: nothing was changed; hold or stop the motors */;
    /* apply tau[0] (left), tau[1] (right) [N m] */

- `v` [m/s], `omega` [rad/s]: the measured body velocities; `v_d`, `omega_d`: the commands.
- `learn` (int): nonzero lets the networks and the on-line model learn at this instant (as
  `DHPController.step(..., learn=True)`); 0 runs the frozen controller.
- {wheel_note}
- Returns 0, or -1 (and writes nothing) when an input it reads is NaN or infinite.
- `{name}_steps(&ctrl)`: learning steps taken; `{name}_guard_tripped(&ctrl)`: 1 once the
  divergence guard has stopped the learning (deploy preset with a weight bound).
- The state is `ctrl.st[{up}_N_STATE]`, laid out as antislip's kernel state: save it
  to keep what was learned across a reset. The functions are reentrant on distinct
  controllers; one controller is not to be stepped from two threads at once.

## RAM and flash

- RAM: `sizeof({name}_t)` = {state_bytes} bytes per controller ({n_state} doubles), no heap.
- Flash, data: {const_bytes} bytes of constants ({n_cfg} settings and the {n_state}-double
  initial state, float64).
- Flash, code: {measured}
"""
