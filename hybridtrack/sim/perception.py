"""The simulator's perception wiring: which lane measurement a run uses, and the callable that
turns each camera frame into a LaneResult (the lane pipeline, behind ENet-SAD for RGB frames)."""

from __future__ import annotations

from hybridtrack.errors import HybridtrackError
from hybridtrack.lanes.pipeline import LaneImageError, LaneProcessor, LaneResult
from hybridtrack.sensors.camera import CameraModel

PERCEPTIONS = ("oracle", "enet")


def check_perception(perception: str) -> None:
    """``oracle`` (label images from the map) or ``enet`` (camera images through ENet-SAD)."""
    if perception not in PERCEPTIONS:
        raise HybridtrackError(f"unknown perception {perception!r}; valid: {', '.join(PERCEPTIONS)}")


def make_frame_pipeline(vehicle, perception: str = "oracle"):
    """A callable turning a camera ``LaneFrame`` into a ``LaneResult`` (used by the simulator)."""
    check_perception(perception)
    cam = CameraModel.from_vehicle(vehicle)
    proc = LaneProcessor(cam)
    if perception == "enet":  # RGB frame (the network's view) -> ENet-SAD labels -> the camera's size -> the pipeline
        from hybridtrack.perception.segmenter import EnetSegmenter

        segmenter = EnetSegmenter()

        def run_enet(frame) -> LaneResult:
            labels = segmenter.lane_labels(frame.image, cam)
            return proc.process(labels, stamp=frame.stamp, validate=False)

        run_enet.processor = proc
        run_enet.segmenter = segmenter
        return run_enet

    shape = (cam.height, cam.width)

    def run(frame) -> LaneResult:
        # the simulator's own frames need no value checks, but a recorded frame may come from another camera
        if frame.labels.shape != shape:
            h, w = frame.labels.shape[:2]
            raise LaneImageError(f"a label image of {w} x {h} px, but the camera of {vehicle.name} takes "
                                 f"{cam.width} x {cam.height} (is it another vehicle's?)")
        return proc.process(frame.labels, stamp=frame.stamp, validate=False)

    run.processor = proc
    return run
