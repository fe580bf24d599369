"""Model-free RL (Stable-Baselines3 SAC, TD3, PPO) against the adaptive critic on Velocity-v0.

Setup (fixed before any run):

* conditions: ``dry`` (variant ``paper``, rho = 1), ``slippery`` (variant ``paper``,
  constant rho = 0.6, the paper's slippery zones), ``snow`` (variant ``tyre``, snow);
* training: ``antislip/Velocity-v0`` with the random excitation schedule (levels in
  [-1, 1] m/s x [-1, 1] rad/s every 2 s), episodes of 1,000 steps (10 s), actions in
  [-1, 1] (x 30 N m), reward -U of eq. (22); episode j of a run is reset with seed
  ``1000 * seed + j``, so every learner sees the same command sequences for the same seed;
* evaluation: every ``--eval-every`` training steps the current policy drives one fixed
  evaluation episode (random excitation, seed 12345, 1,000 steps from rest), without
  exploration and without learning; its RMS errors of v [m/s] and omega [rad/s] are
  taken over all 1,000 rows (state k against the commands at k, as the CLI's metrics);
* "steps to threshold": the first checkpoint from which on both RMS errors stay below
  0.02 at every later checkpoint; a run that never gets there is "not reached";
* for scale, ``pi``: the designed PI loop (docs/baselines.md) on the evaluation episode,
  through the CLI's compiled loop; it learns nothing (0 training steps);
* learners: SB3 defaults (``sac``, ``td3``, ``ppo``), the RL Zoo's Pendulum-v1 settings
  (``sac-zoo``, ``td3-zoo``, ``ppo-zoo``: hyperparams/*.yml of rl-baselines3-zoo), the
  paper-faithful adaptive critic (``dhp``: DHPSettings(), learning on line while it drives
  the training episodes; seed = the weights' seed) and, if this checkout has
  ``DHPSettings.from_preset``, the deploy preset (``dhp-deploy``:
  ``DHPSettings.from_preset("deploy", variant)``, from fresh weights like every learner);
* wall-clock per environment step: the training time (evaluations excluded) over the
  training steps, on this machine (single-threaded torch).

Needs the ``rl`` extra (torch, stable-baselines3) in its own environment; CI installs
neither. Run (one run per learner, condition and seed; results in OUT/runs/*.json)::

    /tmp/rlvenv/bin/python docs/studies/model_free.py run --out /tmp/gym-study \\
        --learners sac td3 ppo dhp --conditions dry slippery snow --seeds 0 1 2 3 4 \\
        --budget sac=100000 td3=100000 ppo=100000 dhp=20000
    /tmp/rlvenv/bin/python docs/studies/model_free.py table --out /tmp/gym-study

``table`` prints the markdown table of docs/model-free.md from the run files.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import antislip
import antislip.envs  # noqa: F401  (registers the environments)
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.control.gains import DESIGNED_PI, DESIGNED_TYRE_PI
from antislip.control.spec import pi_controller
from antislip.envs.velocity import VelocityEnv
from antislip.io import write_json, write_text
from antislip.loops.log import log_series
from antislip.loops.runner import closed_loop

CONDITIONS: dict[str, dict[str, str]] = {
    "dry": {"variant": "paper", "road": "constant:1.0"},
    "slippery": {"variant": "paper", "road": "constant:0.6"},
    "snow": {"variant": "tyre", "road": "surface:snow"},
}
LEARNERS = ("pi", "sac", "sac-zoo", "td3", "td3-zoo", "ppo", "ppo-zoo", "dhp", "dhp-deploy")
THRESHOLD = 0.02
#: A looser threshold reported beside it (the designed PI loop itself sits near 0.02).
LOOSE = 0.05
EVAL_SEED = 12345
EPISODE = 1000
DEFAULT_BUDGET = {"sac": 20_000, "td3": 20_000, "ppo": 50_000, "dhp": 20_000}


def make_env(condition: str) -> VelocityEnv:
    """A Velocity-v0 environment of the condition (random excitation, 1,000-step episodes)."""
    return VelocityEnv(**CONDITIONS[condition], schedule="random", episode_steps=EPISODE)


def evaluate(condition: str, act: Callable[[np.ndarray], np.ndarray]) -> tuple[float, float]:
    """RMS errors (v, omega) of one fixed evaluation episode driven by ``act(obs)``."""
    env = make_env(condition)
    obs, _ = env.reset(seed=EVAL_SEED)
    ev, ew = [], []
    for _ in range(EPISODE):
        ev.append(obs[0] - obs[2])
        ew.append(obs[1] - obs[3])
        obs, _, term, _, _ = env.step(act(obs))
        if term:  # diverged: the remaining rows count as the bound's error
            pad = EPISODE - len(ev)
            ev += [50.0] * pad
            ew += [50.0] * pad
            break
    return float(np.sqrt(np.mean(np.square(ev)))), float(np.sqrt(np.mean(np.square(ew))))


def steps_to_threshold(curve: list[list[float]], threshold: float = THRESHOLD) -> int | None:
    """First checkpoint from which on both RMS errors stay below ``threshold`` (None: never)."""
    first = None
    for step, rv, rw in curve:
        if rv < threshold and rw < threshold:
            first = int(step) if first is None else first
        else:
            first = None
    return first


class EpisodeSeeds:
    """Reset seeds of a run's training episodes: 1000 * seed + j for episode j."""

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self.j = 0

    def next(self) -> int:
        self.j += 1
        return 1000 * self.seed + self.j - 1


