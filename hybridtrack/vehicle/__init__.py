"""The vehicle: parameters, models (kinematic and dynamic single track), steering actuator. Vehicle
files (YAML) are read by ``hybridtrack.vehicle.files`` (imported where a file is read, not here: the
trackers import this package and stay light)."""

from hybridtrack.vehicle.actuator import SteeringActuator
from hybridtrack.vehicle.models import DynamicSingleTrack, KinematicBicycle, VehicleModel, make_model
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020, CameraParams, VehicleParams, VehicleParamsError
from hybridtrack.vehicle.state import VehicleState

__all__ = [
    "IONIQ_ELECTRIC_2020",
    "CameraParams",
    "DynamicSingleTrack",
    "KinematicBicycle",
    "SteeringActuator",
    "VehicleModel",
    "VehicleParams",
    "VehicleParamsError",
    "VehicleState",
    "make_model",
]
