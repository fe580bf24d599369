"""The Gymnasium environments: registration, Gymnasium's checker, CLI equality, determinism.

The equality tests replay the torques of a CLI-path run (the compiled loop with a PI
controller, :func:`antislip.experiments.tracking.velocity_response` and
:func:`~antislip.experiments.tracking.track`) through an environment and ask for the same
states bit for bit: the environment steps the loop's own plant code, so anything else is a
second implementation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import antislip.envs  # noqa: E402
from antislip.control.dhp import utility  # noqa: E402
from antislip.envs import TRACK_ID, VELOCITY_ID, TrackEnv, VelocityEnv  # noqa: E402
from antislip.errors import AntislipInputError  # noqa: E402
from antislip.experiments.learning import simulation1_commands  # noqa: E402
from antislip.experiments.tracking import (  # noqa: E402
    TrackingConfig,
    track,
    velocity_response,
)
from antislip.model.plant import PlantConfig  # noqa: E402
from antislip.model.roads import parse_road  # noqa: E402


def _replay(env: VelocityEnv | TrackEnv, torques: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """States (x, y, theta, v, omega) at steps 0..n and observations, torques held in turn."""
    obs, _ = env.reset(seed=0)
    states, seen = [env.state[:5]], [obs]
    for tl, tr in torques:
        obs, _, term, _, _ = env.step(np.array([tl, tr]))
        assert not term
        states.append(env.state[:5])
        seen.append(obs)
    return np.array(states), np.array(seen)


def test_both_ids_are_registered_and_make_works() -> None:
    assert VELOCITY_ID in gym.registry and TRACK_ID in gym.registry
    antislip.envs.register()  # again: a no-op
    env = gym.make(VELOCITY_ID)
    assert isinstance(env.unwrapped, VelocityEnv)
    env2 = gym.make("antislip.envs:antislip/Track-v0")
    assert isinstance(env2.unwrapped, TrackEnv)


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        (VELOCITY_ID, {}),
        (VELOCITY_ID, {"variant": "tyre", "road": "surface:snow", "schedule": "random"}),
        (VELOCITY_ID, {"normalize_actions": False}),
        (VELOCITY_ID, {"dtype": np.float64}),
        (TRACK_ID, {}),
        (TRACK_ID, {"variant": "tyre"}),
        (TRACK_ID, {"dtype": "float64"}),
    ],
)
def test_gymnasium_env_checker_passes(env_id: str, kwargs: dict[str, object]) -> None:
    # pytest turns every warning into an error, so the checker's warnings fail this too;
    # torques in N m draw its one recommendation (a [-1, 1] action space), and only that.
    env = gym.make(env_id, **kwargs).unwrapped
    if kwargs.get("normalize_actions") is False:
        with pytest.warns(UserWarning, match="symmetric and normalized space"):
            check_env(env, skip_render_check=True)
    else:
        check_env(env, skip_render_check=True)


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [(VELOCITY_ID, {}), (VELOCITY_ID, {"variant": "tyre"}), (TRACK_ID, {})],
)
def test_stable_baselines3_env_checker_passes(env_id: str, kwargs: dict[str, object]) -> None:
    # SB3's own checker (where SB3 is installed: the rl extra), every warning an error: it
    # warns on a float64 action space, which the float32 default is for.
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3_checker.check_env(gym.make(env_id, **kwargs).unwrapped, warn=True)


@pytest.mark.parametrize("cls", [VelocityEnv, TrackEnv])
def test_spaces_are_float32_and_the_plant_float64(cls: type) -> None:
    narrow, wide = cls(), cls(dtype=np.float64)
    for env, dt in ((narrow, np.float32), (wide, np.float64)):
        assert env.observation_space.dtype == dt and env.action_space.dtype == dt
    o32, _ = narrow.reset(seed=0)
    o64, _ = wide.reset(seed=0)
    for _ in range(40):
        assert o32.dtype == np.float32 and o64.dtype == np.float64
        assert narrow.observation_space.contains(o32) and wide.observation_space.contains(o64)
        # the same float64 plant inside: the float32 observation is the float64 one rounded
        np.testing.assert_array_equal(o32, o64.astype(np.float32))
        np.testing.assert_array_equal(narrow.state, wide.state)
        a = narrow.action_space.sample()
        o32, r32, *_ = narrow.step(a)
        o64, r64, *_ = wide.step(a.astype(np.float64))
        assert isinstance(r32, float) and r32 == r64


def test_a_torque_bound_that_is_no_float32_gives_a_float32_space() -> None:
    env = VelocityEnv(normalize_actions=False, tau_max=12.3)
    assert env.action_space.high[0] == np.float32(12.3) and env.action_bound == 12.3
    env.reset(seed=0)
    env.step(env.action_space.high)  # clipped to 12.3 N m inside
    assert env.torques(env.action_space.high) == (12.3, 12.3)


@pytest.mark.parametrize("dtype", [np.float16, "int32", "complex128", bool, None, "float", "f8x"])
def test_other_dtypes_are_refused_in_one_line(dtype: object) -> None:
    if dtype == "float":  # numpy reads "float" as float64: accepted
        assert VelocityEnv(dtype=dtype).observation_space.dtype == np.float64
        return
    with pytest.raises(AntislipInputError, match="dtype") as err:
        VelocityEnv(dtype=dtype)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("variant", "road"),
    [("paper", "constant:1.0"), ("paper", "constant:0.6"), ("traction", "road2"),
     ("tyre", "surface:snow")],
)  # fmt: skip
def test_velocity_episode_equals_the_cli_loop(variant: str, road: str) -> None:
    n = 300
    plant = PlantConfig(variant=variant, road=parse_road(road))
    cmd = simulation1_commands(n)
    cmd[:, 0] += 0.5  # a step the PI loop must work for
    run = velocity_response("pi", cmd, plant)
    torques = np.stack([run.series["tau_l"], run.series["tau_r"]], axis=1)
    env = VelocityEnv(
        variant=variant, road=road, episode_steps=n, normalize_actions=False, tau_max=1e4,
        commands=cmd,
    )  # fmt: skip
    states, obs = _replay(env, torques)
    logged = np.stack([run.series[k] for k in ("x", "y", "theta", "v", "omega")], axis=1)
    np.testing.assert_array_equal(states[:n], logged)
    np.testing.assert_array_equal(states[n], run.extras["final_state"][:5])
    # the observation is float32 (the space's dtype): the commands compared at float32
    np.testing.assert_array_equal(obs[:n, 2:4], cmd.astype(np.float32))


def test_velocity_scenario_csv_commands_equal_the_cli_loop(tmp_path: Path) -> None:
    csv = tmp_path / "cmd.csv"
    csv.write_text("t,v_d,omega_d\n0,0.2,0.0\n0.5,0.8,-0.4\n1.2,0.1,0.3\n")
    scn = tmp_path / "s.toml"
    scn.write_text('kind = "learn"\nroad = "constant:0.6"\n[learn]\ncommands = "cmd.csv"\n')
    env = VelocityEnv(scn, episode_steps=200, normalize_actions=False, tau_max=1e4)
    cmd = env.reset()[0]
    commands = env.commands[:200]
    assert cmd[2] == pytest.approx(0.2)
    run = velocity_response("pi", commands, env.setup.plant)
    torques = np.stack([run.series["tau_l"], run.series["tau_r"]], axis=1)
    states, _ = _replay(env, torques)
    np.testing.assert_array_equal(states[:200, 3], run.series["v"])
    np.testing.assert_array_equal(states[:200, 4], run.series["omega"])


@pytest.mark.parametrize("variant", ["paper", "tyre"])
def test_track_episode_equals_the_cli_tracking_run(variant: str) -> None:
    cfg = TrackingConfig(plant=PlantConfig(variant=variant, road=parse_road("road2")))
    run = track("pi", cfg)
    env = TrackEnv(variant=variant, road="road2", normalize_actions=False, tau_max=1e4)
    assert env.episode_steps == cfg.n_steps
    torques = np.stack([run.series["tau_l"], run.series["tau_r"]], axis=1)
    states, obs = _replay(env, torques)
    logged = np.stack([run.series[k] for k in ("x", "y", "theta", "v", "omega")], axis=1)
    np.testing.assert_array_equal(states[: cfg.n_steps], logged)
    # the posture controller's commands and errors, as the loop's step 1 computed them,
    # rounded to the float32 of the observation space
    for j, name in enumerate(("v_d", "omega_d", "e_x", "e_y")):
        want = run.series[name].astype(np.float32)
        np.testing.assert_array_equal(obs[: cfg.n_steps, 2 + j], want)


def test_the_replay_check_sees_a_changed_torque() -> None:
    # The equality tests must be able to fail: one torque changed by 1e-9 N m shows.
    n = 50
    cmd = simulation1_commands(n) + 0.3
    run = velocity_response("pi", cmd)
    torques = np.stack([run.series["tau_l"], run.series["tau_r"]], axis=1)
    torques[10, 0] += 1e-9
    env = VelocityEnv(episode_steps=n, normalize_actions=False, tau_max=1e4, commands=cmd)
    states, _ = _replay(env, torques)
    assert not np.array_equal(states[:n, 3], run.series["v"])


def _rollout(env: gym.Env, seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(7)
    obs, _ = env.reset(seed=seed)
    out, rewards = [obs], []
    for _ in range(n):
        obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 2))
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            obs, _ = env.reset()
            out.append(obs)
    return np.array(out), np.array(rewards)


@pytest.mark.parametrize("env_id", [VELOCITY_ID, TRACK_ID])
def test_same_seed_same_episode_bit_for_bit(env_id: str) -> None:
    kw = {"schedule": "random", "episode_steps": 120} if env_id == VELOCITY_ID else {}
    a = _rollout(gym.make(env_id, **kw), 3, 300)
    b = _rollout(gym.make(env_id, **kw), 3, 300)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_random_schedule_follows_the_seed() -> None:
    env = VelocityEnv(schedule="random")
    env.reset(seed=1)
    c1 = env.commands
    env.reset(seed=1)
    np.testing.assert_array_equal(env.commands, c1)
    env.reset(seed=2)
    assert not np.array_equal(env.commands, c1)
    assert np.all(c1[0] == 0.0) and np.abs(c1[:, 0]).max() <= 1.0


def test_reward_is_minus_the_utility_of_eq_22() -> None:
    # float64 observations: the reward is computed from the float64 state inside
    env = VelocityEnv(
        schedule="random", overrides={"controller.dhp.sigma_v": 0.5}, dtype=np.float64
    )
    obs, _ = env.reset(seed=4)
    for _ in range(20):
        obs, r, _, _, _ = env.step(np.array([0.3, 0.1]))
        assert r == -utility(obs[0], obs[1], obs[2], obs[3], 0.5, 0.25)


def test_normalized_actions_are_torques_over_tau_max() -> None:
    a = VelocityEnv(episode_steps=30)
    b = VelocityEnv(episode_steps=30, normalize_actions=False)
    assert b.action_space.high[0] == 30.0
    sa, _ = _replay(a, np.full((30, 2), 0.5))
    sb, _ = _replay(b, np.full((30, 2), 15.0))
    np.testing.assert_array_equal(sa, sb)
    # actions outside the space are clipped into it
    sc, _ = _replay(VelocityEnv(episode_steps=30), np.full((30, 2), 7.0))
    sd, _ = _replay(VelocityEnv(episode_steps=30), np.full((30, 2), 1.0))
    np.testing.assert_array_equal(sc, sd)


def test_episode_truncates_at_its_length_and_terminates_on_divergence() -> None:
    env = VelocityEnv(episode_steps=5)
    env.reset(seed=0)
    flags = [env.step(np.zeros(2))[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]
    wild = VelocityEnv(normalize_actions=False, tau_max=1e5, episode_steps=10_000)
    wild.reset(seed=0)
    for _ in range(10_000):
        obs, r, term, trunc, _ = wild.step(np.array([1e5, 1e5]))
        if term:
            break
    assert term and not trunc
    assert wild.observation_space.contains(obs) and np.isfinite(r)


def test_scenario_file_sets_the_plant(tmp_path: Path) -> None:
    scn = tmp_path / "snow.toml"
    scn.write_text('kind = "learn"\nroad = "surface:snow"\n[plant]\nvariant = "tyre"\n')
    env = gym.make(VELOCITY_ID, scenario=str(scn))
    u = env.unwrapped
    assert u.setup.plant.variant == "tyre" and u.observation_space.shape == (6,)
    assert "snow" in u.setup.plant.road.name
    trk = tmp_path / "trk.toml"
    trk.write_text('kind = "track"\nroad = "road3"\n[path]\nv_ref = 0.8\n')
    t = gym.make(TRACK_ID, scenario=str(trk)).unwrapped
    assert t.setup.path.v_ref == 0.8 and t.setup.plant.road.name == "road3"


@pytest.mark.parametrize(
    ("text", "kind", "needle"),
    [
        ('kind = "learn"\n[plant]\nvarient = "tyre"\n', "velocity", "varient"),
        ('kind = "learn"\n', "track", "kind = 'learn'"),
        ('kind = "simulate"\n', "velocity", "kind = 'simulate'"),
        ('kind = "learn"\n[faults]\nnoise_v = 0.1\n', "velocity", "noise"),
    ],
)
def test_bad_scenarios_give_one_line(tmp_path: Path, text: str, kind: str, needle: str) -> None:
    scn = tmp_path / "bad.toml"
    scn.write_text(text)
    cls = VelocityEnv if kind == "velocity" else TrackEnv
    with pytest.raises(AntislipInputError) as err:
        cls(scn)
    msg = str(err.value)
    assert needle in msg and "\n" not in msg


def test_bad_keyword_values_give_one_line() -> None:
    for kw in ({"schedule": "sine"}, {"road": "road9"}, {"variant": "slick"},
               {"episode_steps": 0}, {"render_mode": "human"}):  # fmt: skip
        with pytest.raises(AntislipInputError) as err:
            VelocityEnv(**kw)  # type: ignore[arg-type]
        assert "\n" not in str(err.value)


@pytest.mark.parametrize("cls", [VelocityEnv, TrackEnv])
def test_render_draws_the_robot_over_the_surface_map(cls: type) -> None:
    env = cls(render_mode="rgb_array", road="road2")
    env.reset(seed=0)
    for _ in range(30):
        env.step(np.array([0.5, 0.6]))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 10  # a map, not a blank frame
    assert cls().render() is None


@pytest.mark.parametrize("cls", [VelocityEnv, TrackEnv])
def test_a_finished_episode_and_a_nan_action_are_refused_in_one_line(cls: type) -> None:
    env = cls() if cls is TrackEnv else cls(episode_steps=3)
    env.reset(seed=0)
    with pytest.raises(AntislipInputError, match="is not finite"):
        env.step(np.array([np.nan, 0.0]))
    truncated = terminated = False
    while not (truncated or terminated):
        _, _, terminated, truncated, _ = env.step(np.zeros(2))
    with pytest.raises(AntislipInputError, match="episode has ended"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    env.step(np.zeros(2))  # a reset starts the next one