def _seeded(condition: str, seed: int) -> Any:
    """A training environment whose every reset takes the run's next episode seed."""
    import gymnasium as gym

    class Seeded(gym.Wrapper):  # type: ignore[misc]
        def __init__(self, env: Any, seeds: EpisodeSeeds) -> None:
            super().__init__(env)
            self.seeds = seeds

        def reset(self, **kwargs: Any) -> Any:
            kwargs["seed"] = self.seeds.next()
            return self.env.reset(**kwargs)

    return Seeded(make_env(condition), EpisodeSeeds(seed))


# -- the designed PI loop, for scale -------------------------------------------------------------
def run_pi(learner: str, condition: str, seed: int, budget: int, every: int) -> dict[str, Any]:
    """The designed PI loop on the evaluation episode (the CLI's compiled loop; it learns nothing).

    The gains are the project's designs for the plant (docs/baselines.md): the paper plant's
    under ``paper``, the tyre plant's under ``tyre``. Its errors show what 0.02 asks for.
    """
    env = make_env(condition)
    env.reset(seed=EVAL_SEED)
    gains = DESIGNED_TYRE_PI if CONDITIONS[condition]["variant"] == "tyre" else DESIGNED_PI
    cmd = env.commands[:EPISODE]
    out = closed_loop(pi_controller(gains), env.setup.plant, EPISODE, commands=cmd)
    log = log_series(out.log, ("v", "omega", "v_d", "omega_d"))
    rv = float(np.sqrt(np.mean((log["v"] - log["v_d"]) ** 2)))
    rw = float(np.sqrt(np.mean((log["omega"] - log["omega_d"]) ** 2)))
    return {"curve": [[0, rv, rw]], "train_seconds": 0.0, "steps": 0}


# -- the adaptive critic --------------------------------------------------------------------------
def dhp_settings(learner: str, condition: str) -> DHPSettings | None:
    """The adaptive critic's settings: paper-faithful, or the deploy preset where it exists.

    A checkout without ``DHPSettings.from_preset`` (before the deploy preset) gives None,
    and ``dhp-deploy`` runs are refused.
    """
    if learner == "dhp":
        return DHPSettings()
    preset = getattr(DHPSettings, "from_preset", None)
    if preset is None:
        return None
    return preset("deploy", variant=CONDITIONS[condition]["variant"])  # type: ignore[no-any-return]


def _wheels(obs: np.ndarray, ctrl: DHPController) -> tuple[float, float]:
    """The wheel speeds a controller that reads the encoders gets (tyre: observed), else NaN."""
    if getattr(ctrl, "measures_wheels", False):
        return float(obs[4]), float(obs[5])
    return math.nan, math.nan


def run_dhp(learner: str, condition: str, seed: int, budget: int, every: int) -> dict[str, Any]:
    """The adaptive critic learning on line while it drives the training episodes."""
    settings = dhp_settings(learner, condition)
    if settings is None:
        raise SystemExit(f"{learner}: DHPSettings.from_preset does not exist in this checkout")
    env = _seeded(condition, seed)
    plant = env.unwrapped.setup.plant
    ctrl = DHPController(settings, params=plant.params, T=plant.T, seed=seed)
    tau = env.unwrapped.tau_max
    curve: list[list[float]] = []
    train = 0.0
    obs, _ = env.reset()
    for k in range(1, budget + 1):
        t0 = time.perf_counter()
        tl, tr = ctrl.step(*obs[:4], True, *_wheels(obs, ctrl))
        obs, _, term, trunc, _ = env.step(np.array([tl, tr]) / tau)
        if term or trunc:
            obs, _ = env.reset()
        train += time.perf_counter() - t0
        if k % every == 0:
            frozen = DHPController(settings, ctrl.params, plant.T, seed, state=ctrl.state.copy())

            def act(o: np.ndarray, c: DHPController = frozen) -> np.ndarray:
                return np.array(c.step(*o[:4], False, *_wheels(o, c))) / tau

            curve.append([k, *evaluate(condition, act)])
    return {"curve": curve, "train_seconds": train, "steps": budget}


