"""Golden regression set: result files of fixed runs, kept to prove that refactors change no number.

Each case is one ``antislip`` command line (the public interface, which outlives any layout
of the package). ``python tests/golden/make_golden.py`` runs every case into a temporary
folder and copies its ``.npz``, ``.json`` and ``.csv`` files into ``tests/golden/data/CASE/``.
``tests/test_golden.py`` runs the same cases and compares every array bit for bit and every
JSON value exactly (wall-clock fields excepted).

Regenerate only when a change of results is intended, and say so in the commit: the set
was first written from main at commit 74874dc, before the layout redesign (the
``learn_diverged`` case, a run that diverges at step 142 and exits 3, was added later
from the same commit's code). It was regenerated once since, for issue 10: the PI
baseline's integrator fix and redesign change the PI runs (``track_pi_faults``, the PI rows
of ``montecarlo_sim2`` and ``reproduce``); every closed-loop log gained the wheel speeds and
slip ratios, and the open-loop runs the slip ratios; tracking metrics gained the end error
and the distance to the bounded path, and the path its ``turn``; ``reproduce`` writes its
manifest; ``summary.json`` lost its wall time. Before that regeneration the new files were
compared with the old set: every array and value the old set held was identical except the
PI runs'. It was regenerated a second time for issue 11: the adaptive critic's settings
gained the deploy preset's fields (at their paper defaults in every case here; they appear in
``metrics.json`` and in the settings the weights files carry), ``reproduce`` writes the deploy
critic beside the paper's (a new ``deploy`` entry of ``metrics.json``). Before it, every
array and value the old set held was compared with the new files and found identical (new
keys only). Monte Carlo studies now keep their finished chunks (``chunks/``, issue 13): the
set leaves them out, as restart data hashed with the code that wrote them.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"

#: Files whose content is kept (figures and scenario.toml are compared elsewhere or not at all).
KEPT = (".npz", ".json", ".csv")

TRACK_DHP = """
kind = "track"
seed = 2
[plant]
variant = "paper"
[road]
name = "road2"
[controller]
name = "dhp"
pretrain_steps = 3000
"""

TRACK_FAULTS = """
kind = "track"
[plant]
variant = "traction"
T = 0.01
substeps = 3
disturbance = [2.0, 0.5]
disturbance_seed = 4
[road]
name = "zones"
default = 0.9
[[road.rectangles]]
x_min = 1.5
x_max = 3.0
y_min = -1.0
y_max = 0.0
rho = 0.4
[[road.polygons]]
vertices = [[6.0, 0.5], [8.5, 1.5], [9.5, 4.0], [7.5, 3.5]]
rho = 0.6
[path]
l1 = 2.0
radius = 3.0
l2 = 2.0
[controller]
name = "{controller}"
[faults]
noise_v = 0.01
noise_omega = 0.02
noise_seed = 7
weak_wheel = "left"
weak_factor = 0.7
torque_saturation = 20.0
grip_loss_wheel = "right"
grip_loss_time = 3.0
"""

LEARN_FAULTS = """
kind = "learn"
seed = 5
[plant]
variant = "traction"
[road]
name = "constant:0.7"
[controller.dhp]
model = "rls"
gamma = 0.95
alpha = 0.05
[learn]
steps = 2500
decimation = 7
[faults]
noise_v = 0.005
noise_seed = 3
weak_wheel = "right"
weak_factor = 0.8
"""

REPRODUCE = """
kind = "reproduce"
[reproduce]
sim1_steps = 3000
"""


def cases() -> dict[str, tuple[list[str], dict[str, str]]]:
    """Case name -> (antislip arguments with {out} and {dir}, scenario files to write)."""
    return {
        "simulate": (
            ["simulate", "--road", "road2", "--variant", "traction", "--torque", "2,2.5",
             "--duration", "6", "--friction", "0.05", "--disturbance", "1,0.3", "--seed", "2",
             "--out", "{out}"],
            {},
        ),
        "simulate_steps": (
            ["simulate", "--road", "road3", "--variant", "paper", "--smoothing", "0.3", "--steps",
             "0:1,2;2:3,-1;4:0,0", "--duration", "5", "--out", "{out}"],
            {},
        ),
        "learn": (
            ["learn", "--seed", "3", "--steps", "4000", "--out", "{out}"],
            {},
        ),
        "learn_diverged": (
            ["learn", "--seed", "1", "--steps", "2000", "--alpha", "50", "--eta", "5",
             "--out", "{out}"],
            {},
        ),
        "learn_faults": (["run", "{dir}/learn.toml", "--set", "output.folder={out}"],
                         {"learn.toml": LEARN_FAULTS}),
        "track_dhp": (["run", "{dir}/track.toml", "--set", "output.folder={out}"],
                      {"track.toml": TRACK_DHP}),
        "track_pi_faults": (["run", "{dir}/track.toml", "--set", "output.folder={out}"],
                            {"track.toml": TRACK_FAULTS.format(controller="pi")}),
        "track_fuzzy_faults": (["run", "{dir}/track.toml", "--set", "output.folder={out}"],
                               {"track.toml": TRACK_FAULTS.format(controller="fuzzy")}),
        "montecarlo_sim1": (
            ["montecarlo", "--study", "sim1", "--runs", "6", "--seed", "10", "--steps", "3500",
             "--variant", "traction", "--quiet", "--out", "{out}"],
            {},
        ),
        "montecarlo_sim2": (
            ["montecarlo", "--study", "sim2", "--runs", "2", "--seed", "1", "--dhp-seed", "0",
             "--quiet", "--out", "{out}"],
            {},
        ),
        "reproduce": (["run", "{dir}/reproduce.toml", "--set", "output.folder={out}"],
                      {"reproduce.toml": REPRODUCE}),
    }  # fmt: skip


def antislip_command() -> list[str]:
    """The console script of the interpreter running this file."""
    return [str(Path(sys.executable).parent / "antislip")]


def run_case(name: str, folder: Path) -> Path:
    """Run case ``name`` with its output under ``folder``; returns the output folder."""
    args, files = cases()[name]
    work = folder / f"{name}_in"
    work.mkdir(parents=True, exist_ok=True)
    for fname, text in files.items():
        (work / fname).write_text(text)
    out = folder / name
    argv = [a.format(out=out, dir=work) for a in args]
    proc = subprocess.run(
        [*antislip_command(), *argv], capture_output=True, text=True, env=None, check=False
    )
    if proc.returncode not in (0, 3):
        raise RuntimeError(f"case {name}: exit {proc.returncode}\n{proc.stderr}")
    return out


def kept_files(folder: Path) -> list[Path]:
    """The result files of an output folder that the golden set keeps, sorted (a study's
    chunks/ are its restart data, hashed with the code that wrote them: not results)."""
    return sorted(
        p
        for p in folder.rglob("*")
        if p.is_file() and p.suffix in KEPT and "chunks" not in p.relative_to(folder).parts
    )


def main() -> int:
    if DATA.exists():
        shutil.rmtree(DATA)
    with tempfile.TemporaryDirectory() as tmp:
        for name in cases():
            out = run_case(name, Path(tmp))
            for f in kept_files(out):
                dest = DATA / name / f.relative_to(out)
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(f, dest)
            print(f"{name}: {len(kept_files(out))} files")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
