"""Vehicle files: the parameters of SPEC section 2 as YAML, read into ``VehicleParams``.

A vehicle file names the car and gives every parameter, grouped by concern, with its unit in the
key's name::

    name: toyota-rav4-2017                 # what a run's record calls the car
    description: 2017 Toyota RAV4 ...      # optional, free text
    geometry:     {wheelbase_m, length_m, width_m, front_overhang_m}
    steering:     {steering_ratio, max_steer_deg | max_steer_rad, max_steer_rate_deg_s | max_steer_rate_rad_s,
                   lag_s, dead_time_s}
    mounts:       {gnss_from_bumper_m, gnss_height_m, imu_from_bumper_m, imu_height_m}
    mass:         {mass_kg, cg_to_front_m, yaw_inertia_kg_m2, cg_height_m}
    tyres:        {friction, cornering_front_per_rad, cornering_rear_per_rad}
    longitudinal: {max_accel_m_s2, max_speed_m_s}
    camera:       {width_px, height_px, fx_px and fy_px | hfov_deg | hfov_rad, cx_px, cy_px,
                   from_bumper_m, height_m, left_m, pitch_deg | pitch_rad}

The unit scheme: the suffix is the unit, ``_a_b`` reads a per b and ``_a_b2`` a per b squared
(``_m_s2`` is m/s^2, ``_rad_s`` rad/s, ``_kg_m2`` kg m^2, ``_per_rad`` 1/rad, ``_px`` pixels); a
key without a suffix is dimensionless. Angles may be given in degrees or in radians: each angle
has both keys, and exactly one of them is given. The camera's focal length is ``fx_px`` and
``fy_px`` [px], or the horizontal field of view (``hfov_deg``/``hfov_rad``) for square pixels,
fx = fy = (width / 2) / tan(hfov / 2). Mounts follow SPEC section 2: metres behind the front
bumper and above the ground (``left_m``: the camera's offset to the left of the car's centre
line); ``pitch``: the optical axis below the horizon. Inside, everything is SI.

Every key is checked: an unknown or missing key, a value of the wrong type, NaN or infinite, a
duplicated key, and a value out of its range (a wheelbase or steering ratio of zero, a negative
mass, ...) each raise a ``VehicleFileError`` naming the file and the key. The shipped vehicles
are in ``vehicle/data/`` (``shipped_vehicles``); ``load_vehicle`` takes a shipped name or a path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import yaml

from hybridtrack.errors import HybridtrackError
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020, CameraParams, VehicleParams, VehicleParamsError

DEFAULT_VEHICLE = IONIQ_ELECTRIC_2020.name
SUFFIXES = (".yaml", ".yml")


class VehicleFileError(HybridtrackError):
    """A vehicle file that is missing, unreadable or malformed; the message names the file and the key."""


@dataclass(frozen=True)
class _Key:
    """One parameter: its section, the key's stem, the dataclass field, and the unit kind: ``m``,
    ``s``, ``kg``, ``kg_m2``, ``m_s``, ``m_s2``, ``per_rad``, ``px`` (a whole number), ``angle``
    (``_deg`` or ``_rad``), ``rate`` (``_deg_s`` or ``_rad_s``), or ``""`` (dimensionless)."""

    section: str
    stem: str
    field: str
    unit: str

    @property
    def names(self) -> tuple[str, ...]:
        """The key names the file may use (two for an angle: degrees or radians)."""
        if self.unit == "angle":
            return f"{self.stem}_deg", f"{self.stem}_rad"
        if self.unit == "rate":
            return f"{self.stem}_deg_s", f"{self.stem}_rad_s"
        return (f"{self.stem}_{self.unit}" if self.unit else self.stem,)


KEYS = (
    _Key("geometry", "wheelbase", "wheelbase", "m"),
    _Key("geometry", "length", "length", "m"),
    _Key("geometry", "width", "width", "m"),
    _Key("geometry", "front_overhang", "front_overhang", "m"),
    _Key("steering", "steering_ratio", "steering_ratio", ""),
    _Key("steering", "max_steer", "max_steer", "angle"),
    _Key("steering", "max_steer_rate", "max_steer_rate", "rate"),
    _Key("steering", "lag", "steer_lag", "s"),
    _Key("steering", "dead_time", "steer_dead_time", "s"),
    _Key("mounts", "gnss_from_bumper", "gnss_from_bumper", "m"),
    _Key("mounts", "gnss_height", "gnss_height", "m"),
    _Key("mounts", "imu_from_bumper", "imu_from_bumper", "m"),
    _Key("mounts", "imu_height", "imu_height", "m"),
    _Key("mass", "mass", "mass", "kg"),
    _Key("mass", "cg_to_front", "cg_to_front", "m"),
    _Key("mass", "yaw_inertia", "yaw_inertia", "kg_m2"),
    _Key("mass", "cg_height", "cg_height", "m"),
    _Key("tyres", "friction", "friction", ""),
    _Key("tyres", "cornering_front", "cornering_front", "per_rad"),
    _Key("tyres", "cornering_rear", "cornering_rear", "per_rad"),
    _Key("longitudinal", "max_accel", "max_accel", "m_s2"),
    _Key("longitudinal", "max_speed", "max_speed", "m_s"),
    _Key("camera", "width", "camera.width_px", "px"),
    _Key("camera", "height", "camera.height_px", "px"),  # the image's height (``height_m`` is the mount's)
    _Key("camera", "cx", "camera.cx", "px"),
    _Key("camera", "cy", "camera.cy", "px"),
    _Key("camera", "from_bumper", "camera.from_bumper", "m"),
    _Key("camera", "height", "camera.height", "m"),
    _Key("camera", "left", "camera.left", "m"),
    _Key("camera", "pitch", "camera.pitch", "angle"),
)
FOCAL = ("fx_px", "fy_px", "hfov_deg", "hfov_rad")  # the camera's focal length: fx and fy, or the field of view
SECTIONS = tuple(dict.fromkeys(k.section for k in KEYS))
TOP = ("name", "description", *SECTIONS)
WHOLE = ("camera.width_px", "camera.height_px")  # fields that take whole numbers of pixels


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a key given twice in one mapping (PyYAML keeps the last)."""