# -- Stable-Baselines3 -----------------------------------------------------------------------------
def sb3_model(learner: str, condition: str, seed: int) -> Any:
    """The SB3 model of a learner: SB3 defaults, or the RL Zoo's Pendulum-v1 settings."""
    import torch
    from stable_baselines3 import PPO, SAC, TD3
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.noise import NormalActionNoise

    torch.set_num_threads(1)
    algo = learner.split("-")[0]
    zoo = learner.endswith("-zoo")
    if algo == "ppo":
        n_envs = 4 if zoo else 1
        seeds = EpisodeSeeds(seed)
        import gymnasium as gym

        class Seeded(gym.Wrapper):  # type: ignore[misc]
            def reset(self, **kwargs: Any) -> Any:
                kwargs["seed"] = seeds.next()
                return self.env.reset(**kwargs)

        env = make_vec_env(lambda: Seeded(make_env(condition)), n_envs=n_envs)
        kw: dict[str, Any] = {}
        if zoo:
            kw = dict(n_steps=1024, gae_lambda=0.95, gamma=0.9, n_epochs=10, ent_coef=0.0,
                      learning_rate=1e-3, clip_range=0.2, use_sde=True,
                      sde_sample_freq=4)  # fmt: skip
        return PPO("MlpPolicy", env, seed=seed, device="cpu", **kw)
    env = _seeded(condition, seed)
    if algo == "sac":
        kw = {"learning_rate": 1e-3} if zoo else {}
        return SAC("MlpPolicy", env, seed=seed, device="cpu", **kw)
    kw = {}
    if zoo:
        kw = dict(gamma=0.98, buffer_size=200_000, learning_starts=10_000, gradient_steps=1,
                  train_freq=1, learning_rate=1e-3, policy_kwargs={"net_arch": [400, 300]},
                  action_noise=NormalActionNoise(np.zeros(2), 0.1 * np.ones(2)))  # fmt: skip
    return TD3("MlpPolicy", env, seed=seed, device="cpu", **kw)


def run_sb3(learner: str, condition: str, seed: int, budget: int, every: int) -> dict[str, Any]:
    """Train an SB3 learner for ``budget`` environment steps, evaluating every ``every``."""
    from stable_baselines3.common.callbacks import BaseCallback

    model = sb3_model(learner, condition, seed)
    curve: list[list[float]] = []
    clock = {"eval": 0.0}

    class Checkpoints(BaseCallback):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__()
            self.next = every

        def _on_step(self) -> bool:
            while self.num_timesteps >= self.next:
                t0 = time.perf_counter()

                def act(o: np.ndarray) -> np.ndarray:
                    return model.predict(o, deterministic=True)[0]

                curve.append([self.next, *evaluate(condition, act)])
                clock["eval"] += time.perf_counter() - t0
                self.next += every
            return True

    t0 = time.perf_counter()
    model.learn(total_timesteps=budget, callback=Checkpoints())
    total = time.perf_counter() - t0
    # SB3 rounds a budget up to whole rollouts (PPO): count the steps it took.
    steps = int(model.num_timesteps)
    return {"curve": curve, "train_seconds": total - clock["eval"], "steps": steps}


