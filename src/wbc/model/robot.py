"""A humanoid robot as the controller sees it: a Pinocchio model plus a small configuration.

The kinematic model comes from one file (MJCF or URDF); the configuration names the soles,
the foot force sensors, the IMU and the joints to control. The floating base is a Pinocchio
free-flyer joint; the controller only uses quantities relative to a foot, so the base pose
never matters (see ``docs/conventions.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from wbc.exceptions import FrameNotFound, InvalidConfiguration, JointNotFound, ModelError, WbcError

ASSETS = Path(__file__).parent / "assets"
SIDES = ("left", "right")
#: libyaml's safe loader when PyYAML has it (the same objects as ``yaml.safe_load``, 20x faster)
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@dataclass(frozen=True)
class Foot:
    """One foot: its sole frame and its force sensors.

    ``sensor_xy`` are the sensor positions in the sole frame, relative to the sole centre [m],
    shape (k, 2); ``sensor_frames`` their frame names when the model has them.
    """

    side: str
    sole_frame: str
    sensor_xy: np.ndarray
    sensor_frames: tuple[str, ...] = ()


@dataclass(frozen=True)
class RobotModel:
    """A loaded robot: its Pinocchio model (free-flyer base) and controller configuration.

    Joint vectors ``q`` handed to wbc hold the controlled joints only, in ``joint_names`` order
    (the order of the model file), in radians. ``plant`` is the configuration's ``plant:``
    section as written (None without one): how the simulated robot departs from the ideal
    plant, read by ``wbc.sim.plant.PlantProfile.from_robot`` (the controller never uses it).
    """

    name: str
    model: pin.Model
    model_path: Path
    joint_names: tuple[str, ...]
    feet: dict[str, Foot]
    sole_size: tuple[float, float]
    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray
    effort_limit: np.ndarray
    postures: dict[str, np.ndarray]
    default_posture: str
    imu_frame: str | None = None
    torso_frame: str | None = None
    joint_limit_task_joints: tuple[str, ...] = ()
    servo_stiffness: np.ndarray | None = None
    plant: dict[str, Any] | None = None
    config: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        """Number of controlled joints."""
        return len(self.joint_names)

    @property
    def total_mass(self) -> float:
        """Total mass [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    @property
    def frame_names(self) -> list[str]:
        """Every frame of the model, in model order."""
        return [frame.name for frame in self.model.frames]

    def frame_id(self, name: str) -> int:
        """Index of a frame; raises FrameNotFound listing the valid names."""
        if not isinstance(name, str) or not self.model.existFrame(name):
            raise FrameNotFound(str(name), self.frame_names)
        return self.model.getFrameId(name)

    def joint_index(self, name: str) -> int:
        """Index of a controlled joint in ``q``; raises JointNotFound listing the valid names."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise JointNotFound(str(name), list(self.joint_names)) from None

    def posture(self, name: str | None = None) -> np.ndarray:
        """A named posture (a copy), the default one if no name is given."""
        key = self.default_posture if name is None else name
        if key not in self.postures:
            raise ModelError(f"unknown posture {key!r}; known postures: {', '.join(self.postures)}")
        return self.postures[key].copy()

    def check_q(self, q: Any, what: str = "q") -> np.ndarray:
        """``q`` as a float array of shape (n,), or InvalidConfiguration saying what is wrong."""
        try:
            arr = np.asarray(q, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidConfiguration(f"{what} must be an array of {self.n} floats: {exc}") from None
        if arr.shape != (self.n,):
            raise InvalidConfiguration(
                f"{what} must have shape ({self.n},) for {self.name}, got {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            bad = [self.joint_names[i] for i in np.flatnonzero(~np.isfinite(arr))]
            raise InvalidConfiguration(f"{what} holds NaN or inf at joints {', '.join(bad)}")
        return arr

    def full_configuration(self, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Pinocchio configuration: identity base pose followed by the joints ``q``."""
        if out is None:
            out = pin.neutral(self.model)
        out[7:] = q
        return out

    def q_from_dict(self, values: dict[str, float], base: np.ndarray | None = None) -> np.ndarray:
        """A joint vector from ``{joint name: angle}``, other joints from ``base`` (default pose)."""
        q = self.posture() if base is None else self.check_q(base, "base").copy()
        for name, value in values.items():
            q[self.joint_index(name)] = float(value)
        return q


def load_robot(name_or_config: str | Path = "hoap3") -> RobotModel:
    """Load a robot by built-in name (``"hoap3"``) or from a robot configuration YAML file."""
    path = Path(name_or_config)
    if path.suffix not in (".yaml", ".yml"):
        path = ASSETS / str(name_or_config) / f"{name_or_config}.yaml"
        if not path.is_file():
            known = sorted(p.name for p in ASSETS.iterdir() if p.is_dir())
            raise ModelError(f"unknown robot {name_or_config!r}; built-in robots: {', '.join(known)}")
    if not path.is_file():
        raise ModelError(f"robot configuration file not found: {path}")
    try:
        config = yaml.load(path.read_text(), Loader=_YAML_LOADER)
    except yaml.YAMLError as exc:
        raise ModelError(f"robot configuration {path} is not valid YAML: {exc}") from None
    if not isinstance(config, dict):
        raise ModelError(f"robot configuration {path} must be a mapping, got {type(config).__name__}")
    return robot_from_config(config, base_dir=path.parent)


def _require(config: dict, key: str, where: str) -> Any:
    if key not in config:
        raise ModelError(f"robot configuration: missing field {key!r} in {where}")
    return config[key]


def _load_pinocchio(model_path: Path) -> pin.Model:
    if not model_path.is_file():
        raise ModelError(f"model file not found: {model_path}")
    suffix = model_path.suffix.lower()
    try:
        if suffix == ".urdf":
            return pin.buildModelFromUrdf(str(model_path), pin.JointModelFreeFlyer())
        if suffix in (".xml", ".mjcf"):
            model = pin.buildModelFromMJCF(str(model_path))
            if model.joints[1].shortname() != "JointModelFreeFlyer":
                # Pinocchio >= 4 moved the root-joint overload to its own function.
                build = getattr(pin, "buildModelFromMJCFAndRootJoint", pin.buildModelFromMJCF)
                model = build(str(model_path), pin.JointModelFreeFlyer())
            return model
    except (RuntimeError, ValueError, IndexError) as exc:
        raise ModelError(f"cannot load model file {model_path}: {exc}") from None
    raise ModelError(f"model file {model_path} must be .urdf or .xml (MJCF), got {suffix!r}")


_NUMBER = (int, float)
#: the kind of value of each top-level configuration field: (accepted types, description)
_FIELD_KINDS: dict[str, tuple[tuple[type, ...], str]] = {
    "name": ((str,), "a name"),
    "model": ((str, Path), "the path of a URDF or MJCF file"),
    "feet": ((dict,), "a mapping with 'left' and 'right'"),
    "sole_size": ((list, tuple), "[length, width] in m"),
    "imu": ((str, type(None)), "a frame name"),
    "torso": ((str, type(None)), "a frame name"),
    "velocity_limit": ((*_NUMBER, dict, type(None)), "a speed [rad/s] or {default: v, joint: v}"),
    "servo_stiffness": ((*_NUMBER, dict, type(None)), "a stiffness or {default: k, joint: k}"),
    "joint_limit_task_joints": ((list, tuple, type(None)), "a list of joint names"),
    "controlled_joints": ((list, tuple, type(None)), "a list of joint names"),
    "postures": ((dict, type(None)), "a mapping of posture name to {joint: angle}"),
    "default_posture": ((str,), "a posture name"),
    "locked_posture": ((str,), "a posture name"),
    "plant": ((dict, type(None)), "a mapping of plant-profile fields (see wbc.sim.plant)"),
}


def _check_kinds(config: dict[str, Any]) -> None:
    for key, (kinds, what) in _FIELD_KINDS.items():
        if key in config:
            value = config[key]
            if isinstance(value, bool) or not isinstance(value, kinds):
                raise ModelError(
                    f"robot configuration: field {key!r} must be {what}, got {value!r:.60}"
                )
    feet = config.get("feet")
    if isinstance(feet, dict):
        for side in SIDES:
            if side in feet and not isinstance(feet[side], dict):
                raise ModelError(
                    f"robot configuration: feet.{side} must be a mapping with 'sole' and "
                    f"'sensors', got {feet[side]!r:.60}"
                )


def robot_from_config(config: dict[str, Any], base_dir: Path = Path()) -> RobotModel:
    """Build a RobotModel from a configuration mapping (see ``assets/hoap3/hoap3.yaml``).

    Required: ``name``, ``model`` (path to URDF/MJCF), ``feet.{left,right}.sole`` and
    ``feet.{left,right}.sensors`` (sensor frame names, or [x, y] positions in the sole frame).
    Optional: ``controlled_joints`` (others are locked at ``locked_posture``), ``sole_size``,
    ``imu``, ``torso``, ``velocity_limit`` (scalar or per joint), ``postures``,
    ``default_posture``, ``joint_limit_task_joints``, ``plant`` (the simulated plant's profile,
    kept as a mapping; no section: the ideal plant). Any missing or malformed field raises
    ModelError (or JointNotFound / FrameNotFound for an unknown name).
    """
    if not isinstance(config, dict):
        raise ModelError(f"robot configuration must be a mapping, got {type(config).__name__}")
    _check_kinds(config)
    try:
        return _robot_from_config(config, base_dir)
    except WbcError:
        raise
    except Exception as exc:  # a nested value of the wrong kind (TypeError, ValueError, Boost...)
        detail = " ".join(str(exc).split())[:200]
        raise ModelError(
            f"robot configuration: a field has a value of the wrong kind ({type(exc).__name__}: "
            f"{detail})"
        ) from None


def _robot_from_config(config: dict[str, Any], base_dir: Path) -> RobotModel:
    name = str(_require(config, "name", "the top level"))
    model_path = (base_dir / str(_require(config, "model", "the top level"))).resolve()
    full = _load_pinocchio(model_path)
    if full.nq < 8 or full.joints[1].shortname() != "JointModelFreeFlyer":
        raise ModelError(
            f"model {model_path} needs a free-flyer base followed by at least one joint "
            "(in an MJCF, a root body that is not jointed to the world, or a <freejoint/>)"
        )
    for jid in range(2, full.njoints):
        if full.joints[jid].nq != 1:
            raise ModelError(
                f"joint {full.names[jid]!r} of {model_path} has {full.joints[jid].nq} coordinates; "
                "wbc handles one-coordinate (revolute or prismatic) joints"
            )
    model_joints = [full.names[j] for j in range(2, full.njoints)]

    postures_full: dict[str, np.ndarray] = {}
    for entry in full.referenceConfigurations:
        postures_full[entry.key()] = np.array(entry.data()[7:], dtype=float)
    for key, values in (config.get("postures") or {}).items():
        q = np.zeros(len(model_joints))
        if not isinstance(values, dict):
            raise ModelError(f"robot configuration: posture {key!r} must map joint names to angles")
        for jname, value in values.items():
            if jname not in model_joints:
                raise JointNotFound(jname, model_joints)
            q[model_joints.index(jname)] = float(value)
        postures_full[key] = q
    if not postures_full:
        postures_full["zero"] = np.zeros(len(model_joints))
    default_posture = str(config.get("default_posture", next(iter(postures_full))))
    if default_posture not in postures_full:
        raise ModelError(
            f"robot configuration: default_posture {default_posture!r} is not a posture; "
            f"known: {', '.join(postures_full)}"
        )

    controlled = config.get("controlled_joints")
    if controlled is None:
        model = full
        joint_names = tuple(model_joints)
        postures = postures_full
    else:
        for jname in controlled:
            if jname not in model_joints:
                raise JointNotFound(jname, model_joints)
        locked_key = str(config.get("locked_posture", default_posture))
        if locked_key not in postures_full:
            raise ModelError(f"robot configuration: locked_posture {locked_key!r} is not a posture")
        q_lock = pin.neutral(full)
        q_lock[7:] = postures_full[locked_key]
        lock_ids = [full.getJointId(j) for j in model_joints if j not in controlled]
        model = pin.buildReducedModel(full, lock_ids, q_lock)
        joint_names = tuple(model.names[j] for j in range(2, model.njoints))
        keep = [model_joints.index(j) for j in joint_names]
        postures = {k: v[keep].copy() for k, v in postures_full.items()}

    def frame(key: str, where: str) -> str:
        if not model.existFrame(key):
            raise FrameNotFound(key, [f.name for f in model.frames])
        return key

    feet_cfg = _require(config, "feet", "the top level")
    feet: dict[str, Foot] = {}
    data = model.createData()
    q0 = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q0)
    for side in SIDES:
        foot_cfg = _require(feet_cfg, side, "feet")
        sole = frame(str(_require(foot_cfg, "sole", f"feet.{side}")), f"feet.{side}.sole")
        sensors = _require(foot_cfg, "sensors", f"feet.{side}")
        if not isinstance(sensors, list) or len(sensors) < 3:
            raise ModelError(f"robot configuration: feet.{side}.sensors must list at least 3 sensors")
        sole_pose = data.oMf[model.getFrameId(sole)]
        xy = []
        names: list[str] = []
        for s in sensors:
            if isinstance(s, str):
                p = sole_pose.actInv(data.oMf[model.getFrameId(frame(s, f"feet.{side}.sensors"))])
                if abs(p.translation[2]) > 1e-6:
                    raise ModelError(f"force sensor frame {s!r} is not in the plane of sole {sole!r}")
                xy.append(p.translation[:2].copy())
                names.append(s)
            else:
                pos = np.asarray(s, dtype=float)
                if pos.shape != (2,):
                    raise ModelError(f"feet.{side}.sensors: expected a frame name or [x, y], got {s!r}")
                xy.append(pos)
        feet[side] = Foot(side, sole, np.array(xy), tuple(names))

    n = len(joint_names)
    servo_cfg = config.get("servo_stiffness")
    servo = None if servo_cfg is None else _per_joint(servo_cfg, joint_names, "servo_stiffness")
    vlim_cfg = config.get("velocity_limit")
    if vlim_cfg is None:
        vlim = np.array(model.velocityLimit[6:], dtype=float)
    elif isinstance(vlim_cfg, dict):
        vlim = np.array([float(vlim_cfg.get(j, vlim_cfg.get("default", np.inf))) for j in joint_names])
    else:
        vlim = np.full(n, float(vlim_cfg))
    if np.any(~(vlim > 0)):
        raise ModelError("robot configuration: velocity limits must be positive")
    lower = np.array(model.lowerPositionLimit[7:], dtype=float)
    upper = np.array(model.upperPositionLimit[7:], dtype=float)
    if np.any(~np.isfinite(lower)) or np.any(~np.isfinite(upper)) or np.any(lower > upper):
        raise ModelError(f"model {model_path} must give finite joint limits with lower <= upper")

    jl_joints = tuple(config.get("joint_limit_task_joints") or joint_names)
    for jname in jl_joints:
        if jname not in joint_names:
            raise JointNotFound(jname, list(joint_names))
    sole_size = tuple(float(x) for x in config.get("sole_size", (0.1, 0.06)))
    if len(sole_size) != 2 or min(sole_size) <= 0:
        raise ModelError("robot configuration: sole_size must be [length, width] > 0")

    imu = config.get("imu")
    torso = config.get("torso")
    return RobotModel(
        name=name,
        model=model,
        model_path=model_path,
        joint_names=joint_names,
        feet=feet,
        sole_size=(sole_size[0], sole_size[1]),
        lower=lower,
        upper=upper,
        velocity_limit=vlim,
        effort_limit=np.array(model.effortLimit[6:], dtype=float),
        postures=postures,
        default_posture=default_posture,
        imu_frame=frame(imu, "imu") if imu else None,
        torso_frame=frame(torso, "torso") if torso else None,
        joint_limit_task_joints=jl_joints,
        servo_stiffness=servo,
        plant=None if config.get("plant") is None else dict(config["plant"]),
        config=dict(config),
    )


def _per_joint(value: Any, joint_names: tuple[str, ...], what: str) -> np.ndarray:
    """A scalar, or ``{default: x, joint: y, ...}``, as one positive value per joint."""
    if isinstance(value, dict):
        for key in value:
            if key != "default" and key not in joint_names:
                raise JointNotFound(str(key), list(joint_names))
        if "default" not in value and any(j not in value for j in joint_names):
            raise ModelError(f"robot configuration: {what} needs a 'default' or every joint")
        arr = np.array([float(value.get(j, value.get("default", 0.0))) for j in joint_names])
    else:
        arr = np.full(len(joint_names), float(value))
    if np.any(~(arr > 0)) or np.any(~np.isfinite(arr)):
        raise ModelError(f"robot configuration: {what} must be finite and > 0")
    return arr
