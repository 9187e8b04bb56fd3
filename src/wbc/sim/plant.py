"""How the simulated robot differs from the ideal plant: delay, quantisation, sensor errors.

Every result before this module ran on an *ideal* plant: the command of tick k acted in tick k,
the simulated robot was exactly the controller's model, the force sensors were perfect. A
`PlantProfile` states how far the simulation departs from that; `wbc.sim.mujoco_backend.
MujocoRobot` applies it. `PlantProfile.ideal()` is exactly the behaviour before it existed
(bit for bit); `PlantProfile.from_robot` reads the ``plant:`` section of a robot configuration
(HOAP-3's values and the assumptions behind them: ``docs/model.md``).

The fields, each 0 for "none":

- ``command_delay`` [ticks]: a command computed from the sensors of tick k reaches the servos
  at tick k + d (the servos hold the previous command until then).
- ``encoder_resolution`` [rad]: encoder angles are rounded to a multiple of this step (after
  any encoder noise). HOAP-3: 209 pulses per degree, π/180/209 ≈ 8.35e-5 rad, whose RMS
  quantisation error is step/√12 ≈ 2.4e-5 rad.
- ``force_noise_std`` [N]: white Gaussian noise on each force channel.
- ``force_lag`` [s]: time constant τ of a first-order lag of each force channel, discrete per
  control tick: ``y_k = y_{k−1} + a (f_k − y_{k−1})``, ``a = 1 − exp(−dt/τ)`` (`lag_gain`).
- ``force_bias_std`` [N]: each channel reads a constant offset drawn once per run from
  N(0, std²) (the seed's; a calibration's residual).
- ``model_error`` [fraction] e: the *simulated* robot's bodies differ from the model the
  controller uses (`perturb_bodies`): each body's mass is scaled by 1 + u, u ~ U(−e, e), its
  inertia tensor by the same factor, and its CoM moved by e · L · v, where v is uniform in the
  unit ball and L = max(|body CoM offset from its frame|, `MODEL_ERROR_MIN_LENGTH`).

A reading is ``lag(true force) + bias + noise``; the noise is not filtered by the lag (it is
the electronics' noise, after the load cell).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from wbc.exceptions import WbcError
from wbc.kernels import _njit
from wbc.sim.compiled import command_clip
from wbc.validation import real

__all__ = [
    "HOAP3_ENCODER_STEP",
    "MODEL_ERROR_MIN_LENGTH",
    "PLANT_NAMES",
    "PlantError",
    "PlantProfile",
    "delay_command",
    "lag_gain",
    "perturb_bodies",
    "sensor_errors",
]

HOAP3_ENCODER_STEP = math.pi / 180.0 / 209.0
"""HOAP-3's encoder step [rad]: 209 pulses per degree."""

MODEL_ERROR_MIN_LENGTH = 0.01
"""[m] the smallest length a body's CoM displacement is scaled with (`perturb_bodies`), so that
a body whose CoM sits on its joint still gets a CoM error."""

PLANT_NAMES = ("default", "ideal")
"""Plant profile names of a scenario: the robot configuration's ``plant:`` section, or ideal."""

# the seed streams of a run's random plant quantities, apart from the sensor-noise stream
_MODEL_ERROR_STREAM = 1
_BIAS_STREAM = 2

#: field → (maximum, unit); each field must be finite and in [0, maximum]
_LIMITS: dict[str, tuple[float, str]] = {
    "command_delay": (1000.0, "ticks"),
    "encoder_resolution": (0.1, "rad"),
    "force_noise_std": (100.0, "N"),
    "force_lag": (1.0, "s"),
    "force_bias_std": (100.0, "N"),
    "model_error": (0.5, "fraction"),
}


class PlantError(WbcError):
    """A plant profile has a field out of range, or a robot configuration's ``plant:`` is bad."""


