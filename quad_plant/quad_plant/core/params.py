"""Vehicle parameter sets and effect switches for the quadrotor plant (SI units throughout).

Sources are tagged as in ``MODEL_SPEC.md``: [SRC] public source, [DER] derived, [PROP] proposed.
"""
from dataclasses import dataclass, fields
from functools import lru_cache
import math

__all__ = ['VehicleParams', 'Effects', 'os4_params', 'hummingbird_params']

_CONFIGURATIONS = ('x', '+')


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of the quadrotor, blade-element rotor and DC motor (SI units).

    Frames: body FLU, world ENU (MODEL_SPEC section 1). The defaults are the OS4 set of
    MODEL_SPEC section 5 (use :func:`os4_params`). Every field is validated on construction;
    a bad value raises ``ValueError`` naming the field.
    """

    mass_kg: float = 0.53                  # kg, total mass [SRC OS4 glob.m]
    arm_length_m: float = 0.232            # m, D: CoG to rotor hub [SRC OS4 glob.m]
    inertia_xx_kg_m2: float = 6.228e-3     # kg m^2, body x [SRC OS4 glob.m]
    inertia_yy_kg_m2: float = 6.228e-3     # kg m^2, body y [SRC OS4 glob.m]
    inertia_zz_kg_m2: float = 1.121e-2     # kg m^2, body z [SRC OS4 glob.m]
    n_blades: int = 2                      # -, blades per rotor [SRC OS4 glob.m]
    rotor_radius_m: float = 0.15           # m, R [SRC OS4 glob.m]
    chord_m: float = 0.0394                # m, mean chord c [SRC OS4 glob.m]
    theta0_rad: float = 0.2618             # rad, root pitch (15 deg) [SRC OS4 glob.m]
    theta_tw_rad: float = 0.045            # rad, washout: theta = theta0 - theta_tw r [SRC OS4]
    lift_slope_per_rad: float = 5.7        # 1/rad, blade lift slope a [SRC OS4 glob.m]
    profile_drag_coeff: float = 0.052      # -, blade profile drag C_d [SRC OS4 glob.m]
    air_density_kg_m3: float = 1.293       # kg/m^3, rho [SRC OS4 glob.m]
    body_drag_coeff: float = 1.32          # -, body C_D [SRC OS4 glob.m]
    body_area_m2: float = 0.005            # m^2, body reference area A_c [SRC OS4 glob.m]
    rotor_inertia_kg_m2: float = 6.64e-5   # kg m^2, J_r = prop + reflected motor [SRC OS4, 4.1]
    motor_km_nm_per_a: float = 5.2e-3      # N m/A, torque (= back-EMF V s/rad) constant [SRC OS4]
    motor_resistance_ohm: float = 0.6      # Ohm, armature resistance R_a [SRC OS4]
    gear_ratio: float = 4.0                # -, r_g motor turns per rotor turn [SRC OS4]
    gear_efficiency: float = 0.9           # -, eta in (0, 1] [SRC OS4]
    u_max_v: float = 12.0                  # V, motor supply limit [PROP MODEL_SPEC 4.1]
    rotor_height_m: float = 0.0            # m, h: rotor plane below the CoG [SRC OS4 code, h = 0]
    gravity_m_s2: float = 9.806            # m/s^2, g [SRC MODEL_SPEC 1]
    configuration: str = 'x'               # 'x' (MODEL_SPEC 1, recommended) or '+'

    def __post_init__(self) -> None:
        """Validate on construction (frozen dataclass)."""
        self.validate()

    def validate(self) -> None:
        """Check every field; raise ``ValueError`` naming the first bad field.

        Raises:
            ValueError: a non-finite number, a non-positive quantity that must be positive, an
                efficiency outside (0, 1], a twist that makes the tip pitch negative, a negative
                rotor offset, or a configuration not in {'x', '+'}.
        """
        positive = ('mass_kg', 'arm_length_m', 'inertia_xx_kg_m2', 'inertia_yy_kg_m2',
                    'inertia_zz_kg_m2', 'rotor_radius_m', 'chord_m', 'lift_slope_per_rad',
                    'air_density_kg_m3', 'rotor_inertia_kg_m2', 'motor_km_nm_per_a',
                    'motor_resistance_ohm', 'gear_ratio', 'gear_efficiency', 'u_max_v',
                    'gravity_m_s2')
        non_negative = ('profile_drag_coeff', 'body_drag_coeff', 'body_area_m2',
                        'rotor_height_m', 'theta_tw_rad')
        for f in fields(self):
            if f.name == 'configuration':
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'{f.name}: must be a real number, got {value!r}')
            if not math.isfinite(value):
                raise ValueError(f'{f.name}: must be finite, got {value!r}')
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ValueError(f'{name}: must be > 0, got {getattr(self, name)!r}')
        for name in non_negative:
            if getattr(self, name) < 0.0:
                raise ValueError(f'{name}: must be >= 0, got {getattr(self, name)!r}')
        if not isinstance(self.n_blades, int) or self.n_blades < 1:
            raise ValueError(f'n_blades: must be an integer >= 1, got {self.n_blades!r}')
        if self.gear_efficiency > 1.0:
            raise ValueError(f'gear_efficiency: must be in (0, 1], got {self.gear_efficiency!r}')
        if not 0.0 < self.theta0_rad < 0.6:
            raise ValueError(f'theta0_rad: must be in (0, 0.6) rad, got {self.theta0_rad!r}')
        if self.theta0_rad - self.theta_tw_rad <= 0.0:
            raise ValueError('theta_tw_rad: washout must leave a positive tip pitch '
                             f'(theta0 - theta_tw > 0), got {self.theta_tw_rad!r}')
        if self.rotor_radius_m > self.arm_length_m / math.sqrt(2.0):
            # adjacent hubs are D*sqrt(2) apart in both layouts: the discs must not overlap
            raise ValueError('rotor_radius_m: rotor discs overlap (R > D/sqrt(2)), got '
                             f'{self.rotor_radius_m!r}')
        if self.configuration not in _CONFIGURATIONS:
            raise ValueError(f"configuration: must be 'x' or '+', got {self.configuration!r}")

    # Derived quantities -----------------------------------------------------------------------

    @property
    def solidity(self) -> float:
        """Rotor solidity sigma = N c / (pi R), dimensionless."""
        return self.n_blades * self.chord_m / (math.pi * self.rotor_radius_m)

    @property
    def disk_area_m2(self) -> float:
        """Rotor disk area A = pi R^2, m^2."""
        return math.pi * self.rotor_radius_m ** 2

    @property
    def back_emf_v_s_per_rad(self) -> float:
        """Back-EMF per rotor speed, k_m r_g, V/(rad/s) (equals the torque constant in SI)."""
        return self.motor_km_nm_per_a * self.gear_ratio

    @property
    def weight_n(self) -> float:
        """Vehicle weight m g, N."""
        return self.mass_kg * self.gravity_m_s2


@dataclass(frozen=True)
class Effects:
    """Switches for the optional aerodynamic and rigid-body effects (all on by default).

    Attributes:
        ground_effect: Cheeseman-Bennett thrust gain near the ground (MODEL_SPEC 2.5).
        descent_effects: empirical VRS/WBS induced-velocity correction (MODEL_SPEC 2.3 steps 2-3);
            off means pure Glauert momentum theory.
        body_drag: quadratic body drag (MODEL_SPEC 2.6).
        hub_forces: in-plane rotor H forces (MODEL_SPEC 2.4).
        rolling_moments: rotor rolling moments R_m (MODEL_SPEC 2.4).
        gyroscopic: rotor angular momentum terms, the gyroscopic moment -omega x h_r e_z and the
            rotor-acceleration reaction -J_r sum(s_i dOmega_i/dt) e_z (MODEL_SPEC 3.2).
    """

    ground_effect: bool = True
    descent_effects: bool = True
    body_drag: bool = True
    hub_forces: bool = True
    rolling_moments: bool = True
    gyroscopic: bool = True

    def __post_init__(self) -> None:
        """Refuse non-bool switches (a typo such as 'False' would otherwise be truthy)."""
        for f in fields(self):
            if not isinstance(getattr(self, f.name), bool):
                raise ValueError(f'{f.name}: must be a bool, got {getattr(self, f.name)!r}')

    @classmethod
    def none(cls) -> 'Effects':
        """All optional effects off (ideal BET + Glauert rotor, no drag, no gyroscopic terms)."""
        return cls(False, False, False, False, False, False)


def _preset(name: str, configuration: str) -> VehicleParams:
    """A vehicle file by name (ros2_ws/config/vehicles/<name>.yaml), in a configuration."""
    from dataclasses import replace  # noqa: PLC0415
    p = _loaded(name)
    return p if p.configuration == configuration else replace(p, configuration=configuration)


@lru_cache(maxsize=None)
def _loaded(name: str) -> VehicleParams:
    from .vehicle_file import load_vehicle  # noqa: PLC0415
    return load_vehicle(name).params


def os4_params(configuration: str = 'x') -> VehicleParams:
    """The recommended OS4 (EPFL, Bouabdallah) set of MODEL_SPEC section 5, read from its
    vehicle file ``ros2_ws/config/vehicles/os4.yaml`` (the one source of its values and their
    source tags).

    Args:
        configuration: 'x' (default, MODEL_SPEC section 1) or '+'.

    Returns:
        VehicleParams with m 0.53 kg, D 0.232 m, hover at u_H = 5.209 V (MODEL_SPEC 4.2).
    """
    return _preset('os4', configuration)


def hummingbird_params(configuration: str = 'x') -> VehicleParams:
    """The AscTec Hummingbird alternative set (MODEL_SPEC section 5, RotorPy values), read from
    ``ros2_ws/config/vehicles/hummingbird.yaml``.

    [SRC RotorPy hummingbird_params.py]: m 0.5 kg, I (3.65, 3.68, 7.03)e-3 kg m^2, D 0.17 m,
    R 0.10 m, k_T 5.57e-6 N/(rad/s)^2 (hover Omega_H = sqrt(m g / (4 k_T)) = 469.1 rad/s),
    tau_m 5 ms, Omega_max 1500 rad/s.

    [PROP] blade-element inputs (the source gives thrust/drag constants only), MODEL_SPEC 5:
      - sigma = 0.1 with N = 2 -> chord c = sigma pi R / N = 0.01571 m; a = 5.7; C_d = 0.05;
        theta_tw = 0.045 rad (same washout as OS4).
      - theta0 = 0.30229 rad (17.3 deg) back-solved so that the BET+Glauert hover thrust at
        Omega_H equals k_T Omega_H^2 (checked in the tests). The resulting drag constant is
        Q/Omega^2 = 7.2e-8 N m s^2, about half RotorPy's k_Q = 1.36e-7 (C_d 0.05 is kept as the
        spec asks rather than fitting k_Q with C_d ~ 0.18).

    [PROP] motor (direct drive brushless, 3S supply): r_g = 1, eta = 1, k_m = 1.2e-2 N m/A
    (Kv ~ 800 rpm/V), R_a = 0.3 Ohm, J_r = 3.0e-6 kg m^2, U_max = 12 V. This gives a hover
    voltage of about 6.0 V (half of U_max, thrust-to-weight ~3.4 at 12 V) and a linearised motor
    time constant of about 5.6 ms, close to RotorPy's 5 ms.
    """
    return _preset('hummingbird', configuration)
