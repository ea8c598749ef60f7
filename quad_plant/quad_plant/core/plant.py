"""Nonlinear quadrotor plant: ``Plant`` (step / outputs), ``simulate`` and ``SimLog``.

MODEL_SPEC sections 1-4: blade-element + momentum rotors with VRS/WBS inflow, ground effect,
body drag, Newton-Euler rigid body with quaternion attitude and rotor gyroscopic terms, DC motors
with per-rotor energy bookkeeping, rotor imbalance k_i, ground contact. Fixed-step RK4.

Two backends compute the same equations: ``'numba'`` (default; compiled kernel in ``kernel.py``,
~2-3 us per step) and ``'numpy'`` (readable reference in ``dynamics_numpy.py``, ~1 ms per step).
"""
from dataclasses import dataclass
import math
from typing import Callable

import numpy as np

from . import dynamics_numpy
from . import layout as L
from .params import Effects, VehicleParams
from .state import N_STATE, euler_zyx, quat_from_euler, rotation_matrix
from .trim import hover_trim

__all__ = ['Plant', 'PlantOutputs', 'SimLog', 'simulate', 'BACKENDS']

BACKENDS = ('numba', 'numpy')
_OUTPUT_ITER = 200      # inflow iterations for outputs() (converged, not the per-step budget)
_OUTPUT_TOL = 1e-12


@dataclass(frozen=True)
class PlantOutputs:
    """Instantaneous outputs at a state and voltage (rotors 1..4, body FLU, world ENU, SI).

    Attributes:
        thrust_n: (4,) k_i k_GE T_i along +z_B, N.
        current_a: (4,) motor currents, A (negative = regenerating).
        power_w: (4,) electrical power max(u i, 0), W (the ENERGY integrand).
        voltages_v: (4,) applied (clamped) voltages, V.
        drag_torque_nm: (4,) rotor aerodynamic torque Q_i, N m.
        hub_force_n: (4,) H_i, N.
        rolling_moment_nm: (4,) R_m,i, N m.
        v_ind_m_s: (4,) induced velocity (converged), m/s.
        ground_effect_factor: (4,) k_GE.
        rotor_accel_rad_s2: (4,) dOmega_i/dt, rad/s^2.
        force_b_n: (3,) aerodynamic force (rotors + body drag), body, N.
        torque_b_nm: (3,) total torque on the body (incl. gyroscopic terms), body, N m.
        specific_force_b_m_s2: (3,) what an ideal accelerometer at the CoG measures, body,
            m/s^2: (aerodynamic + ground reaction force) / m. +g up when resting or hovering.
        acceleration_w_m_s2: (3,) CoG acceleration, world, m/s^2.
        angular_accel_b_rad_s2: (3,) d omega_b / dt, body, rad/s^2.
        ground_reaction_n: ground normal force (world z, N), 0 in flight.
        euler_rad: (3,) roll, pitch, yaw (ZYX), rad.
        axial_velocity_m_s: (4,) V_c per rotor, m/s. inplane_speed_m_s: (4,) V_h per rotor, m/s.
    """

    thrust_n: np.ndarray
    current_a: np.ndarray
    power_w: np.ndarray
    voltages_v: np.ndarray
    drag_torque_nm: np.ndarray
    hub_force_n: np.ndarray
    rolling_moment_nm: np.ndarray
    v_ind_m_s: np.ndarray
    ground_effect_factor: np.ndarray
    rotor_accel_rad_s2: np.ndarray
    force_b_n: np.ndarray
    torque_b_nm: np.ndarray
    specific_force_b_m_s2: np.ndarray
    acceleration_w_m_s2: np.ndarray
    angular_accel_b_rad_s2: np.ndarray
    ground_reaction_n: float
    euler_rad: np.ndarray
    axial_velocity_m_s: np.ndarray
    inplane_speed_m_s: np.ndarray


@dataclass
class SimLog:
    """Result of :func:`simulate`; rows are aligned with ``t_s``.

    Attributes:
        t_s: (N+1,) time, s.
        state: (N+1, 25) states (layout in state.py).
        voltages_v: (N+1, 4) applied voltages (clamped) over [t_k, t_k+1); the last row repeats
            the last command.
        status: 'ok', or 'non_finite' if the run stopped on a NaN/Inf state (arrays truncated).
    """

    t_s: np.ndarray
    state: np.ndarray
    voltages_v: np.ndarray
    status: str = 'ok'

    @property
    def voltages(self) -> np.ndarray:
        """Alias of ``voltages_v``."""
        return self.voltages_v


