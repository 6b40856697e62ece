"""The hybrid robot's geometry and actuator limits, kept as data (`hybrid5.toml`).

Frames (all SI):
- world: z up; by default the workpiece's top surface lies at z = 0 under the robot.
- U frame: at the central leg's universal joint, rotated by pi about world x, so its z axis
  points down along the central leg at zero tilt. `central_u1` turns about its x axis,
  `central_u2` about the resulting y axis, `central_p` slides along the resulting z axis.
- platform frame: the leg frame moved by the extension p along z; the platform anchors of the
  three UPS legs are given in it.
- the wrist centre lies on the central leg's axis, `wrist_offset_m` beyond the platform origin;
  `wrist_1` turns about platform x, `wrist_2` about the resulting y (an A-B wrist, see
  `hybrid5.toml` for why not C-A); the tool tip is `tool_length_m` further along the tool's z.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robot_description.exceptions import GeometryError

__all__ = ["DEFAULT_GEOMETRY_PATH", "RobotGeometry", "load_geometry"]

DEFAULT_GEOMETRY_PATH = Path(__file__).with_name("hybrid5.toml")

FloatArray = NDArray[np.float64]

_ARRAY_SHAPES: dict[str, tuple[int, ...]] = {
    "central_u_position_m": (3,),
    "extension_range_m": (2,),
    "base_anchors_m": (3, 3),
    "platform_anchors_m": (3, 3),
    "leg_stroke_m": (2,),
    "wrist_range_rad": (2, 2),
    "wrist_velocity_limit_rad_s": (2,),
    "wrist_acceleration_limit_rad_s2": (2,),
}


def _frozen(values: Any, shape: tuple[int, ...]) -> FloatArray:
    array = np.array(values, dtype=np.float64)
    array.setflags(write=False)
    if array.shape != shape:
        raise GeometryError(f"expected shape {shape}, got {array.shape}")
    return array


@dataclass(frozen=True, kw_only=True, eq=False)
class RobotGeometry:
    """Dimensions and limits of the 3-UPS/UP + 2R hybrid robot.

    Attributes:
        name: Name of the robot (used in the URDF and the program header).
        central_u_position_m: Centre of the central leg's U joint in the world frame [m].
        tilt_limit_rad: Largest tilt of the central leg from the vertical [rad].
        extension_range_m: Range of the central leg's extension p [m].
        base_anchors_m: Base anchor centres of legs 1..3 in the world frame, 3x3 [m].
        platform_anchors_m: Platform anchor centres of legs 1..3 in the platform frame, 3x3 [m].
        leg_stroke_m: Shortest and longest length of every UPS leg [m].
        leg_velocity_limit_m_s: Largest leg speed [m/s].
        leg_acceleration_limit_m_s2: Largest leg acceleration [m/s^2].
        wrist_offset_m: Platform origin to wrist centre along the leg axis [m].
        wrist_range_rad: Range of `wrist_1` and `wrist_2`, 2x2 [rad].
        wrist_velocity_limit_rad_s: Largest rate of `wrist_1`, `wrist_2` [rad/s].
        wrist_acceleration_limit_rad_s2: Largest acceleration of `wrist_1`, `wrist_2` [rad/s^2].
        tool_length_m: Wrist centre to the pad face along the tool axis, piston at mid-stroke [m].
        cylinder_stroke_m: Stroke of the pneumatic cylinder along the tool axis [m].
        head_radius_m: Radius of the polishing head, for drawing [m].
        source: File the geometry was read from, if any.
    """

    name: str = "hybrid5"
    central_u_position_m: FloatArray
    tilt_limit_rad: float
    extension_range_m: FloatArray
    base_anchors_m: FloatArray
    platform_anchors_m: FloatArray
    leg_stroke_m: FloatArray
    leg_velocity_limit_m_s: float
    leg_acceleration_limit_m_s2: float
    wrist_offset_m: float
    wrist_range_rad: FloatArray
    wrist_velocity_limit_rad_s: FloatArray
    wrist_acceleration_limit_rad_s2: FloatArray
    tool_length_m: float
    cylinder_stroke_m: float
    head_radius_m: float = 0.06
    source: str = field(default="<in memory>")

    def __post_init__(self) -> None:
        for key, shape in _ARRAY_SHAPES.items():
            try:
                array = _frozen(getattr(self, key), shape)
            except (TypeError, ValueError) as exc:
                raise GeometryError(
                    f"{self.source}: {key} = {getattr(self, key)!r}: {exc}"
                ) from exc
            if not np.all(np.isfinite(array)):
                raise GeometryError(f"{self.source}: {key} = {array.tolist()}: must be finite")
            object.__setattr__(self, key, array)
        positive = {
            "tilt_limit_rad": (0.0, math.pi / 2),
            "leg_velocity_limit_m_s": (0.0, math.inf),
            "leg_acceleration_limit_m_s2": (0.0, math.inf),
            "tool_length_m": (0.0, math.inf),
            "cylinder_stroke_m": (0.0, math.inf),
            "head_radius_m": (0.0, math.inf),
        }
        for key, (low, high) in positive.items():
            value = getattr(self, key)
            if not isinstance(value, int | float) or not (low < value < high):
                raise GeometryError(
                    f"{self.source}: {key} = {value!r}: must be a number in ({low}, {high})"
                )
        if not isinstance(self.wrist_offset_m, int | float) or not math.isfinite(
            self.wrist_offset_m
        ):
            raise GeometryError(f"{self.source}: wrist_offset_m = {self.wrist_offset_m!r}")
        for key in ("extension_range_m", "leg_stroke_m"):
            low, high = getattr(self, key)
            if not 0.0 < low < high:
                raise GeometryError(
                    f"{self.source}: {key} = [{low}, {high}]: expected 0 < min < max [m]"
                )
        for j, (low, high) in enumerate(self.wrist_range_rad):
            if not -math.pi / 2 < low < high < math.pi / 2:
                raise GeometryError(
                    f"{self.source}: wrist_range_rad[{j}] = [{low}, {high}]: expected "
                    f"-pi/2 < min < max < pi/2 [rad] (the closed-form IK's branch)"
                )
        for key in ("wrist_velocity_limit_rad_s", "wrist_acceleration_limit_rad_s2"):
            if np.any(getattr(self, key) <= 0.0):
                raise GeometryError(
                    f"{self.source}: {key} = {getattr(self, key).tolist()}: must be > 0"
                )

    # Limits gathered per actuator (legs 1..3 [m], wrist 1..2 [rad]).
    @property
    def actuator_lower(self) -> FloatArray:
        """Lower position limits of the 5 actuators [m, m, m, rad, rad]."""
        return np.concatenate([np.full(3, self.leg_stroke_m[0]), self.wrist_range_rad[:, 0]])

    @property
    def actuator_upper(self) -> FloatArray:
        """Upper position limits of the 5 actuators [m, m, m, rad, rad]."""
        return np.concatenate([np.full(3, self.leg_stroke_m[1]), self.wrist_range_rad[:, 1]])

    @property
    def actuator_velocity_limit(self) -> FloatArray:
        """Speed limits of the 5 actuators [m/s, m/s, m/s, rad/s, rad/s]."""
        return np.concatenate(
            [np.full(3, self.leg_velocity_limit_m_s), self.wrist_velocity_limit_rad_s]
        )

    @property
    def actuator_acceleration_limit(self) -> FloatArray:
        """Acceleration limits of the 5 actuators [m/s^2, ..., rad/s^2]."""
        return np.concatenate(
            [np.full(3, self.leg_acceleration_limit_m_s2), self.wrist_acceleration_limit_rad_s2]
        )


_SCHEMA: dict[str, tuple[str, str]] = {
    # attribute: (table.key in the file, what is expected)
    "name": ("robot.name", "a string"),
    "central_u_position_m": ("base.central_u_position_m", "3 numbers [m]"),
    "tilt_limit_rad": ("base.tilt_limit_rad", "a number in (0, pi/2) [rad]"),
    "extension_range_m": ("central_leg.extension_range_m", "[min, max] [m]"),
    "base_anchors_m": ("legs.base_anchors_m", "3 points of 3 numbers [m]"),
    "platform_anchors_m": ("legs.platform_anchors_m", "3 points of 3 numbers [m]"),
    "leg_stroke_m": ("legs.stroke_m", "[min, max] [m]"),
    "leg_velocity_limit_m_s": ("legs.velocity_limit_m_s", "a number > 0 [m/s]"),
    "leg_acceleration_limit_m_s2": ("legs.acceleration_limit_m_s2", "a number > 0 [m/s^2]"),
    "wrist_offset_m": ("wrist.offset_m", "a number [m]"),
    "wrist_range_rad": ("wrist.range_rad", "2 ranges [min, max] [rad]"),
    "wrist_velocity_limit_rad_s": ("wrist.velocity_limit_rad_s", "2 numbers > 0 [rad/s]"),
    "wrist_acceleration_limit_rad_s2": (
        "wrist.acceleration_limit_rad_s2",
        "2 numbers > 0 [rad/s^2]",
    ),
    "tool_length_m": ("tool.length_m", "a number > 0 [m]"),
    "cylinder_stroke_m": ("tool.cylinder_stroke_m", "a number > 0 [m]"),
    "head_radius_m": ("tool.head_radius_m", "a number > 0 [m]"),
}
_OPTIONAL = {"name", "head_radius_m"}


def load_geometry(path: str | Path = DEFAULT_GEOMETRY_PATH) -> RobotGeometry:
    """Read a robot geometry TOML file.

    Args:
        path: The geometry file; default: the robot of this project (`hybrid5.toml`).

    Returns:
        The validated geometry.

    Raises:
        GeometryError: The file is missing, is not TOML, lacks a key, or holds a bad value;
            the message names the file, the key, the value and what was expected.
    """
    path = Path(path)
    try:
        with path.open("rb") as stream:
            data = tomllib.load(stream)
    except FileNotFoundError as exc:
        raise GeometryError(f"{path}: no such geometry file") from exc
    except tomllib.TOMLDecodeError as exc:
        raise GeometryError(f"{path}: not valid TOML: {exc}") from exc
    kwargs: dict[str, Any] = {}
    for attribute, (dotted, expected) in _SCHEMA.items():
        table_name, key = dotted.split(".")
        table = data.get(table_name, {})
        if not isinstance(table, dict) or key not in table:
            if attribute in _OPTIONAL:
                continue
            raise GeometryError(f"{path}: missing key {dotted} (expected {expected})")
        value = table[key]
        if attribute == "name":
            if not isinstance(value, str) or not value:
                raise GeometryError(f"{path}: {dotted} = {value!r}: expected {expected}")
        elif attribute in _ARRAY_SHAPES:
            try:
                value = _frozen(value, _ARRAY_SHAPES[attribute])
            except (TypeError, ValueError) as exc:
                raise GeometryError(
                    f"{path}: {dotted} = {value!r}: expected {expected} ({exc})"
                ) from exc
        elif isinstance(value, bool) or not isinstance(value, int | float):
            raise GeometryError(f"{path}: {dotted} = {value!r}: expected {expected}")
        else:
            value = float(value)
        kwargs[attribute] = value
    try:
        return RobotGeometry(**kwargs, source=str(path))
    except GeometryError as exc:
        # Point at the file's key rather than the attribute name.
        message = str(exc)
        for attribute, (dotted, _) in _SCHEMA.items():
            message = message.replace(f": {attribute} =", f": {dotted} =")
        raise GeometryError(message) from exc
