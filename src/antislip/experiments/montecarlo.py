"""Monte Carlo studies over many seeds and random roads, on the batch engine.

* Simulation 1 over N seeds ([`simulation1_study`][]): success rate, the distribution of
  the RMS velocity errors (steps 3000..) and of the weights' settling step.
* Simulation 2 over N random roads ([`simulation2_study`][]): five bands in y with
  anti-slip factors drawn uniformly from a range, random widths of the three inner bands,
  under each slip variant, for each velocity controller (fuzzy, PI, DHP starting from the
  weights of Simulation 1). Per run: the maximum distance to the trajectory the same
  controller drives on road 1 (all rho = 1) under the same variant (time-aligned, the
  paper's "maximum distance between two trajectories" with the dry road as one of them),
  the largest deviation from the reference path and the RMS velocity errors.

Road i is drawn from child i of ``SeedSequence(seed)``, so a road does not depend on how
many others are drawn. ``antislip montecarlo`` ([`run_montecarlo`][]) writes ``runs.csv`` (one
typed record a run), ``summary.json``, one figure a metric
([`antislip.writers.study_files`][]), and prints a summary table ([`study_report`][]).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from antislip import _validate
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.errors import AntislipInputError
from antislip.experiments.batch import BatchResult, BatchRun, dhp_controller, run_batch
from antislip.experiments.learning import simulation1
from antislip.experiments.progress import ProgressBar
from antislip.experiments.study import RunTable, StudyPlan, run_plan
from antislip.experiments.study_summary import SIM2_RECORDED, figures, summarize, summary_table
from antislip.experiments.tracking import (
    TrackingConfig,
    VelocityControllerSpec,
    controller_by_name,
    dhp_controller_spec,
)
from antislip.loops.step import STATUS_OK
from antislip.model.plant import PlantConfig
from antislip.model.roads import FIVE_BAND_EDGES, five_band_field, road
from antislip.names import CONTROLLERS, PAPER_VARIANTS, STUDIES

#: Default range of the random anti-slip factors and of the inner band widths [m].
RHO_RANGE = (0.2, 1.0)
WIDTH_RANGE = (1.0, 4.0)
#: Runs handed to the kernel per call (the progress bar moves between calls).
CHUNK = 64
#: Widest inner band of a random road [m] (the reference path spans 11 m in y).
MAX_WIDTH = 1000.0
#: Memory of one run's record, CSV row and summary entries [bytes] (a record is ~1 kB).
RECORD_BYTES = 3000


# --- records -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Sim1Record:
    """One Simulation-1 run of a study (None: the quantity does not exist for the run)."""

    seed: int
    status: str
    success: bool
    rms_v_error: float | None
    rms_omega_error: float | None
    rms_v_error_first_1000: float | None
    rms_omega_error_first_1000: float | None
    max_abs_v_error: float | None
    max_abs_omega_error: float | None
    weights_settled_step: int | None


@dataclass(frozen=True)
class Sim2Record:
    """One run of Simulation 2 on a random road."""

    road_index: int
    variant: str
    controller: str
    rho_1: float
    rho_2: float
    rho_3: float
    rho_4: float
    rho_5: float
    edge_1: float
    edge_2: float
    edge_3: float
    edge_4: float
    status: str
    max_distance: float | None
    max_path_deviation: float | None
    rms_v_error: float | None
    rms_omega_error: float | None
    max_abs_torque: float | None


def _offset(
    progress: Callable[[int, int], None] | None, start: int, total: int, per: int = 1
) -> Callable[[int, int], None] | None:
    """A batch's progress (runs done in this call) as the study's (seeds or roads done)."""
    if progress is None:
        return None
    report = progress

    def update(done: int, _total: int) -> None:
        report(start + done // per, total)

    return update


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _status(code: int) -> str:
    return "ok" if code == STATUS_OK else f"diverged at step {code}"


@dataclass(frozen=True)
class StudyResult:
    """The records of a study, its configuration and wall time."""

    study: str
    records: tuple[Any, ...] = field(repr=False)
    config: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0

    def column(self, name: str, **where: Any) -> np.ndarray:
        """One field of every record (matching ``where``) as floats (None -> nan)."""
        if not self.records:
            return np.zeros(0)
        return self.table.column(name, **where)

    @functools.cached_property
    def table(self) -> RunTable:
        """The runs as a [`RunTable`][antislip.experiments.study.RunTable] (one row a record;
        coordinates: the seed, or the road, variant and controller)."""
        names = [f.name for f in fields(self.records[0])] if self.records else []
        coords = ("seed",) if self.study == "sim1" else ("road_index", "variant", "controller")
        return RunTable.from_records(self.records, names, coords if names else (), self.config)

    def to_pandas(self) -> Any:
        """Runs x metrics as a ``pandas.DataFrame``, one row a record (needs antislip[pandas])."""
        return self.table.to_pandas()

    def to_csv(self) -> str:
        """The records as CSV text (header: the record's fields; empty cell for None)."""
        return self.table.to_csv() if self.records else ""


# --- Simulation 1 --------------------------------------------------------------------------------


def simulation1_study(
    runs: int,
    seed: int = 0,
    steps: int = 10_000,
    settings: DHPSettings | None = None,
    variant: str = "paper",
    *,
    threads: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    runner: Any = None,
    store: str | Path | None = None,
) -> StudyResult:
    """Simulation 1 from seeds ``seed .. seed + runs - 1``.

    The seeds go to the batch engine `CHUNK` at a time, each chunk through
    ``runner`` (a [`distributed`][antislip.experiments.distributed] runner; default here, on
    ``threads``) and, with ``store`` (a folder), kept there as it finishes, so the same
    study run again goes on from the chunks kept.
    """
    runs, steps = _validate.positive_int("runs", runs), _validate.positive_int("steps", steps)
    seeds = _seeds(seed, runs)  # Python ints: seed + i never overflows nor turns float
    st = settings or DHPSettings()
    PlantConfig(variant=variant)  # the variant is checked before any run
    _validate.check_budget(
        f"montecarlo sim1: {runs} runs x {steps} steps", runs * RECORD_BYTES + 16 * steps,
        runs * steps, "give fewer runs or steps (or split the seeds over several studies)",
        cores=None,
    )  # fmt: skip
    t0 = time.perf_counter()
    config = {"study": "sim1", "runs": runs, "seed": seed, "steps": steps, "variant": variant}
    config["settings"] = st.to_dict()
    # A chunk is its seeds (its runs are made where it runs): memory stays O(chunk).
    payloads = [(tuple(seeds[a : a + CHUNK]), st, steps, variant) for a in range(0, runs, CHUNK)]
    blocks = _run(_sim1_chunk, payloads, [len(p[0]) for p in payloads], config, runner,
                  threads, store, progress)  # fmt: skip
    records: list[Sim1Record] = []
    for (part, *_), block in zip(payloads, blocks, strict=True):
        records += _sim1_records(part, BatchResult(block, ("simulation1",) * len(part)))
    return StudyResult("sim1", tuple(records), config, time.perf_counter() - t0)


def _sim1_chunk(payload: tuple[Any, ...], threads: int | None) -> np.ndarray:
    """Summary rows of a chunk of Simulation-1 seeds (one batch-engine call, on any process)."""
    seeds, st, steps, variant = payload
    pc = PlantConfig(variant=variant)
    runs = [BatchRun(dhp_controller(st, int(s), pc.params, pc.T), pc, steps=steps) for s in seeds]
    return run_batch(runs, threads=threads, chunk=max(1, len(runs))).summary


def _run(
    function: Callable[[Any, int | None], np.ndarray],
    payloads: list[Any],
    sizes: list[int],
    definition: dict[str, Any],
    runner: Any,
    threads: int | None,
    store: str | Path | None,
    progress: Callable[[int, int], None] | None,
) -> list[np.ndarray]:
    """The chunks' summary rows: kept in ``store`` (bound to ``definition``) or run now."""
    from antislip.experiments.chunks import study_hash

    digest = study_hash({"montecarlo": definition, "chunk": CHUNK, "sizes": sizes})
    plan = StudyPlan(function, tuple(payloads), tuple(sizes), digest, {"montecarlo": definition})
    # A changed study in the same folder starts afresh (its files replace the old ones).
    done = run_plan(plan, runner, store, threads=threads, replace_other=True, progress=progress)
    return list(done.blocks)


def _seeds(seed: int, runs: int) -> list[int]:
    """Seeds ``seed .. seed + runs - 1``, every one in [0, 2**63), or one line refusing."""
    first = _validate.seed("seed", seed)
    if first + runs > _validate.SEED_LIMIT:
        raise AntislipInputError(
            f"seeds {first} .. {first + runs - 1} pass the largest seed 2**63 - 1; give a "
            f"first seed of at most {_validate.SEED_LIMIT - runs} for {runs} runs"
        )
    return [first + i for i in range(runs)]


def _sim1_records(seeds: Sequence[int], res: BatchResult) -> list[Sim1Record]:
    rv, rw = res.rms_v_error, res.rms_omega_error
    rv1, rw1 = res.rms_v_error_first_1000, res.rms_omega_error_first_1000
    mv, mw = res.max_abs_v_error, res.max_abs_omega_error
    settled, status, success = res.weights_settled_step, res.status, res.success
    return [
        Sim1Record(
            seed=seeds[i],
            status=_status(int(status[i])),
            success=bool(success[i]),
            rms_v_error=_num(rv[i]),
            rms_omega_error=_num(rw[i]),
            rms_v_error_first_1000=_num(rv1[i]),
            rms_omega_error_first_1000=_num(rw1[i]),
            max_abs_v_error=_num(mv[i]),
            max_abs_omega_error=_num(mw[i]),
            weights_settled_step=None if settled[i] < 0 else int(settled[i]),
        )
        for i in range(len(seeds))
    ]


# --- Simulation 2 on random roads -------------------------------------------------------------


def random_road(
    rng: np.random.Generator, rho_range: tuple[float, float], width_range: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """Five factors uniform in ``rho_range`` and band edges: e_1 = 0, then widths in range.

    The first edge stays at y = 0, the start line, as in the paper's layout (the robot
    starts with one wheel in zone 1 and one in zone 2).
    """
    values = rng.uniform(rho_range[0], rho_range[1], 5)
    widths = rng.uniform(width_range[0], width_range[1], 3)
    edges = np.concatenate([[FIVE_BAND_EDGES[0]], FIVE_BAND_EDGES[0] + np.cumsum(widths)])
    return values, edges


def _controllers(names: Sequence[str], dhp: VelocityControllerSpec | None) -> dict:
    out: dict[str, VelocityControllerSpec] = {}
    for name in names:
        if name not in CONTROLLERS:
            raise AntislipInputError(
                f"unknown controller {name!r}; allowed: {', '.join(CONTROLLERS)}"
            )
        if name == "dhp":
            if dhp is None:
                raise AntislipInputError("the dhp controller needs start weights")
            out[name] = dhp
        else:
            out[name] = controller_by_name(name)
    return out


def simulation2_study(
    runs: int,
    seed: int = 0,
    rho_range: Sequence[float] = RHO_RANGE,
    width_range: Sequence[float] = WIDTH_RANGE,
    variants: Sequence[str] = PAPER_VARIANTS,
    controllers: Sequence[str] = CONTROLLERS,
    dhp_start: DHPController | None = None,
    dhp_seed: int = 0,
    *,
    threads: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    runner: Any = None,
    store: str | Path | None = None,
) -> StudyResult:
    """Simulation 2 on ``runs`` random five-band roads, every variant x controller.

    ``runner`` and ``store`` as for [`simulation1_study`][] (the reference runs on road 1
    run here first).

    DHP starts every road from ``dhp_start``'s weights (default: those Simulation 1 learns
    from ``dhp_seed``) and learns on while it drives.
    """
    runs, seed = _validate.positive_int("runs", runs), _validate.seed("seed", seed)
    rr = _validate.ordered_pair("rho range", rho_range, _validate.RHO_MIN, 1.0, open_lo=False)
    wr = _validate.ordered_pair("width range", width_range, 0.0, MAX_WIDTH, open_lo=True)
    variants = tuple(variants)
    for v in variants:
        PlantConfig(variant=v)
    if not variants or not controllers:
        raise AntislipInputError("give at least one variant and one controller")
    n_pairs, n_steps = len(variants) * len(controllers), TrackingConfig().n_steps
    _validate.check_budget(
        f"montecarlo sim2: {runs} roads x {n_pairs} runs", runs * n_pairs * RECORD_BYTES,
        (runs + 1) * n_pairs * n_steps, "give fewer roads, variants or controllers", cores=None,
    )  # fmt: skip
    t0 = time.perf_counter()
    if "dhp" in controllers and dhp_start is None:
        dhp_start, _ = simulation1(seed=_validate.seed("dhp_seed", dhp_seed))
    dspec = None if dhp_start is None else dhp_controller_spec(dhp_start)
    specs = _controllers(controllers, dspec)
    tcfg = TrackingConfig()
    # References: each controller x variant on road 1 (all rho = 1).
    pairs = [(v, c) for v in variants for c in specs]
    ref_runs = [
        BatchRun(specs[c], PlantConfig(variant=v, road=road("road1")), "tracking", keep_log=True)
        for v, c in pairs
    ]
    ref_res = run_batch(ref_runs, tcfg, threads=threads)
    refs = [ref_res.logs[i][:, 1:3] for i in range(len(pairs))]
    children = np.random.SeedSequence(seed).spawn(runs)
    per_road = len(pairs)
    roads_per_chunk = max(1, CHUNK // per_road)
    # A chunk is its roads' indices and child seeds: the roads are drawn where it runs.
    payloads: list[tuple[Any, ...]] = []
    for a in range(0, runs, roads_per_chunk):
        idx = tuple(range(a, min(runs, a + roads_per_chunk)))
        payloads.append((idx, tuple(children[i] for i in idx), rr, wr, pairs, specs, refs))
    definition = {"study": "sim2", "runs": runs, "seed": seed, "rho_range": rr, "width_range": wr,
                  "pairs": pairs, "specs": {c: (sp.code, sp.params, sp.state0)
                                            for c, sp in specs.items()}}  # fmt: skip
    sizes = [len(p[0]) * per_road for p in payloads]
    blocks = _run(_sim2_chunk, payloads, sizes, definition, runner, threads, store,
                  _offset(progress, 0, runs, per_road))  # fmt: skip
    records: list[Sim2Record] = []
    for (idx, kids, *_), block in zip(payloads, blocks, strict=True):
        res = BatchResult(block, ("tracking",) * block.shape[0])
        k = 0
        for i, child in zip(idx, kids, strict=True):
            vals, edges = random_road(np.random.default_rng(child), rr, wr)
            for v, c in pairs:
                got = [_num(getattr(res, m)[k]) for m in SIM2_RECORDED]
                status = _status(int(res.status[k]))
                row: tuple[Any, ...] = (i, v, c, *vals.tolist(), *edges.tolist(), status, *got)
                records.append(Sim2Record(*row))
                k += 1
    config = {
        "study": "sim2",
        "runs": runs,
        "seed": seed,
        "rho_range": list(rr),
        "width_range": list(wr),
        "variants": list(variants),
        "controllers": list(specs),
        "dhp_start": None
        if dhp_start is None
        else {"seed": dhp_start.seed, "steps": dhp_start.steps},
        "max_distance": "time-aligned, to the same controller's trajectory on road 1 (rho = 1)",
    }
    return StudyResult("sim2", tuple(records), config, time.perf_counter() - t0)


def _sim2_chunk(payload: tuple[Any, ...], threads: int | None) -> np.ndarray:
    """Summary rows of a chunk of random roads x (variant, controller) pairs (one call)."""
    idx, kids, rr, wr, pairs, specs, refs = payload
    batch = []
    for i, child in zip(idx, kids, strict=True):
        vals, edges = random_road(np.random.default_rng(child), rr, wr)
        fld = five_band_field(vals.tolist(), edges.tolist(), name=f"random road {i}")
        for j, (v, c) in enumerate(pairs):
            batch.append(
                BatchRun(specs[c], PlantConfig(variant=v, road=fld), "tracking", reference=j)
            )
    return run_batch(batch, TrackingConfig(), refs, threads=threads, chunk=len(batch)).summary


# --- the command ----------------------------------------------------------------------------


def run_montecarlo(
    study: str,
    runs: int,
    *,
    quiet: bool = False,
    dask: str | None = None,
    store: str | Path | None = None,
    **options: Any,
) -> StudyResult:
    """Run a study with a progress bar on a terminal (unless ``quiet``); its record.

    ``dask`` (``ADDRESS`` or ``local:N``) runs the chunks on Dask
    ([`antislip.experiments.distributed`][]); ``store`` keeps each finished chunk there,
    so the same study run again after a kill goes on from them. Its files (runs.csv,
    summary.json, the figures) are written by
    [`write_montecarlo_files`][antislip.writers.study_files.write_montecarlo_files].
    """
    from antislip.experiments.distributed import make_runner

    if study not in STUDIES:
        raise AntislipInputError(f"unknown study {study!r}; allowed: {', '.join(STUDIES)}")
    runs = _validate.positive_int("runs", runs)
    bar = ProgressBar(f"montecarlo {study}", enabled=False if quiet else None)
    try:
        with make_runner(dask, options.get("threads")) as runner:
            go = simulation1_study if study == "sim1" else simulation2_study
            return go(runs, progress=bar, runner=runner, store=store, **options)
    finally:
        bar.close()


def study_report(result: StudyResult, summary: dict[str, Any], folder: str | Path) -> str:
    """What ``antislip montecarlo`` prints: the summary table, the runs, time and folder."""
    return (
        f"{summary_table(result, summary)}\n"
        f"{len(result.records)} runs in {result.seconds:.1f} s; wrote {folder}"
    )


__all__ = [
    "ProgressBar", "Sim1Record", "Sim2Record", "StudyResult", "figures", "random_road",
    "run_montecarlo", "simulation1_study", "simulation2_study", "study_report", "summarize",
    "summary_table",
]  # fmt: skip
