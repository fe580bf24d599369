"""The vector environment: N robots in one compiled call equal N single environments."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from antislip.envs import VELOCITY_ID, VelocityEnv, VelocityVectorEnv  # noqa: E402
from antislip.envs.vector import PARALLEL_FROM  # noqa: E402
from antislip.errors import AntislipInputError  # noqa: E402


def _singles(n: int, seed: int, steps: int, actions: np.ndarray, **kw: object) -> tuple:
    """N single environments seeded seed + i, autoreset as NEXT_STEP, stacked per step."""
    envs = [VelocityEnv(**kw) for _ in range(n)]  # type: ignore[arg-type]
    obs = np.array([e.reset(seed=seed + i)[0] for i, e in enumerate(envs)])
    done = np.zeros(n, dtype=bool)
    out = [(obs, None, None, None)]
    for k in range(steps):
        o, r, te, tr = np.zeros_like(obs), np.zeros(n), np.zeros(n, bool), np.zeros(n, bool)
        for i, e in enumerate(envs):
            if done[i]:
                o[i] = e.reset()[0]
            else:
                o[i], r[i], te[i], tr[i], _ = e.step(actions[k, i])
        done = te | tr
        out.append((o, r, te, tr))
    return out


@pytest.mark.parametrize(
    ("n", "kw"),
    [
        (5, {"schedule": "random", "episode_steps": 40}),
        (5, {"variant": "tyre", "road": "surface:snow", "schedule": "random", "episode_steps": 25}),
        (5, {"road": "road2", "episode_steps": 60}),
        (PARALLEL_FROM + 3, {"schedule": "random", "episode_steps": 30}),  # the prange kernel
    ],
)
def test_vector_env_equals_n_single_envs(n: int, kw: dict[str, object]) -> None:
    steps = 130  # several episodes each, so autoreset is compared too
    rng = np.random.default_rng(11)
    actions = rng.uniform(-1.2, 1.2, size=(steps, n, 2))
    ref = _singles(n, 100, steps, actions, **kw)
    vec = VelocityVectorEnv(n, **kw)  # type: ignore[arg-type]
    obs, _ = vec.reset(seed=100)
    np.testing.assert_array_equal(obs, ref[0][0])
    for k in range(steps):
        o, r, te, tr, _ = vec.step(actions[k])
        np.testing.assert_array_equal(o, ref[k + 1][0])
        np.testing.assert_array_equal(r, ref[k + 1][1])
        np.testing.assert_array_equal(te, ref[k + 1][2])
        np.testing.assert_array_equal(tr, ref[k + 1][3])
    assert any(ref[k][3].any() for k in range(1, steps))  # episodes did end


def test_vector_env_check_sees_a_changed_action() -> None:
    # float64 observations: a 1e-12 change of the action is below float32's resolution
    vec = VelocityVectorEnv(3, schedule="random", dtype=np.float64)
    one = VelocityEnv(schedule="random", dtype=np.float64)
    vec.reset(seed=0)
    one.reset(seed=1)
    a = np.full((3, 2), 0.4)
    o, *_ = vec.step(a)
    o1, *_ = one.step(a[1] + 1e-12)
    assert not np.array_equal(o[1], o1)


def test_make_vec_and_seeds() -> None:
    vec = gym.make_vec(VELOCITY_ID, num_envs=4, vectorization_mode="vector_entry_point")
    assert isinstance(vec.unwrapped, VelocityVectorEnv)
    assert vec.observation_space.shape == (4, 4) and vec.action_space.shape == (4, 2)
    assert vec.observation_space.dtype == np.float32 and vec.action_space.dtype == np.float32
    assert vec.reset(seed=0)[0].dtype == np.float32
    wide = VelocityVectorEnv(2, dtype=np.float64)
    assert wide.single_observation_space.dtype == np.float64
    assert wide.reset(seed=0)[0].dtype == np.float64
    u = vec.unwrapped
    u_seeded = VelocityVectorEnv(2, schedule="random")
    u_seeded.reset(seed=[7, 9])
    single = VelocityEnv(schedule="random")
    single.reset(seed=9)
    np.testing.assert_array_equal(u_seeded._commands[1], single.commands)
    with pytest.raises(AntislipInputError):
        u_seeded.reset(seed=[1, 2, 3])
    with pytest.raises(AntislipInputError):
        u.step(np.zeros((3, 2)))
    with pytest.raises(AntislipInputError):
        VelocityVectorEnv(2, render_mode="rgb_array")


@pytest.mark.parametrize("shape", [(4,), (6,), (7, 4), (1024, 6)])
def test_the_compiled_observation_clip_is_numpy_s(shape: tuple[int, ...]) -> None:
    """One robot's observation and the vector env's rows: the bits of nan_to_num then clip."""
    from antislip.envs.env_steps import clipped_observation

    rng = np.random.default_rng(len(shape) * 100 + shape[-1])
    obs = rng.normal(0.0, 30.0, size=shape)
    special = rng.random(shape)
    obs[special < 0.05] = np.nan
    obs[(special >= 0.05) & (special < 0.1)] = np.inf
    obs[(special >= 0.1) & (special < 0.15)] = -np.inf
    obs[(special >= 0.15) & (special < 0.2)] = -0.0
    hi = rng.uniform(0.5, 20.0, size=shape[-1])
    got = clipped_observation(obs, hi)
    want = np.clip(np.nan_to_num(obs, nan=0.0), -hi, hi)
    assert got.shape == obs.shape
    assert got.tobytes() == want.tobytes()
    assert not np.shares_memory(got, obs)
