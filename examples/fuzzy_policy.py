"""The study's fuzzy rudder controllers as policies of the Gymnasium environment.

A floats rudder controller (type-1, or interval type-2 at some FOU size) is a function from the
heading error e to the rudder *change* Δr, with its own memory (e of the previous step, for de).
That is exactly a policy of ``floats/Sailing-v0``, whose action is Δr. Run through the env, it
sails the same trajectory as ``floats sail`` and gets the same RMSE, bit for bit: the env's loop
is ``simulate()``'s, and the policy reads the heading error from ``info["e_deg"]`` (float64) rather
than from the float32 observation (feeding the observation's rounded e instead changes the
controller's output in the last bits).

    python examples/fuzzy_policy.py                         # single-25, wind A, seed 0
    python examples/fuzzy_policy.py --course double-50 --wind G --seed 3 --fou 20
    python examples/fuzzy_policy.py --vector 8              # 8 seeds at once, vector env

prints, for T1 and IT2, the RMSE from the env and from ``floats.control.simulate`` and whether
they are identical; ``floats sail --course C --wind W --seed K --json`` prints the same number.
"""

from __future__ import annotations

import argparse
import sys

import gymnasium as gym
import numpy as np

import floats.envs  # noqa: F401  (registers floats/Sailing-v0)
from floats.control import ControllerSpec, RunSetup, make_rudder, simulate


class FuzzyPolicy:
    """A floats rudder controller (``ControllerSpec``: t1, it2, file) as a policy for ``n``
    boats: ``action = policy(obs, info)`` gives Δr per boat, shape (n, 1) (or (1,) for n = 1)."""

    def __init__(self, spec: ControllerSpec, n: int = 1, rate_hz: float = 1.0):
        self.spec = spec
        self.n = n
        self.rudder = make_rudder(spec, rate_hz)
        self.reset()

    def reset(self, mask=None) -> None:
        """Forget the past (all boats, or the boats in ``mask``) at the start of an episode."""
        self.rudder.reset(self.n, None if mask is None else np.asarray(mask, dtype=bool))

    def __call__(self, obs, info) -> np.ndarray:
        e = np.asarray(info["e_deg"], dtype=np.float64).reshape(self.n)
        self.rudder.step(e)
        delta = self.rudder.last_delta_deg.copy()
        return delta.reshape(self.n, 1) if self.n > 1 else delta.reshape(1)


def run_episode(env, policy: FuzzyPolicy, *, seed=None, options=None) -> dict:
    """Sail one episode with a policy; returns the env's episode metrics (``info["metrics"]``)."""
    policy.reset()
    obs, info = env.reset(seed=seed, options=options)
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        if terminated or truncated:
            return info["metrics"]


def run_vector(spec: ControllerSpec, course: str, wind: str, wind_seeds, **env_kwargs) -> list:
    """One episode per wind seed, all at once in the batch-World vector env; returns the
    metrics of each sub-env's first episode, in order."""
    n = len(wind_seeds)
    envs = gym.make_vec("floats/Sailing-v0", num_envs=n, vectorization_mode="vector_entry_point",
                        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP, course=course,
                        wind=wind, **env_kwargs)
    policy = FuzzyPolicy(spec, n=n, rate_hz=env_kwargs.get("rate_hz", 1.0))
    obs, info = envs.reset(options={"wind_seed": list(wind_seeds)})
    first: list = [None] * n
    while any(m is None for m in first):
        obs, reward, terminated, truncated, info = envs.step(policy(obs, info))
        ended = terminated | truncated
        if ended.any():
            final = info["final_info"]["metrics"]
            for i in np.flatnonzero(ended):
                if first[i] is None:
                    first[i] = {k: final[k][i].item() for k in floats.envs.METRIC_KEYS}
            policy.reset(ended)  # the ended boats start new episodes (SAME_STEP autoreset)
    envs.close()
    return first


def compare(course: str = "single-25", wind: str = "A", seed: int = 0, fou: float = 20.0,
            **env_kwargs) -> list[dict]:
    """T1 and IT2 (FOU ``fou``) through the env and through simulate(): one row each."""
    rows = []
    env = gym.make("floats/Sailing-v0", course=course, wind=wind, **env_kwargs)
    sim_kwargs = {k: env_kwargs[k] for k in ("model", "rate_hz", "time_limit_s", "dt_s")
                  if k in env_kwargs}
    for spec in (ControllerSpec("t1"), ControllerSpec("it2", fou=fou)):
        m = run_episode(env, FuzzyPolicy(spec, rate_hz=env_kwargs.get("rate_hz", 1.0)),
                        options={"wind_seed": seed})
        (ref,) = simulate(spec, [RunSetup(course, wind, seed)], **sim_kwargs)
        rows.append({"controller": spec.label, "env_rmse_deg": m["rmse_deg"],
                     "simulate_rmse_deg": ref.rmse_deg, "identical": m["rmse_deg"] == ref.rmse_deg,
                     "finished": m["finished"], "n_steps": m["n_steps"]})
    env.close()
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--course", default="single-25")
    p.add_argument("--wind", default="A")
    p.add_argument("--seed", type=int, default=0, help="wind seed, as floats sail --seed")
    p.add_argument("--fou", type=float, default=20.0, help="FOU size of the IT2 controller")
    p.add_argument("--vector", type=int, default=0, metavar="N",
                   help="also sail seeds seed..seed+N-1 at once in the vector env")
    args = p.parse_args(argv)
    print(f"{args.course}, wind {args.wind}, wind seed {args.seed}")
    print(f"{'controller':<12} {'env RMSE':>18} {'simulate() RMSE':>18}  identical")
    ok = True
    for r in compare(args.course, args.wind, args.seed, args.fou):
        print(f"{r['controller']:<12} {r['env_rmse_deg']:>18.12f} "
              f"{r['simulate_rmse_deg']:>18.12f}  {r['identical']}")
        ok &= r["identical"]
    if args.vector:
        seeds = list(range(args.seed, args.seed + args.vector))
        for spec in (ControllerSpec("t1"), ControllerSpec("it2", fou=args.fou)):
            got = [m["rmse_deg"] for m in run_vector(spec, args.course, args.wind, seeds)]
            ref = [r.rmse_deg for r in simulate(spec, [RunSetup(args.course, args.wind, s)
                                                       for s in seeds])]
            same = got == ref
            ok &= same
            print(f"vector env, {spec.label}, seeds {seeds[0]}..{seeds[-1]}: mean RMSE "
                  f"{np.mean(got):.6f}, identical to simulate(): {same}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