@dataclass(frozen=True)
class PlantProfile:
    """How the simulated robot departs from the ideal plant (see the module docstring).

    ``name`` says where it came from (``"ideal"``, ``"default"`` for a robot's own, or
    ``"custom"``); it is not used in the simulation.
    """

    command_delay: int = 0
    encoder_resolution: float = 0.0
    force_noise_std: float = 0.0
    force_lag: float = 0.0
    force_bias_std: float = 0.0
    model_error: float = 0.0
    name: str = "custom"

    def __post_init__(self) -> None:
        for key, (maximum, unit) in _LIMITS.items():
            value = getattr(self, key)
            if key == "command_delay":
                if isinstance(value, bool) or not isinstance(value, int | np.integer) or not (
                    0 <= value <= maximum
                ):
                    raise PlantError(
                        f"plant command_delay must be a whole number of ticks in [0, "
                        f"{int(maximum)}], got {value!r}"
                    )
                object.__setattr__(self, key, int(value))
            else:
                x = real(value, f"plant {key}", PlantError, minimum=0.0, maximum=maximum, unit=unit)
                object.__setattr__(self, key, x)
        if not isinstance(self.name, str):
            raise PlantError(f"plant name must be a string, got {self.name!r}")

    @classmethod
    def ideal(cls) -> PlantProfile:
        """No delay, exact encoders and force sensors, the controller's model: the old plant."""
        return cls(name="ideal")

    @classmethod
    def from_config(cls, section: Any, name: str = "default") -> PlantProfile:
        """A profile from a ``plant:`` mapping (missing fields are 0); None gives the ideal one."""
        if section is None:
            return cls(name=name)
        if not isinstance(section, dict):
            raise PlantError(f"robot configuration: plant must be a mapping of {', '.join(_LIMITS)}, "
                             f"got {section!r:.60}")
        unknown = sorted(set(section) - set(_LIMITS))
        if unknown:
            raise PlantError(f"robot configuration: unknown plant field(s) {', '.join(unknown)}; "
                             f"known: {', '.join(_LIMITS)}")
        return cls(**section, name=name)

    @classmethod
    def from_robot(cls, robot: Any) -> PlantProfile:
        """The robot configuration's ``plant:`` profile (``robot.plant``); ideal without one."""
        return cls.from_config(getattr(robot, "plant", None), name="default")

    @classmethod
    def named(cls, name: str, robot: Any) -> PlantProfile:
        """``"default"`` (the robot's profile) or ``"ideal"``."""
        if name == "default":
            return cls.from_robot(robot)
        if name == "ideal":
            return cls.ideal()
        raise PlantError(f"unknown plant {name!r}; choose one of {', '.join(PLANT_NAMES)}")

    @property
    def is_ideal(self) -> bool:
        """True when every field is 0 (the simulation is exactly the old ideal plant)."""
        return all(getattr(self, key) == 0 for key in _LIMITS)

    def as_dict(self) -> dict[str, Any]:
        """The fields as plain numbers (for ``summary.json``)."""
        return asdict(self)

    def describe(self) -> str:
        """One line: the name and every non-zero field."""
        parts = []
        if self.command_delay:
            parts.append(f"command delay {self.command_delay} ticks")
        if self.encoder_resolution:
            parts.append(f"encoder step {self.encoder_resolution:.3g} rad")
        if self.force_noise_std:
            parts.append(f"force noise {self.force_noise_std:g} N")
        if self.force_lag:
            parts.append(f"force lag {1000 * self.force_lag:g} ms")
        if self.force_bias_std:
            parts.append(f"force bias std {self.force_bias_std:g} N")
        if self.model_error:
            parts.append(f"model error {100 * self.model_error:g} %")
        return f"{self.name} ({', '.join(parts) if parts else 'exact'})"


def lag_gain(tau: float, dt: float) -> float:
    """The per-tick gain ``a = 1 − exp(−dt/τ)`` of a first-order lag of time constant τ [s]
    sampled every dt [s] (exact for a step input); 1 (no lag) for τ = 0."""
    return 1.0 if tau <= 0.0 else -math.expm1(-dt / tau)


def plant_rng(seed: int, stream: int) -> np.random.Generator:
    """The generator of one random plant quantity of a run (independent of the noise stream)."""
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, stream])