_KERNEL_READY = False


def _kernel():
    """The compiled kernel, imported lazily (numba compile or cache load only when used).

    The first use in a process compiles (or loads from numba's on-disk cache) every entry point
    with one warm-up call, under a file lock next to numba's cache: processes that start at
    once (the graph's nodes configuring in parallel) compile once, the others wait and load.
    """
    global _KERNEL_READY
    from . import kernel
    if not _KERNEL_READY:
        import os  # noqa: PLC0415
        import tempfile  # noqa: PLC0415
        from pathlib import Path  # noqa: PLC0415
        from .file_lock import file_lock  # noqa: PLC0415
        lock = Path(os.environ.get('NUMBA_CACHE_DIR') or tempfile.gettempdir()) / \
            'quad_plant_kernel.lock'
        with file_lock(lock):
            warm_up(kernel)
        _KERNEL_READY = True
    return kernel


def warm_up(kernel) -> None:
    """Call every compiled entry point once (compiles it or loads it from numba's cache)."""
    from .params import os4_params  # noqa: PLC0415
    params = os4_params()
    pf = L.pack_parameters(params, Effects(), np.ones(4), np.zeros(3), 1)
    x = np.zeros(N_STATE)
    x[6] = 1.0
    x[2] = 1.0
    u = np.full(4, 5.0)
    kernel.rk4_step(x, u, 1e-3, pf)
    kernel.rk4_steps_hold(x, u, 1e-3, pf, 2)
    kernel.evaluate(x, u, pf, _OUTPUT_ITER, _OUTPUT_TOL)


