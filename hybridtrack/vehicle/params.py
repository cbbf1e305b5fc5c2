"""Vehicle parameters: Hyundai Ioniq Electric 2020 by default (SPEC section 2).

Geometry and steering come from the paper and the manufacturer; mass, inertia and tyre data
are documented estimates (no public measurement exists); each field says which. The lane
camera's intrinsics and mount are a group of their own (``CameraParams``). Other vehicles are
read from YAML files into these dataclasses (``vehicle/files.py``; the shipped ones in
``vehicle/data/``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hybridtrack.errors import HybridtrackError
from hybridtrack.units import G


class VehicleParamsError(HybridtrackError, ValueError):
    """A vehicle parameter out of its range; ``field`` names it (``camera.<name>`` for the camera's)."""

    def __init__(self, field_name: str, message: str):
        super().__init__(message)
        self.field = field_name

    def __reduce__(self):  # raised in a worker process, it must cross back to the parent
        return type(self), (self.field, str(self))


def _check(obj, names: tuple[str, ...], prefix: str = "", strict: bool = True) -> None:
    """Every named field finite and > 0 (``strict``) or >= 0."""
    for name in names:
        value = getattr(obj, name)
        ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
        if not (ok and (value > 0 if strict else value >= 0)):
            bound = "> 0" if strict else ">= 0"
            raise VehicleParamsError(prefix + name, f"vehicle parameter {prefix}{name} must be finite and {bound}, "
                                                    f"got {value!r}")


# The Brio's 90 deg horizontal field of view at CULane's 1640 px: fx = (W / 2) / tan(hfov / 2)
_IONIQ_FOCAL = (1640 / 2.0) / math.tan(math.radians(90.0) / 2.0)  # [px], 820


@dataclass(frozen=True)
class CameraParams:
    """The lane camera: a pinhole (no distortion) with its image size, intrinsics and mount.

    Pixel (u, v) of a point (X, Y, Z) in the camera frame (x right, y down, z along the optical
    axis): u = fx X / Z + cx, v = fy Y / Z + cy; pixel centres at whole numbers, so the image's
    centre is ((width - 1) / 2, (height - 1) / 2). The mount follows SPEC section 2: measured
    from the front bumper and from the ground; the camera looks straight ahead, its optical axis
    ``pitch`` below the horizon.
    """

    width_px: int = 1640  # [px] image width (CULane geometry, SPEC section 3)
    height_px: int = 590  # [px] image height
    fx: float = _IONIQ_FOCAL  # [px] focal length along u: 90 deg horizontal field of view (Logitech Brio)
    fy: float = _IONIQ_FOCAL  # [px] focal length along v (square pixels)
    cx: float = (1640 - 1) / 2.0  # [px] principal point, the image centre
    cy: float = (590 - 1) / 2.0  # [px]
    from_bumper: float = 2.13  # [m] behind the front bumper (paper Fig. 3)
    height: float = 1.55  # [m] above the ground (paper Fig. 3)
    left: float = 0.0  # [m] lateral offset from the centre line of the car, + left
    pitch: float = math.radians(2.0)  # [rad] optical axis below the horizon; estimate

    def __post_init__(self):
        for name in ("width_px", "height_px"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 2:
                raise VehicleParamsError(f"camera.{name}", f"vehicle parameter camera.{name} must be a whole number "
                                                           f">= 2 [px], got {value!r}")
        _check(self, ("fx", "fy", "height"), "camera.")
        for name in ("cx", "cy", "from_bumper", "left", "pitch"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise VehicleParamsError(f"camera.{name}", f"vehicle parameter camera.{name} must be a finite "
                                                           f"number, got {value!r}")
        if not abs(self.pitch) < math.pi / 2:
            raise VehicleParamsError("camera.pitch", f"vehicle parameter camera.pitch must be within +-90 deg, got "
                                                     f"{math.degrees(self.pitch):.1f} deg")

    @property
    def hfov(self) -> float:
        """[rad] horizontal field of view, 2 atan(W / (2 fx))."""
        return 2.0 * math.atan(self.width_px / (2.0 * self.fx))


@dataclass(frozen=True)
class VehicleParams:
    name: str = "ioniq-electric-2020"  # the name a run's record carries
    # --- geometry (paper / Hyundai data sheet) ---
    wheelbase: float = 2.70  # [m], Hyundai Ioniq Electric 2020
    length: float = 4.47  # [m], Hyundai data sheet
    width: float = 1.82  # [m], Hyundai data sheet
    front_overhang: float = 0.90  # [m], bumper to front axle (SPEC section 2, "about 0.9 m")
    # --- steering (SPEC section 2, the authors' own scaling) ---
    steering_ratio: float = 14.7  # [-], 525 deg steering wheel <-> 35.75 deg road wheel
    max_steer: float = 0.624  # [rad], road-wheel angle limit (35.75 deg)
    max_steer_rate: float = 0.50  # [rad/s], road wheel; estimate for the EPS motor (~420 deg/s wheel)
    steer_lag: float = 0.08  # [s], first-order lag of the EPS position loop; estimate
    steer_dead_time: float = 0.05  # [s], CAN + EPS dead time; estimate
    # --- sensor mounts, from the front bumper / the ground (paper Fig. 3); the camera's in ``camera`` ---
    gnss_from_bumper: float = 0.825  # [m]
    gnss_height: float = 0.93  # [m]
    imu_from_bumper: float = 3.78  # [m]
    imu_height: float = 0.80  # [m]
    # --- mass and inertia: estimates ---
    mass: float = 1650.0  # [kg], 1527 kg kerb (Hyundai) + driver and equipment; estimate
    cg_to_front: float = 1.13  # [m], lf; about 58 % of the weight on the front axle; estimate
    yaw_inertia: float = 2900.0  # [kg m^2], ~ m * lf * lr; estimate
    cg_height: float = 0.55  # [m], estimate
    # --- tyres (CommonRoad single-track form: cornering stiffness per unit axle load) ---
    friction: float = 1.0  # [-], dry asphalt
    cornering_front: float = 15.0  # [1/rad], C_Sf; estimate, softer than the rear -> understeer
    cornering_rear: float = 20.0  # [1/rad], C_Sr; estimate
    # --- longitudinal ---
    max_accel: float = 3.0  # [m/s^2], drive and brake limit in the models
    max_speed: float = 45.0  # [m/s]
    # --- the lane camera (Logitech Brio class, SPEC section 3) ---
    camera: CameraParams = CameraParams()
    # the file these parameters were read from ("" for the built-in default); not part of equality
    source: str = field(default="", compare=False)

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise VehicleParamsError("name", f"vehicle parameter name must be a non-empty string, got {self.name!r}")
        _check(self, ("wheelbase", "length", "width", "steering_ratio", "max_steer", "max_steer_rate", "mass",
                      "yaw_inertia", "cg_to_front", "cg_height", "friction", "cornering_front", "cornering_rear",
                      "max_accel", "max_speed"))
        _check(self, ("front_overhang", "steer_lag", "steer_dead_time", "gnss_height", "imu_height"), strict=False)
        for name in ("gnss_from_bumper", "imu_from_bumper"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise VehicleParamsError(name, f"vehicle parameter {name} must be a finite number, got {value!r}")
        if not self.cg_to_front < self.wheelbase:
            raise VehicleParamsError("cg_to_front", f"vehicle parameter cg_to_front must be shorter than the wheelbase "
                                                    f"({self.wheelbase:g} m), got {self.cg_to_front!r}")
        if not self.max_steer < math.pi / 2:
            raise VehicleParamsError("max_steer", f"vehicle parameter max_steer must be below 90 deg, got "
                                                  f"{math.degrees(self.max_steer):.1f} deg")
        if not isinstance(self.camera, CameraParams):
            raise VehicleParamsError("camera", f"vehicle parameter camera must be a CameraParams, got "
                                               f"{type(self.camera).__name__}")

    # Positions in the vehicle frame: origin at the rear-axle centre, x forward, y left.
    @property
    def cg_to_rear(self) -> float:
        """lr [m], centre of gravity to rear axle."""
        return self.wheelbase - self.cg_to_front

    @property
    def front_bumper_x(self) -> float:
        """[m] x of the front bumper in the vehicle frame."""
        return self.wheelbase + self.front_overhang

    @property
    def rear_bumper_x(self) -> float:
        """[m] x of the rear bumper in the vehicle frame (negative)."""
        return self.front_bumper_x - self.length

    @property
    def camera_x(self) -> float:
        """[m] x of the camera in the vehicle frame."""
        return self.front_bumper_x - self.camera.from_bumper

    @property
    def camera_height(self) -> float:
        """[m] height of the camera above the ground."""
        return self.camera.height

    @property
    def gnss_x(self) -> float:
        """[m] lever arm of the GNSS antenna along x (the antenna sits near the front axle)."""
        return self.front_bumper_x - self.gnss_from_bumper

    @property
    def imu_x(self) -> float:
        return self.front_bumper_x - self.imu_from_bumper

    @property
    def understeer_gradient(self) -> float:
        """K [rad/(m/s^2)]: steady-state delta = L / R + K * a_y (single-track, linear tyres)."""
        return (1.0 / self.cornering_front - 1.0 / self.cornering_rear) / (self.friction * G)

    @property
    def rear_slip_gain(self) -> float:
        """[rad / (m/s^2)] the rear axle's slip angle per lateral acceleration (linear tyres): its course
        is the yaw less this times a_y, so dead reckoning along the yaw alone would drift in curves."""
        return 1.0 / (self.friction * G * self.cornering_rear)

    def footprint(self) -> tuple[tuple[float, float], ...]:
        """The body's four corners in the vehicle frame: front-left, front-right, rear-right, rear-left."""
        half = self.width / 2.0
        f, r = self.front_bumper_x, self.rear_bumper_x
        return ((f, half), (f, -half), (r, -half), (r, half))


IONIQ_ELECTRIC_2020 = VehicleParams()