def force_bias(std: float, n: int, seed: int) -> np.ndarray:
    """The constant force bias [N] of each of ``n`` channels for a run of ``seed``."""
    if std <= 0.0:
        return np.zeros(n)
    return std * plant_rng(seed, _BIAS_STREAM).standard_normal(n)


def perturb_bodies(spec: Any, error: float, seed: int) -> list[dict[str, Any]]:
    """Apply a model error of fraction ``error`` to the bodies of a MuJoCo ``MjSpec`` in place.

    For each body with mass (the world body excluded), in the spec's body order: mass × (1 + u),
    u ~ U(−e, e); the inertia (``fullinertia``, or the diagonal ``inertia``) × (1 + u); the CoM
    (``ipos``) + e · L · v, v uniform in the unit ball, L = max(|ipos|, `MODEL_ERROR_MIN_LENGTH`).
    Returns what was changed per body (name, mass factor, CoM shift [m]). Reproducible: the
    same ``seed`` gives the same changes.
    """
    out: list[dict[str, Any]] = []
    if error <= 0.0:
        return out
    rng = plant_rng(seed, _MODEL_ERROR_STREAM)
    for body in list(spec.bodies)[1:]:
        if not body.mass > 0.0:
            continue
        u = rng.uniform(-error, error)
        direction = rng.standard_normal(3)
        direction /= np.linalg.norm(direction)
        radius = rng.uniform() ** (1.0 / 3.0)  # uniform in the ball's volume
        ipos = np.array(body.ipos, dtype=float)
        length = max(float(np.linalg.norm(ipos)), MODEL_ERROR_MIN_LENGTH)
        shift = error * length * radius * direction
        factor = 1.0 + u
        body.mass = body.mass * factor
        full = np.array(body.fullinertia, dtype=float)
        if np.all(np.isfinite(full)):
            body.fullinertia = full * factor
        else:
            body.inertia = np.array(body.inertia, dtype=float) * factor
        body.ipos = ipos + shift
        out.append({"body": body.name, "mass_factor": factor, "com_shift_m": shift.tolist()})
    return out


@_njit
def sensor_errors(truth, flat, y, started, a, bias, noise, scale, k, q, step):  # pragma: no cover - compiled
    """In place, compiled: ``noise *= scale``; the forces ``flat = truth`` through the lag
    (state ``y``, gain ``a``; the first call, ``started`` False, settles it), plus ``bias`` and
    ``noise[k:]``; the encoders ``q`` plus ``noise[:k]``, rounded to whole ``step`` (0: none).
    The same operations in the same order as ``MujocoRobot``'s NumPy path, so the same
    readings bit for bit."""
    n_noise = noise.shape[0]
    for i in range(n_noise):
        noise[i] *= scale[i]
    for i in range(flat.shape[0]):
        f = truth[i]
        if a < 1.0:
            if started:
                y[i] += a * (f - y[i])
            else:
                y[i] = f
            f = y[i]
        f += bias[i]
        if k + i < n_noise:
            f += noise[k + i]
        flat[i] = f
    for j in range(q.shape[0]):
        v = q[j]
        if j < k:
            v += noise[j]
        if step > 0.0:
            v = np.rint(v / step) * step
        q[j] = v


@_njit
def delay_command(q, lo, hi, tol, pending, act, clipped, fifo, head, send, ctrl):  # pragma: no cover
    """``MujocoRobot``'s delayed command in one call: `wbc.sim.compiled.command_clip` of ``q`` into
    ``pending``; then, if ``send``, the oldest queued reference ``fifo[head]`` to the servos
    ``ctrl``, and ``pending`` queued in its slot. Returns the clip's count of joints beyond
    the range, or −1 with nothing written or queued (``q`` not finite)."""
    out = command_clip(q, lo, hi, tol, pending, act, clipped)
    if out < 0:
        return out
    if send:
        for i in range(ctrl.shape[0]):
            ctrl[i] = fifo[head, i]
    for i in range(pending.shape[0]):
        fifo[head, i] = pending[i]
    return out
