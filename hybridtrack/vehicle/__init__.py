"""The vehicle: parameters, models (kinematic and dynamic single track), steering actuator."""

from hybridtrack.vehicle.actuator import SteeringActuator
from hybridtrack.vehicle.models import DynamicSingleTrack, KinematicBicycle, VehicleModel, make_model
from hybridtrack.vehicle.params import IONIQ_ELECTRIC_2020, VehicleParams
from hybridtrack.vehicle.state import VehicleState

__all__ = [
    "IONIQ_ELECTRIC_2020",
    "DynamicSingleTrack",
    "KinematicBicycle",
    "SteeringActuator",
    "VehicleModel",
    "VehicleParams",
    "VehicleState",
    "make_model",
]