# -- the command line -----------------------------------------------------------------------------
def run(args: argparse.Namespace) -> None:
    budgets = dict(DEFAULT_BUDGET)
    for item in args.budget:
        name, _, value = item.partition("=")
        budgets[name] = int(value)
    out = Path(args.out) / "runs"
    for condition in args.conditions:  # compile the kernels before any clock starts
        evaluate(condition, lambda o: np.zeros(2))
        for learner in args.learners:
            settings = dhp_settings(learner, condition) if learner.startswith("dhp") else None
            if settings is not None:
                warm = DHPController(settings)
                warm.step(0.0, 0.0, 0.1, 0.0, True, *_wheels(np.ones(6), warm))
    for condition in args.conditions:
        for learner in args.learners:
            for seed in args.seeds:
                path = out / f"{condition}-{learner}-{seed}.json"
                if path.exists() and not args.force:
                    continue
                algo = learner.split("-")[0]
                budget = budgets.get(learner, budgets.get(algo, 0))
                fn = {"dhp": run_dhp, "pi": run_pi}.get(algo, run_sb3)
                t0 = time.perf_counter()
                rec = fn(learner, condition, seed, budget, args.eval_every)
                rec.update(
                    learner=learner, condition=condition, seed=seed, eval_every=args.eval_every,
                    wall_seconds=time.perf_counter() - t0, machine=platform.processor() or
                    platform.machine(), antislip=antislip.__version__,
                )  # fmt: skip
                write_json(path, rec)
                last = rec["curve"][-1] if rec["curve"] else [0, math.nan, math.nan]
                ms = 1e3 * rec["train_seconds"] / max(rec["steps"], 1)
                print(
                    f"{path.name}: to threshold {steps_to_threshold(rec['curve'])}, "
                    f"final rms v {last[1]:.4f} omega {last[2]:.4f}, {ms:.3f} ms/step",
                    flush=True,
                )


def _median(xs: list[float]) -> float:
    return float(np.median(xs)) if xs else math.nan


def table(args: argparse.Namespace) -> str:
    """The markdown table of the run files under OUT/runs: medians over the seeds.

    "steps to" columns: the median over the runs that got there. "best checkpoint" is, per
    run, the smallest over the checkpoints of the larger of the two RMS errors (v in m/s,
    omega in rad/s, read as numbers), then the median over the seeds.
    """
    recs = [json.loads(p.read_text()) for p in sorted((Path(args.out) / "runs").glob("*.json"))]
    lines = [
        "| condition | learner | budget [steps] | seeds | reached 0.02 | steps to 0.02 | "
        "reached 0.05 | steps to 0.05 | final RMS v [m/s] | final RMS omega [rad/s] | "
        "best checkpoint | wall per env step [ms] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for condition in CONDITIONS:
        for learner in LEARNERS:
            rs = [r for r in recs if r["condition"] == condition and r["learner"] == learner]
            if not rs:
                continue
            reached = [s for r in rs if (s := steps_to_threshold(r["curve"])) is not None]
            loose = [s for r in rs if (s := steps_to_threshold(r["curve"], LOOSE)) is not None]
            fin_v = [r["curve"][-1][1] for r in rs if r["curve"]]
            fin_w = [r["curve"][-1][2] for r in rs if r["curve"]]
            wall = [1e3 * r["train_seconds"] / r["steps"] for r in rs if r["steps"]]
            best = [min(max(v, w) for _, v, w in r["curve"]) for r in rs if r["curve"]]
            budgets = sorted({r["steps"] for r in rs})
            to = f"{_median(reached):,.0f}" if reached else "not reached"
            to_loose = f"{_median(loose):,.0f}" if loose else "not reached"
            lines.append(
                f"| {condition} | {learner} | {', '.join(f'{b:,}' for b in budgets)} | "
                f"{len(rs)} | {len(reached)}/{len(rs)} | {to} | {len(loose)}/{len(rs)} | "
                f"{to_loose} | {_median(fin_v):.4f} | "
                f"{_median(fin_w):.4f} | {_median(best):.4f} | "
                + (f"{_median(wall):.3f} |" if wall else "- |")
            )
    text = "\n".join(lines) + "\n"
    if args.write:
        write_text(args.write, text)
    return text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="train and evaluate; one JSON file a run", allow_abbrev=False)
    r.add_argument("--out", required=True)
    r.add_argument("--learners", nargs="+", default=["sac", "td3", "ppo", "dhp"], choices=LEARNERS)
    r.add_argument("--conditions", nargs="+", default=list(CONDITIONS), choices=list(CONDITIONS))
    r.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    r.add_argument("--budget", nargs="*", default=[], help="learner=steps, e.g. sac=100000")
    r.add_argument("--eval-every", type=int, default=2000)
    r.add_argument("--force", action="store_true", help="redo runs whose file exists")
    t = sub.add_parser("table", help="the markdown table of the run files", allow_abbrev=False)
    t.add_argument("--out", required=True)
    t.add_argument("--write", default=None, help="also write the table to this file")
    args = ap.parse_args(argv)
    if args.cmd == "run":
        run(args)
    else:
        sys.stdout.write(table(args))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