def _unique_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: dict = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(None, None, f"key {key!r} given twice", key_node.start_mark)
        seen[key] = True
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _unique_mapping)


def shipped_dir() -> Path:
    return Path(str(resources.files("hybridtrack.vehicle") / "data"))


def shipped_vehicles() -> dict[str, Path]:
    """The vehicles shipped with the package: name (the file's stem) -> file, sorted by name."""
    return {p.stem: p for p in sorted(shipped_dir().iterdir()) if p.suffix in SUFFIXES and p.is_file()}


def resolve_vehicle(spec: str | Path) -> Path:
    """The file ``spec`` names: a shipped vehicle's name, or the path of a vehicle file."""
    shipped = shipped_vehicles()
    if isinstance(spec, str) and spec in shipped:
        return shipped[spec]
    path = Path(spec)
    if path.is_file():
        return path
    raise VehicleFileError(f"vehicle {str(spec)!r}: neither a shipped vehicle ({', '.join(shipped)}) nor a vehicle "
                           "file (no such file)")


def load_vehicle(spec: str | Path | None = None) -> VehicleParams:
    """The vehicle ``spec`` names (a shipped name or a file; None: the Ioniq, the default)."""
    if spec is None:
        return IONIQ_ELECTRIC_2020
    path = resolve_vehicle(spec)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise VehicleFileError(f"vehicle file {path}: cannot be read ({exc})") from exc
    return parse_vehicle(text, str(path))


