"""The DHPController object: settings validation, seeding, the critic's copy schedule (step
8), and its weights files (round trip and every kind of bad file)."""

from __future__ import annotations

import gc
import io
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from antislip.control.dhp import N_STATE
from antislip.control.dhp_controller import WEIGHTS_VERSION, DHPController, DHPSettings
from antislip.control.networks import N_WEIGHTS
from antislip.control.vehicle_model import nominal_theta
from antislip.experiments.learning import simulation1_commands
from antislip.model.params import VehicleParams

NAN = float("nan")
INF = float("inf")


# -- settings --------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["alpha", "eta"])
@pytest.mark.parametrize("value", [0.0, -1.0, NAN, INF, -INF])
def test_learning_rates_must_be_positive_and_finite(name: str, value: float) -> None:
    with pytest.raises(ValueError, match=rf"^{name} = ") as exc:
        DHPSettings.from_dict({name: value})
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("value", [0.0, -0.5, 1.0 + 1e-12, 2.0, NAN, INF])
def test_gamma_must_lie_in_the_half_open_unit_interval(value: float) -> None:
    with pytest.raises(ValueError, match=r"^gamma = "):
        DHPSettings(gamma=value)


@pytest.mark.parametrize("value", [0, -3, 2.5, True, "5"])
def test_copy_period_must_be_an_integer_at_least_one(value: object) -> None:
    with pytest.raises(ValueError, match=r"^copy_period = "):
        DHPSettings(copy_period=value)  # type: ignore[arg-type]


def test_boundary_values_are_accepted() -> None:
    s = DHPSettings(gamma=1.0, copy_period=1, alpha=1e-9, eta=1e-9)
    assert s.gamma == 1.0 and s.copy_period == 1
    assert DHPSettings(gamma=1e-6).gamma == 1e-6


def test_unknown_model_and_unknown_setting_are_named() -> None:
    with pytest.raises(ValueError, match=r"model = 'neural'"):
        DHPSettings(model="neural")
    with pytest.raises(ValueError, match=r"unknown DHP setting 'alfa'"):
        DHPSettings.from_dict({"alfa": 0.1})


def test_settings_round_trip_through_a_dict() -> None:
    s = DHPSettings(alpha=0.02, gamma=0.9, model="rls", copy_period=4)
    assert DHPSettings.from_dict(s.to_dict()) == s


# -- seeding and the initial state -------------------------------------------------------------
def test_initial_weights_follow_the_documented_seeding() -> None:
    ctrl = DHPController(seed=42)
    rng = np.random.default_rng(np.random.SeedSequence(42))
    assert_array_equal(ctrl.action_weights, rng.uniform(-0.1, 0.1, N_WEIGHTS))
    assert_array_equal(ctrl.verification_weights, rng.uniform(-0.1, 0.1, N_WEIGHTS))
    assert_array_equal(ctrl.critic_weights, ctrl.verification_weights)
    assert_array_equal(ctrl.model_parameters, nominal_theta(VehicleParams(), 0.01))
    assert ctrl.steps == 0
    assert not np.array_equal(DHPController(seed=43).action_weights, ctrl.action_weights)


def test_non_finite_measurement_is_refused() -> None:
    ctrl = DHPController()
    before = ctrl.state.copy()
    with pytest.raises(ValueError, match="non-finite input"):
        ctrl.step(NAN, 0.0, 0.5, 0.0)
    assert_array_equal(ctrl.state, before)


def test_without_learning_no_weight_moves() -> None:
    ctrl = DHPController(seed=2)
    wa, wv, wc = ctrl.action_weights, ctrl.verification_weights, ctrl.critic_weights
    u1 = ctrl.step(0.2, 0.1, 0.5, 0.3, learn=False)
    u2 = ctrl.step(0.2, 0.1, 0.5, 0.3, learn=False)
    assert u1 == u2
    assert ctrl.steps == 0
    assert_array_equal(ctrl.action_weights, wa)
    assert_array_equal(ctrl.verification_weights, wv)
    assert_array_equal(ctrl.critic_weights, wc)


