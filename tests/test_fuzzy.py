"""The fuzzy engine against scikit-fuzzy on the same rule bases."""

from __future__ import annotations

import numpy as np
import pytest

from antislip.control.fuzzy import (
    RuleBase,
    mamdani_infer,
    single_input_rule_base,
    sum_table_rule_base,
    trapezoid,
    triangle,
)

NAMES = ["NB", "NS", "Z", "PS", "PB"]

# scikit-fuzzy 0.5 calls np.maximum with a positional out argument (deprecated in NumPy 2).
SKF_WARNING = "ignore:Passing more than 2 positional arguments:DeprecationWarning"


def _skfuzzy_system(rb: RuleBase, n_universe: int) -> object:
    skf = pytest.importorskip("skfuzzy")
    ctrl = pytest.importorskip("skfuzzy.control")
    ants = []
    for i, sets in enumerate(rb.input_sets):
        lo, hi = rb.input_ranges[i]
        a = ctrl.Antecedent(np.linspace(lo, hi, n_universe), f"x{i}")
        for k, (p0, p1, p2, p3) in enumerate(sets):
            a[NAMES[k]] = skf.trapmf(a.universe, [p0, p1, p2, p3])
        ants.append(a)
    lo, hi = rb.output_range
    cons = ctrl.Consequent(np.linspace(lo, hi, rb.n_grid), "y")
    for k, (p0, p1, p2, p3) in enumerate(rb.output_sets):
        cons[NAMES[k]] = skf.trapmf(cons.universe, [p0, p1, p2, p3])
    rules = []
    for antecedents, c in rb.rules:
        terms = [ants[i][NAMES[k]] for i, k in enumerate(antecedents) if k >= 0]
        cond = terms[0]
        for t in terms[1:]:
            cond = cond & t
        rules.append(ctrl.Rule(cond, cons[NAMES[c]]))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


@pytest.mark.filterwarnings(SKF_WARNING)
@pytest.mark.parametrize("builder", [single_input_rule_base, sum_table_rule_base])
def test_engine_agrees_with_skfuzzy(builder: object) -> None:
    rb = builder(5)  # type: ignore[operator]
    sim = _skfuzzy_system(rb, 201)
    rng = np.random.default_rng(1)
    n_in = len(rb.input_sets)
    for x in rng.uniform(-1.0, 1.0, size=(40, n_in)):
        for i in range(n_in):
            sim.input[f"x{i}"] = float(x[i])  # type: ignore[attr-defined]
        sim.compute()  # type: ignore[attr-defined]
        ref = sim.output["y"]  # type: ignore[attr-defined]
        # Same samples, same exact piecewise-linear centroid: agreement to rounding.
        assert mamdani_infer(x, rb.arrays) == pytest.approx(ref, abs=1e-9)


@pytest.mark.filterwarnings(SKF_WARNING)
def test_engine_agrees_with_skfuzzy_on_asymmetric_trapezoids() -> None:
    rb = RuleBase(
        input_sets=(np.array([[0, 0, 1, 3], [1, 3, 4, 6], [4, 6, 10, 10]], dtype=float),),
        input_ranges=((0.0, 10.0),),
        output_sets=np.array([[-2, -2, -1.5, 0], [-1, 0, 0, 2], [0.5, 1.5, 2, 2]], dtype=float),
        output_range=(-2.0, 2.0),
        rules=(((0,), 2), ((1,), 0), ((2,), 1)),
        n_grid=81,
    )
    sim = _skfuzzy_system(rb, 101)
    for x in np.linspace(0.05, 9.95, 23):
        sim.input["x0"] = float(x)  # type: ignore[attr-defined]
        sim.compute()  # type: ignore[attr-defined]
        assert rb(x) == pytest.approx(sim.output["y"], abs=1e-9)  # type: ignore[attr-defined]


def test_membership_shapes() -> None:
    assert triangle(0.5, 0.0, 1.0, 2.0) == pytest.approx(0.5)
    assert triangle(1.0, 0.0, 1.0, 2.0) == 1.0
    assert trapezoid(2.5, 0.0, 1.0, 2.0, 3.0) == pytest.approx(0.5)
    assert trapezoid(-0.1, 0.0, 1.0, 2.0, 3.0) == 0.0
    assert trapezoid(0.0, 0.0, 0.0, 1.0, 2.0) == 1.0  # left shoulder


def test_inputs_clip_to_universe() -> None:
    rb = single_input_rule_base()
    assert rb(5.0) == pytest.approx(rb(1.0))
    assert rb(-5.0) == pytest.approx(-rb(1.0))


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"output_range": (1.0, -1.0)}, "output_range"),
        ({"n_grid": 2}, "n_grid = 2"),
        ({"rules": (((7,), 0),)}, "antecedent 0 = 7"),
        ({"rules": (((0,), 9),)}, "consequent = 9"),
        ({"output_sets": np.array([[1.0, 0.0, 2.0, 3.0]])}, "output_sets[0]"),
    ],
)
def test_bad_rule_base_raises(kwargs: dict[str, object], fragment: str) -> None:
    base = single_input_rule_base()
    args: dict[str, object] = {
        "input_sets": base.input_sets,
        "input_ranges": base.input_ranges,
        "output_sets": base.output_sets,
        "output_range": base.output_range,
        "rules": base.rules,
        "n_grid": base.n_grid,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        RuleBase(**args)  # type: ignore[arg-type]