class Plant:
    """Quadrotor plant with a fixed-step RK4 integrator.

    Args:
        params: vehicle parameters.
        effects: effect switches (all on by default).
        rotor_scale: (4,) thrust scale k_i of MODEL_SPEC 4.3 (rotor imbalance), > 0.
        backend: 'numba' (compiled, default) or 'numpy' (reference).
        wind_w_m_s: (3,) initial wind, world ENU, m/s (``set_wind`` changes it between steps;
            ``wind.WindModel`` makes steady wind, gusts and Dryden turbulence).
        n_inflow_iter: damped inflow fixed-point iterations per RK4 stage, chained through the
            stages and warm-started from V_IND (so 4 n per step; MODEL_SPEC 2.3 found 4 per
            step enough at 2 ms; 1 per stage keeps the step under 5 us).
    """

    def __init__(self, params: VehicleParams, effects: Effects = Effects(),
                 rotor_scale=(1.0, 1.0, 1.0, 1.0), backend: str = 'numba',
                 wind_w_m_s=(0.0, 0.0, 0.0), n_inflow_iter: int = 1) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"backend: must be one of {BACKENDS}, got {backend!r}")
        if not isinstance(params, VehicleParams):
            raise TypeError('params: need a VehicleParams')
        self._params = params
        self._effects = effects
        self._backend = backend
        self._n_iter = int(n_inflow_iter)
        self._rotor_scale = np.array(rotor_scale, dtype=float)
        self._wind = np.array(wind_w_m_s, dtype=float)
        self._pf = L.pack_parameters(params, effects, self._rotor_scale, self._wind, self._n_iter)
        self._trim = None
        if backend == 'numba':
            k = _kernel()
            self._step_fn = k.rk4_step
            self._hold_fn = k.rk4_steps_hold
        else:
            self._step_fn = dynamics_numpy.rk4_step
            self._hold_fn = None

    # configuration ---------------------------------------------------------------------------

    @property
    def params(self) -> VehicleParams:
        """Vehicle parameters."""
        return self._params

    @property
    def effects(self) -> Effects:
        """Effect switches."""
        return self._effects

    @property
    def backend(self) -> str:
        """'numba' or 'numpy'."""
        return self._backend

    @property
    def rotor_scale(self) -> np.ndarray:
        """(4,) thrust scale k_i (copy)."""
        return self._rotor_scale.copy()

    @property
    def wind_w_m_s(self) -> np.ndarray:
        """(3,) current wind, world ENU, m/s (copy)."""
        return self._wind.copy()

    @property
    def packed_parameters(self) -> np.ndarray:
        """(N_PF,) flat parameter vector handed to the step functions (copy)."""
        return self._pf.copy()

    def set_rotor_scale(self, rotor_scale) -> None:
        """Change the per-rotor thrust scale k_i (4,) between steps (e.g. an imbalance pulse)."""
        k = np.array(rotor_scale, dtype=float)
        self._pf = L.pack_parameters(self._params, self._effects, k, self._wind, self._n_iter)
        self._rotor_scale = k

    def set_wind(self, wind_w_m_s) -> None:
        """Change the wind (3,), world ENU, m/s, held from the next step on.

        Writes the three values into the packed parameter vector in place (no repacking, about
        1 us), so a time-varying wind (``wind.WindModel`` sampled outside the RK4 step) can be
        set before every step: the step stays a pure function of (state, voltages, packed
        parameters with the wind).

        Raises:
            ValueError: not 3 finite values.
        """
        w = np.array(wind_w_m_s, dtype=float).reshape(-1)
        if w.shape != (3,):
            raise ValueError(f'wind_w_m_s: need 3 finite values, got {wind_w_m_s!r}')
        wx, wy, wz = w.tolist()
        if not (math.isfinite(wx) and math.isfinite(wy) and math.isfinite(wz)):
            raise ValueError(f'wind_w_m_s: need 3 finite values, got {wind_w_m_s!r}')
        pf = self._pf
        pf[L.WIND] = wx
        pf[L.WIND + 1] = wy
        pf[L.WIND + 2] = wz
        self._wind = w

    @property
    def trim(self):
        """HoverTrim of the parameters (cached)."""
        if self._trim is None:
            self._trim = hover_trim(self._params)
        return self._trim

    # state -----------------------------------------------------------------------------------

    def initial_state(self, position_m=(0.0, 0.0, 0.0), yaw_rad: float = 0.0,
                      rotors_at_hover: bool = False, velocity_m_s=(0.0, 0.0, 0.0),
                      roll_rad: float = 0.0, pitch_rad: float = 0.0,
                      omega_b_rad_s=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Build a state vector (25,).

        Args:
            position_m: (3,) world ENU, m. yaw_rad, roll_rad, pitch_rad: ZYX attitude, rad.
            rotors_at_hover: rotors at Omega_H with the hover inflow (else stopped).
            velocity_m_s: (3,) world ENU, m/s. omega_b_rad_s: (3,) body rates, rad/s.

        Returns:
            (25,) state with zero energy.
        """
        x = np.zeros(N_STATE)
        x[0:3] = position_m
        x[3:6] = velocity_m_s
        x[6:10] = quat_from_euler(roll_rad, pitch_rad, yaw_rad)
        x[10:13] = omega_b_rad_s
        if rotors_at_hover:
            x[13:17] = self.trim.omega_rad_s
            x[21:25] = self.trim.v_ind_m_s
        return x

    # dynamics --------------------------------------------------------------------------------

    def step(self, state: np.ndarray, voltages_v, dt_s: float) -> np.ndarray:
        """One RK4 step.

        Args:
            state: (25,) state.
            voltages_v: (4,) motor voltages, V, clamped to [0, U_max] (NaN -> 0 V).
            dt_s: step, s (1e-3 nominal; RK4 is accurate to well beyond 2e-3).

        Returns:
            (25,) new state (quaternion renormalised, ground contact applied, V_IND updated).
        """
        if type(voltages_v) is not np.ndarray or voltages_v.dtype != np.float64:
            voltages_v = np.asarray(voltages_v, dtype=np.float64)
        if type(state) is not np.ndarray or state.dtype != np.float64:
            state = np.asarray(state, dtype=np.float64)
        return self._step_fn(state, voltages_v, dt_s, self._pf)

    def step_n(self, state: np.ndarray, voltages_v, dt_s: float, n_steps: int) -> np.ndarray:
        """n_steps RK4 steps with the voltages held (e.g. 2 plant steps per 500 Hz command).

        Returns:
            (25,) state after n_steps * dt_s.
        """
        u = np.asarray(voltages_v, dtype=np.float64)
        x = np.asarray(state, dtype=np.float64)
        if self._hold_fn is not None:
            return self._hold_fn(x, u, float(dt_s), self._pf, int(n_steps))
        for _ in range(int(n_steps)):
            x = self._step_fn(x, u, dt_s, self._pf)
        return x

    def _evaluate(self, state, voltages_v):
        x = np.asarray(state, dtype=np.float64)
        u = np.asarray(voltages_v, dtype=np.float64).reshape(4)
        if self._backend == 'numba':
            return _kernel().evaluate(x, u, self._pf, _OUTPUT_ITER, _OUTPUT_TOL), x, u
        uc = dynamics_numpy.clamp_voltages(u, self._params.u_max_v)
        return dynamics_numpy.derivative(x, uc, self._pf, x[21:25], _OUTPUT_ITER,
                                         _OUTPUT_TOL), x, u

    def derivative(self, state: np.ndarray, voltages_v) -> np.ndarray:
        """State derivative (25,) with the converged inflow (V_IND entries are 0)."""
        res, _, _ = self._evaluate(state, voltages_v)
        dx = res[0]
        return dx

    def outputs(self, state: np.ndarray, voltages_v) -> PlantOutputs:
        """Outputs at a state for the given voltages (inflow iterated to convergence).

        Args:
            state: (25,) state. voltages_v: (4,) voltages, V (clamped as in step()).

        Returns:
            PlantOutputs.
        """
        res, x, u = self._evaluate(state, voltages_v)
        dx, aux = res[0], res[2]
        a = aux
        uc = dynamics_numpy.clamp_voltages(u, self._params.u_max_v)
        return PlantOutputs(
            thrust_n=a[L.AUX_THRUST:L.AUX_THRUST + 4].copy(),
            current_a=a[L.AUX_CURRENT:L.AUX_CURRENT + 4].copy(),
            power_w=a[L.AUX_POWER:L.AUX_POWER + 4].copy(),
            voltages_v=uc,
            drag_torque_nm=a[L.AUX_DRAG_TORQUE:L.AUX_DRAG_TORQUE + 4].copy(),
            hub_force_n=a[L.AUX_HUB:L.AUX_HUB + 4].copy(),
            rolling_moment_nm=a[L.AUX_ROLLING:L.AUX_ROLLING + 4].copy(),
            v_ind_m_s=a[L.AUX_VIND:L.AUX_VIND + 4].copy(),
            ground_effect_factor=a[L.AUX_KGE:L.AUX_KGE + 4].copy(),
            rotor_accel_rad_s2=a[L.AUX_OMEGA_DOT:L.AUX_OMEGA_DOT + 4].copy(),
            force_b_n=a[L.AUX_FORCE_B:L.AUX_FORCE_B + 3].copy(),
            torque_b_nm=a[L.AUX_TORQUE_B:L.AUX_TORQUE_B + 3].copy(),
            specific_force_b_m_s2=a[L.AUX_SPEC_FORCE_B:L.AUX_SPEC_FORCE_B + 3].copy(),
            acceleration_w_m_s2=dx[3:6].copy(),
            angular_accel_b_rad_s2=dx[10:13].copy(),
            ground_reaction_n=float(a[L.AUX_CONTACT_N]),
            euler_rad=np.array(euler_zyx(x[6:10])),
            axial_velocity_m_s=a[L.AUX_VC:L.AUX_VC + 4].copy(),
            inplane_speed_m_s=a[L.AUX_VH:L.AUX_VH + 4].copy(),
        )

    def rotation_matrix(self, state: np.ndarray) -> np.ndarray:
        """(3, 3) body -> world rotation of a state."""
        return rotation_matrix(np.asarray(state)[6:10])


def simulate(plant: Plant, state0: np.ndarray,
             controller: Callable[[float, np.ndarray], np.ndarray],
             t_end_s: float, dt_s: float = 1e-3) -> SimLog:
    """Closed-loop fixed-step simulation without DDS.

    Args:
        plant: the plant.
        state0: (25,) initial state.
        controller: ``controller(t_s, state) -> voltages_v (4,)``, called before every step
            (slower controllers keep their own schedule and return their held command).
        t_end_s: end time, s. dt_s: plant step, s.

    Returns:
        SimLog with N = round(t_end_s / dt_s) steps.
    """
    n = int(round(t_end_s / dt_s))
    t = np.arange(n + 1) * dt_s
    xs = np.empty((n + 1, N_STATE))
    us = np.empty((n + 1, 4))
    x = np.array(state0, dtype=np.float64)
    xs[0] = x
    u_max = plant.params.u_max_v
    step = plant.step
    for k in range(n):
        u = dynamics_numpy.clamp_voltages(controller(t[k], x), u_max)
        us[k] = u
        x = step(x, u, dt_s)
        xs[k + 1] = x
        if not np.isfinite(x).all():
            us[k + 1] = u
            return SimLog(t[:k + 2], xs[:k + 2], us[:k + 2], 'non_finite')
    us[n] = us[n - 1] if n > 0 else 0.0
    return SimLog(t, xs, us)
