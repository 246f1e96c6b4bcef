"""Speed of the compiled AR.Drone 2.0 plant against a plain numpy version of the same equations.

Run: ``python benchmarks/bench_plant.py [--quick]``. Both implementations are measured in the same
run on the same core, so the ratios are meaningful even on a noisy machine; the absolute times are
not. Before timing, the benchmark checks that both give the same derivative on the spec's test
vector and on random states (and exits with status 1 if they do not).

The numpy reference is written the way the original model was (arrays over the four rotors,
``np.linalg.norm``, ``np.interp`` for the lift table), one state at a time, as a trainer would
call it.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable

import numba
import numpy as np
from numpy.typing import NDArray

from flexhdp.envs import Quadrotor2DEnv, Quadrotor2DParams
from flexhdp.envs.quadrotor2d_dynamics import CL_TABLE, derivative_kernel, step_kernel

Array = NDArray[np.float64]


# ------------------------------------------------------------------------------------------------
# Reference: spec quadrotor_plant.md §2-6 in plain numpy.
# ------------------------------------------------------------------------------------------------
class NumpyPlant:
    """The plant equations in plain numpy (one state at a time)."""

    def __init__(self, p: Quadrotor2DParams) -> None:
        self.p = p
        self.k_t = p.k_T
        self.w_lo = p.omega_lift_off
        self.kappa = p.kappa
        self.limits = np.array([p.rotor_speed_min, p.rotor_speed_max])
        self.cl_angles = np.radians(np.arange(0.0, 92.0, 2.0))
        # Rotor positions along x_b: front, right, rear, left (spec §2).
        self.arm_x = np.array([1.0, 0.0, -1.0, 0.0]) * p.arm_length

    def rotor_speeds(self, a: Array) -> Array:
        u1 = self.w_lo + self.kappa * a[0]
        u3 = self.kappa * a[1]
        mixed = np.array([u1 + u3, u1, u1 - u3, u1])
        return np.clip(mixed, self.limits[0], self.limits[1])

    def derivative(self, s: Array, a: Array) -> Array:
        p = self.p
        _, _, xdot, zdot, theta, q = s
        c, sn = np.cos(theta), np.sin(theta)
        rot = np.array([[c, -sn], [sn, c]])  # inertial (xdot, zdot) -> body (u, w)
        u, w = rot @ np.array([xdot, zdot])
        omega = self.rotor_speeds(a)
        thrust = self.k_t * omega**2
        # Rotor velocities (u, w - x_i q) from omega x r with r = (x_i, 0, 0).
        v_rotor = np.stack([np.full(4, u), w - self.arm_x * q], axis=1)
        speed = np.linalg.norm(v_rotor, axis=1)
        ratio = 1.15 - 0.15 * np.cos(speed / 20.0 * np.pi) + 0.05 * v_rotor[:, 1]
        t_eff = thrust * ratio
        force = np.array([0.0, -t_eff.sum()])
        moment = p.arm_length * (t_eff[0] - t_eff[2])
        if p.blade_flapping:
            beta = np.deg2rad(p.flapping_angle_gain * v_rotor[:, 0])
            force[0] -= np.sum(t_eff * np.sin(beta))
            moment += np.sum(p.flapping_moment_gain * beta)
        v_body = np.array([u, w])
        v = np.linalg.norm([xdot, zdot])
        if v > 0.0:
            alpha = np.arcsin(np.clip(w / v, -1.0, 1.0)) if v >= 0.01 else 0.0
            drag = (1.25 - 0.75 * np.cos(2 * alpha)) * p.air_density * v**2 * p.body_area
            force -= drag * v_body / v
            if 0.0 < abs(alpha) < np.deg2rad(p.lift_edge_angle):
                lift = 0.1 * np.interp(abs(alpha), self.cl_angles, CL_TABLE)
                lift *= p.air_density * v**2 * p.body_area
                force += np.array(
                    [abs(lift * np.sin(alpha)) * np.sign(u), -np.sign(w) * np.cos(alpha) * lift]
                )
        acc = rot.T @ force / p.mass + np.array([0.0, p.gravity])
        return np.array([xdot, zdot, acc[0], acc[1], q, moment / p.inertia_yy])

    def step(self, s: Array, a: Array) -> Array:
        return s + self.p.dt * self.derivative(s, a)


# ------------------------------------------------------------------------------------------------
# Compiled loop: the dynamics alone, without the Python call.
# ------------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def compiled_rollouts(s0: Array, actions: Array, p: Array, n_episodes: int) -> Array:
    s = s0.copy()
    for _ in range(n_episodes):
        s = s0.copy()
        for t in range(actions.shape[0]):
            s = step_kernel(s, actions[t], p)
    return s


def per_call_us(fn: Callable[[], object], n: int, repeats: int) -> float:
    """Best-of-``repeats`` time per call [us] over ``n`` calls."""
    fn()
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6


def check_agreement(ref: NumpyPlant, params: Quadrotor2DParams, rng: np.random.Generator) -> float:
    p = params.as_array()
    s8 = np.array([0.4, -0.1, 1.1, -1.3, -0.14724409963507371, -0.013])
    a8 = np.array([0.1, -0.05])
    worst = float(np.max(np.abs(ref.derivative(s8, a8) - derivative_kernel(s8, a8, p))))
    # Branches random states rarely reach: at rest, below the 0.01 m/s threshold, edgewise,
    # broadside, saturated rotors.
    special = [
        ([0, -9, 0, 0, 0.2, 0.5], [0.3, 0.1]),
        ([0, -9, 0.004, -0.003, 0.2, 0.5], [0.3, 0.1]),
        ([0, -9, 2.0, 0, 0, 0], [0, 0]),
        ([0, -9, 0, 2.0, 0, 0], [0, 0]),
        ([0, -9, 0, -2.0, 0.05, 0], [1.5, 0.4]),
        ([0, -9, 3.0, 1.0, -0.3, 2.0], [-1.5, -0.4]),
    ]
    for s_list, a_list in special:
        s, a = np.array(s_list, dtype=float), np.array(a_list, dtype=float)
        diff = np.abs(ref.derivative(s, a) - derivative_kernel(s, a, p))
        worst = max(worst, float(np.max(diff)))
    for _ in range(2000):
        s = rng.normal(size=6) * np.array([5, 5, 4, 4, 1.0, 3])
        a = rng.uniform(-1.2, 1.2, size=2)
        f_ref = ref.derivative(s, a)
        f_jit = derivative_kernel(s, a, p)
        worst = max(worst, float(np.max(np.abs(f_ref - f_jit) / (1.0 + np.abs(f_ref)))))
    return worst


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    args = parser.parse_args()
    n, repeats = (2_000, 2) if args.quick else (20_000, 5)

    rng = np.random.default_rng(0)
    rows: list[tuple[str, str, float, float | None]] = []
    for flapping in (True, False):
        params = Quadrotor2DParams(blade_flapping=flapping)
        ref = NumpyPlant(params)
        err = check_agreement(ref, params, rng)
        print(f"agreement (blade_flapping={flapping}): max relative difference {err:.2e}")
        if err > 1e-12:
            print("numpy reference and compiled plant disagree", file=sys.stderr)
            return 1

    params = Quadrotor2DParams()
    ref = NumpyPlant(params)
    p = params.as_array()
    s = np.array([0.3, -9.2, 1.1, -0.7, 0.12, -0.4])
    a = np.array([0.2, -0.05])

    t_ref = per_call_us(lambda: ref.derivative(s, a), n // 4, repeats)
    t_jit = per_call_us(lambda: derivative_kernel(s, a, p), n, repeats)
    rows.append(("derivative (one call from Python)", "us/call", t_jit, t_ref))
    t_ref_step = per_call_us(lambda: ref.step(s, a), n // 4, repeats)
    t_jit_step = per_call_us(lambda: step_kernel(s, a, p), n, repeats)
    rows.append(("Euler step (one call from Python)", "us/call", t_jit_step, t_ref_step))

    actions = rng.uniform(-0.3, 0.3, size=(150, 2))
    n_eps = 20 if args.quick else 200
    compiled_rollouts(s, actions, p, 1)
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        compiled_rollouts(s, actions, p, n_eps)
        best = min(best, (time.perf_counter() - t0) / (n_eps * 150))
    rows.append(("Euler step (inside a compiled loop)", "us/step", best * 1e6, t_ref_step))

    p_rk4 = Quadrotor2DParams(integrator="rk4").as_array()
    t_rk4 = per_call_us(lambda: step_kernel(s, a, p_rk4), n, repeats)
    rows.append(("RK4 step (one call from Python)", "us/call", t_rk4, None))

    env = Quadrotor2DEnv()
    env.reset(seed=0)
    t_tr = per_call_us(lambda: env.transition(s, a), n, repeats)
    rows.append(("Quadrotor2DEnv.transition (validated)", "us/call", t_tr, None))

    def env_step() -> None:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()

    t_env = per_call_us(env_step, n, repeats)
    rows.append(("Quadrotor2DEnv.step (Gymnasium API)", "us/call", t_env, None))

    print()
    print(f"numpy {np.__version__}, numba {numba.__version__}, single thread, best of {repeats}")
    print()
    print("| what | unit | compiled | numpy reference | speed-up | calls/s (compiled) |")
    print("|---|---|---|---|---|---|")
    for name, unit, t_c, t_r in rows:
        ref_txt = f"{t_r:.2f}" if t_r is not None else "-"
        ratio = f"{t_r / t_c:.0f}x" if t_r is not None else "-"
        print(f"| {name} | {unit} | {t_c:.3f} | {ref_txt} | {ratio} | {1e6 / t_c:,.0f} |")
    print()
    target_ratio = t_ref / t_jit
    ok = target_ratio >= 20.0 and t_jit < 2.0
    verdict = "met" if ok else "NOT met"
    print(
        f"target (>= 20x and < 2 us per derivative): {verdict} "
        f"({target_ratio:.0f}x, {t_jit:.2f} us)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