def parse_vehicle(text: str, source: str = "<string>") -> VehicleParams:
    """``VehicleParams`` from the text of a vehicle file (``source`` names it in errors)."""

    def fail(key: str, problem: str):
        where = f"{key}: " if key else ""
        raise VehicleFileError(f"vehicle file {source}: {where}{problem}")

    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        fail("", f"not valid YAML ({' '.join(str(exc).split())})")
    if not isinstance(data, dict):
        fail("", f"must be a mapping of {', '.join(TOP)}, got {type(data).__name__}")
    _known(data, TOP, "", fail)
    for key in ("name", *SECTIONS):
        if key not in data:
            fail(key, "missing")
    name = data["name"]
    if not isinstance(name, str) or not name.strip():
        fail("name", f"must be a non-empty string, got {name!r}")
    if "description" in data and not isinstance(data["description"], str):
        fail("description", f"must be a string, got {data['description']!r}")
    for section in SECTIONS:
        if not isinstance(data[section], dict):
            fail(section, f"must be a mapping of its keys, got {type(data[section]).__name__}")
        allowed = [n for k in KEYS if k.section == section for n in k.names] + (list(FOCAL) if section == "camera"
                                                                                 else [])
        _known(data[section], allowed, f"{section}.", fail)

    values: dict[str, float | int] = {}
    where: dict[str, str] = {}  # field -> the key it was read from
    raw: dict[str, object] = {}  # field -> the value as the file gives it
    for k in KEYS:
        block = data[k.section]
        given = [n for n in k.names if n in block]
        if not given:
            fail(f"{k.section}.{k.names[0]}", "missing" + (f" (or {k.section}.{k.names[1]})" if len(k.names) > 1
                                                           else ""))
        if len(given) > 1:
            fail(f"{k.section}.{given[0]}", f"give one of {k.section}.{given[0]} and {k.section}.{given[1]}, not both")
        key = f"{k.section}.{given[0]}"
        value = _number(block[given[0]], key, k.field in WHOLE, fail)
        values[k.field] = math.radians(value) if given[0].endswith(("_deg", "_deg_s")) else value
        where[k.field], raw[k.field] = key, block[given[0]]
    _focal(data["camera"], values, where, fail)

    camera = {f.split(".", 1)[1]: v for f, v in values.items() if f.startswith("camera.")}
    top = {f: v for f, v in values.items() if not f.startswith("camera.")}
    try:
        return VehicleParams(name=name.strip(), camera=CameraParams(**camera), source=source, **top)
    except VehicleParamsError as exc:
        key = where.get(exc.field, exc.field)
        problem = str(exc).replace(f"vehicle parameter {exc.field} ", "")
        if key.endswith(("_deg", "_deg_s")) and " deg" not in problem:  # the dataclass speaks radians
            problem += f" (the file gives {raw[exc.field]!r} deg)"
        fail(key, problem)


def _known(block: dict, allowed, prefix: str, fail) -> None:
    for key in block:
        if key not in allowed:
            fail(f"{prefix}{key}", f"unknown key; valid keys here: {', '.join(allowed)}")


def _number(value, key: str, whole: bool, fail) -> float | int:
    """A finite number (a whole one for ``whole``), or the typed error naming the key."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        fail(key, f"must be a number, got {value!r}")
    if not math.isfinite(value):
        fail(key, f"must be finite, got {value!r}")
    if whole:
        if not isinstance(value, int):
            fail(key, f"must be a whole number of pixels, got {value!r}")
        return value
    return float(value)


def _focal(block: dict, values: dict, where: dict, fail) -> None:
    """The camera's focal lengths: ``fx_px`` and ``fy_px``, or a horizontal field of view."""
    given = [k for k in FOCAL if k in block]
    if given in (["fx_px", "fy_px"], ["hfov_deg"], ["hfov_rad"]):
        if given[0] == "fx_px":
            for k in given:
                values[f"camera.{k[:2]}"] = _number(block[k], f"camera.{k}", False, fail)
                where[f"camera.{k[:2]}"] = f"camera.{k}"
            return
        key = f"camera.{given[0]}"
        hfov = _number(block[given[0]], key, False, fail)
        hfov = math.radians(hfov) if given[0] == "hfov_deg" else hfov
        if not 0.0 < hfov < math.pi:
            fail(key, f"must be a field of view between 0 and 180 deg, got {block[given[0]]!r}")
        f = (values["camera.width_px"] / 2.0) / math.tan(hfov / 2.0)
        values["camera.fx"] = values["camera.fy"] = f
        where["camera.fx"] = where["camera.fy"] = key
        return
    if not given:
        fail("camera.fx_px", "missing: give camera.fx_px and camera.fy_px, or camera.hfov_deg (or camera.hfov_rad)")
    fail(f"camera.{given[0]}", f"the focal length is camera.fx_px and camera.fy_px, or one field of view "
                               f"(camera.hfov_deg or camera.hfov_rad); got {', '.join(given)}")


def camera_summary(v: VehicleParams) -> str:
    """One line: the camera's image size, focal lengths, principal point, field of view, mount and pitch."""
    c = v.camera
    return (f"{c.width_px} x {c.height_px} px, f {c.fx:.1f}/{c.fy:.1f} px, principal point ({c.cx:.1f}, "
            f"{c.cy:.1f}), hfov {math.degrees(c.hfov):.1f} deg, {v.camera_x:.2f} m ahead of the rear axle, "
            f"{c.height:.2f} m high, pitch {math.degrees(c.pitch):.2f} deg")


__all__ = ["DEFAULT_VEHICLE", "KEYS", "VehicleFileError", "camera_summary", "load_vehicle", "parse_vehicle",
           "resolve_vehicle", "shipped_vehicles"]
