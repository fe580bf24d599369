"""Each metric has one definition: the RMS from a sum of squares, the success criterion, and a
learning run's settling step (the streamed accumulator, held to the whole-log formula)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from antislip.experiments.batch_result import BatchResult
from antislip.experiments.learning import (
    SETTLE_FROM,
    SUCCESS_RMS,
    learning_metrics,
    metrics_from_sums,
    succeeded,
    weights_settled_step,
)
from antislip.experiments.metrics import rms
from antislip.loops.kernel import EARLY_STEPS, SETTLE_TOL
from antislip.loops.log import N_SUMMARY, SUMMARY_FIELDS
from antislip.loops.step import STATUS_OK
from antislip.loops.stream import ErrorSums, rms_from_sums


def test_rms_from_sums_is_sqrt_of_the_mean_square_and_nan_for_no_value() -> None:
    assert np.array_equal(rms_from_sums(np.array([8.0, 1.0, 3.0]), np.array([2, 0, 3])),
                          [2.0, np.nan, 1.0], equal_nan=True)  # fmt: skip
    assert math.isnan(float(rms_from_sums(0.0, 0)))


@pytest.mark.parametrize("n", [1, 7, 1000, 65_536, 200_003])
def test_an_rms_over_a_log_keeps_its_bits(n: int) -> None:
    # The tracking summary's rms: the same bits as the numpy formula it replaced, for sums
    # long enough that numpy's pairwise summation differs from a running sum.
    x = np.random.default_rng(n).normal(0.0, 0.3, n)
    assert rms(x) == float(np.sqrt(np.mean(np.square(x))))
    s = ErrorSums(0, 0)
    s.add(0, x, x)
    assert s.rms()["rms_v_error"] == rms(x)


def test_a_batch_row_and_a_learning_run_use_the_same_rms() -> None:
    row = np.zeros((1, N_SUMMARY))
    sse, n = 0.37, 7000.0
    for f, v in (("sse_v", sse), ("sse_omega", sse), ("n_err", n), ("status", STATUS_OK)):
        row[0, SUMMARY_FIELDS.index(f)] = v
    s = ErrorSums(SETTLE_FROM, EARLY_STEPS)
    s.values[:3] = sse, sse, n
    assert BatchResult(row, ("simulation1",)).rms_v_error[0] == s.rms()["rms_v_error"]


@pytest.mark.parametrize(
    ("status", "rms_v", "rms_w", "ok"),
    [
        ("ok", SUCCESS_RMS, SUCCESS_RMS, True),
        ("ok", SUCCESS_RMS, np.nextafter(SUCCESS_RMS, 1.0), False),
        ("ok", None, 0.0, False),
        ("diverged at step 12", 0.0, 0.0, False),
        ("interrupted at step 65536", 0.0, 0.0, False),
    ],
)
def test_success_is_one_criterion(status: str, rms_v: float | None, rms_w: float, ok: bool) -> None:
    s = ErrorSums(SETTLE_FROM, EARLY_STEPS)
    s.values[2] = 1.0 if rms_v is not None else 0.0  # a step after 3000 (or none)
    s.values[0], s.values[1] = (rms_v or 0.0) ** 2, rms_w**2
    m = metrics_from_sums(s, None, status, 0, 4000)
    assert m["success"] is ok
    code = STATUS_OK if status == "ok" else 12
    v, w = (np.nan if m[k] is None else m[k] for k in ("rms_v_error", "rms_omega_error"))
    assert bool(succeeded(np.array([code]), np.array([v]), np.array([w]))[0]) is ok


@pytest.mark.parametrize("case", range(12))
def test_a_learning_runs_settling_step_is_the_whole_log_formula(case: int) -> None:
    rng = np.random.default_rng(case)
    dec = (1, 10, 37, 600, 5000)[case % 5]
    n = int(rng.integers(1, 400))
    steps = np.arange(n) * dec
    quiet = int(rng.integers(0, n))  # the weights move before this sample, then barely
    w = np.cumsum(rng.normal(0.0, 1.0, (n, 4)) * (np.arange(n) < quiet)[:, None], axis=0)
    w += rng.uniform(-SETTLE_TOL, SETTLE_TOL, w.shape) * 0.4
    if case % 4 == 3:
        w[rng.integers(0, n)] = np.nan  # a NaN window is not "over the tolerance"
    series = {k: np.zeros(3) for k in ("v", "v_d", "omega", "omega_d")}
    got = learning_metrics(series, "ok", 0, steps, w)["weights_settled_step"]
    assert got == weights_settled_step(steps, w)
