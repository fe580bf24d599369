"""The model-free study's own code paths that need no torch: the PI reference and the critic.

``docs/studies/model_free.py`` imports Stable-Baselines3 only inside the SB3 runs, so its
adaptive-critic and PI runs, the threshold rule and the table run here on a tiny budget.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("gymnasium")

ROOT = Path(__file__).resolve().parents[1]


def _study():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("model_free", ROOT / "docs/studies/model_free.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_steps_to_threshold_needs_every_later_checkpoint_below() -> None:
    mf = _study()
    assert mf.steps_to_threshold([[1, 0.01, 0.01], [2, 0.03, 0.0], [3, 0.01, 0.01]]) == 3
    assert mf.steps_to_threshold([[1, 0.01, 0.01], [2, 0.01, 0.019]]) == 1
    assert mf.steps_to_threshold([[1, 0.01, 0.01], [2, 0.01, 0.021]]) is None
    assert mf.steps_to_threshold([[1, 0.04, 0.01]], 0.05) == 1


def test_study_runs_the_critic_and_the_pi_reference(tmp_path: Path) -> None:
    mf = _study()
    mf.main(["run", "--out", str(tmp_path), "--learners", "pi", "dhp", "--conditions", "dry",
             "--seeds", "0", "--budget", "dhp=300", "--eval-every", "150"])  # fmt: skip
    rec = json.loads((tmp_path / "runs" / "dry-dhp-0.json").read_text())
    assert rec["steps"] == 300 and [c[0] for c in rec["curve"]] == [150, 300]
    pi = json.loads((tmp_path / "runs" / "dry-pi-0.json").read_text())
    assert pi["steps"] == 0 and 0.0 < pi["curve"][0][1] < 0.1
    text = mf.table(mf.argparse.Namespace(out=str(tmp_path), write=None))
    assert "| dry | dhp | 300 | 1 | 0/1 | not reached |" in text


def test_core_package_imports_without_gymnasium() -> None:
    code = (
        "import sys; sys.modules['gymnasium'] = None\n"
        "import antislip, antislip.app.cli\n"
        "try:\n    import antislip.envs\nexcept ImportError as e:\n    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "pip install 'antislip[gym]'" in out.stdout