# -- step 8: the critic copies the verification weights ---------------------------------------
def _drive(ctrl: DHPController, n: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Learning steps on a toy first-order plant; (critic, verification) after each step."""
    cmds = simulation1_commands(n, 0.01)
    v, w = 0.0, 0.0
    critic, verification = [ctrl.critic_weights], [ctrl.verification_weights]
    for k in range(n):
        tl, tr = ctrl.step(v, w, *cmds[k])
        v += 0.01 * (tl + tr) / 4.0
        w += 0.01 * (tr - tl) / 2.0
        critic.append(ctrl.critic_weights)
        verification.append(ctrl.verification_weights)
    return critic, verification


@pytest.mark.parametrize("period", [5, 3, 1])
def test_critic_copies_verification_every_period_and_only_then(period: int) -> None:
    ctrl = DHPController(DHPSettings(copy_period=period), seed=9)
    n = 6 * period + 2
    critic, verification = _drive(ctrl, n)
    last_copy = verification[0]
    for k in range(1, n + 1):  # after learning step k
        assert not np.array_equal(verification[k], verification[k - 1]), "verification learns"
        if k % period == 0:
            assert_array_equal(critic[k], verification[k], err_msg=f"no copy at step {k}")
            last_copy = verification[k]
        else:
            assert_array_equal(critic[k], last_copy, err_msg=f"critic moved at step {k}")
            assert not np.array_equal(critic[k], verification[k])
    assert ctrl.steps == n


def test_learn_false_steps_do_not_count_towards_the_copy() -> None:
    ctrl = DHPController(DHPSettings(copy_period=5), seed=9)
    c0 = ctrl.critic_weights
    for _ in range(4):
        ctrl.step(0.1, 0.0, 0.5, 0.2)
    for _ in range(3):
        ctrl.step(0.1, 0.0, 0.5, 0.2, learn=False)
    assert_array_equal(ctrl.critic_weights, c0)
    ctrl.step(0.1, 0.0, 0.5, 0.2)
    assert_array_equal(ctrl.critic_weights, ctrl.verification_weights)


# -- weights files ---------------------------------------------------------------------------
@pytest.fixture
def saved(tmp_path: Path) -> tuple[DHPController, Path]:
    ctrl = DHPController(DHPSettings(model="rls", gamma=0.97), seed=5)
    _drive(ctrl, 37)
    return ctrl, ctrl.save(tmp_path / "weights.npz")


def test_save_load_round_trip_is_exact(saved: tuple[DHPController, Path]) -> None:
    ctrl, path = saved
    back = DHPController.load(path)
    assert_array_equal(back.state, ctrl.state)
    assert back.settings == ctrl.settings
    assert back.params == ctrl.params
    assert (back.T, back.seed, back.steps) == (ctrl.T, ctrl.seed, 37)
    # and it steps on identically
    assert back.step(0.3, 0.1, 0.4, 0.2) == ctrl.step(0.3, 0.1, 0.4, 0.2)
    assert_array_equal(back.state, ctrl.state)
    assert DHPController.load(path, params=VehicleParams()).params == VehicleParams()


def _arrays(path: Path) -> dict[str, Any]:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _rewrite(path: Path, **changes: np.ndarray) -> Path:
    arrays = _arrays(path)
    arrays.update(changes)
    np.savez(path, **arrays)  # a well-formed npz (valid zip CRCs) with edited contents
    return path


def _one_line_error(path: Path, match: str, params: VehicleParams | None = None) -> None:
    with pytest.raises(ValueError, match=match) as exc:
        DHPController.load(path, params=params)
    msg = str(exc.value)
    assert "\n" not in msg
    assert str(path) in msg


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def test_truncated_file(saved: tuple[DHPController, Path]) -> None:
    _, path = saved
    _truncate(path)
    _one_line_error(path, "not a readable .npz file")
    gc.collect()


def test_truncated_file_does_not_leak_a_file_handle(saved: tuple[DHPController, Path]) -> None:
    _, path = saved
    _truncate(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResourceWarning)
        with pytest.raises(ValueError):
            DHPController.load(path)
        gc.collect()
    assert not [w for w in caught if issubclass(w.category, ResourceWarning)]


def test_missing_file(tmp_path: Path) -> None:
    _one_line_error(tmp_path / "nope.npz", "no such file")


def test_tampered_state_fails_the_checksum(saved: tuple[DHPController, Path]) -> None:
    _, path = saved
    state = _arrays(path)["state"]
    raw = bytearray(state.astype("<f8").tobytes())
    raw[8 * 3 + 2] ^= 0x01  # one byte of one action weight
    edited = np.frombuffer(bytes(raw), dtype="<f8")
    assert np.all(np.isfinite(edited)) and not np.array_equal(edited, state)
    _rewrite(path, state=edited)
    _one_line_error(path, "checksum mismatch")


def test_tampered_settings_fail_the_checksum(saved: tuple[DHPController, Path]) -> None:
    _, path = saved
    s = saved[0].settings
    meta = str(_arrays(path)["meta"])
    assert f'"alpha": {s.alpha}' in meta
    meta = meta.replace(f'"alpha": {s.alpha}', f'"alpha": {2 * s.alpha}')
    _rewrite(path, meta=np.array(meta))
    _one_line_error(path, "checksum mismatch")


def test_byte_edited_in_place_is_refused(saved: tuple[DHPController, Path]) -> None:
    # editing the zip member directly: the archive's own CRC or the checksum catches it
    _, path = saved
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo("state.npy")
        payload = zf.read("state.npy")
    data = bytearray(path.read_bytes())
    start = data.find(payload[:64], info.header_offset)
    assert start > 0
    data[start + len(payload) - 5] ^= 0x10  # last bytes of the state array
    path.write_bytes(bytes(data))
    _one_line_error(path, "not a readable .npz file|checksum mismatch")


def test_wrong_version(saved: tuple[DHPController, Path]) -> None:
    _, path = saved
    _rewrite(path, version=np.array(WEIGHTS_VERSION + 1))
    _one_line_error(path, f"version {WEIGHTS_VERSION + 1}; this antislip reads {WEIGHTS_VERSION}")


def test_wrong_shape(saved: tuple[DHPController, Path]) -> None:
    _, path = saved
    state = _arrays(path)["state"]
    _rewrite(path, state=np.append(state, 0.0))
    _one_line_error(path, rf"shape \({N_STATE + 1},\); expected \({N_STATE},\)")


def test_wrong_vehicle(saved: tuple[DHPController, Path]) -> None:
    _, path = saved
    _one_line_error(path, "another vehicle \\(differs in m_c\\)", params=VehicleParams(m_c=100))


def test_not_a_weights_file(saved: tuple[DHPController, Path], tmp_path: Path) -> None:
    other = tmp_path / "other.npz"
    buf = io.BytesIO()
    np.savez(buf, x=np.zeros(3))
    other.write_bytes(buf.getvalue())
    _one_line_error(other, "not an antislip weights file")
    _, path = saved
    _rewrite(path, format=np.array("something-else"))
    _one_line_error(path, "not an antislip weights file")


def test_weights_file_records_network_shapes_and_refuses_others(tmp_path: Path) -> None:
    import hashlib
    import json

    import numpy as np

    from antislip.control.dhp_controller import NETWORK_SHAPES
    from antislip.io import read_npz, write_npz

    path = tmp_path / "w.npz"
    DHPController(seed=1).save(path)
    data = read_npz(path)
    meta = json.loads(str(data["meta"]))
    assert (
        meta["network_shapes"]
        == NETWORK_SHAPES
        == {
            "action": [4, 3, 2],
            "verification": [4, 3, 2],
            "critic": [4, 3, 2],
        }
    )
    # A file from a build with other hidden layers, consistent checksum and all.
    meta["network_shapes"]["action"] = [4, 5, 2]
    text = json.dumps(meta, sort_keys=True)
    h = hashlib.sha256(np.ascontiguousarray(data["state"], dtype="<f8").tobytes())
    h.update(text.encode())
    data["meta"] = np.array(text)
    data["checksum"] = np.array(h.hexdigest())
    write_npz(path, data)
    with pytest.raises(ValueError, match=r"networks of shapes .*\[4, 5, 2\]"):
        DHPController.load(path)
