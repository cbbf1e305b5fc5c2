"""ROS 2 bags (MCAP storage): a simulated drive recorded (recorder.py), a recorded drive replayed
through the trackers and the observer (replay.py); topics and types in messages.py and
docs/recording.md. Needs the ``bags`` extra (rosbags)."""

from __future__ import annotations

from pathlib import Path


def recording(record: str | Path | None, scenario: str, tracker: str, seed: int, live=None) -> list | None:
    """The taps that record one drive as a ROS 2 bag under ``record`` (one bag folder per run,
    named after the scenario, the tracker and the seed) and stream it to ``live`` (a LiveSink),
    or None for neither."""
    if record is None and live is None:
        return None
    from hybridtrack.bags.recorder import BagSink, MessageRecorder

    def safe(text: str) -> str:
        return "".join(c if c.isalnum() or c in "-_." else "-" for c in text)

    import hashlib

    stem = safe(Path(str(scenario)).stem)
    if str(scenario) != Path(str(scenario)).stem:  # a file: two folders may hold roads of one name
        stem += "-" + hashlib.sha1(str(Path(str(scenario)).resolve()).encode()).hexdigest()[:6]
    name = f"{stem}_{safe(tracker)}_seed{seed}"
    sinks = ([] if record is None else [BagSink(Path(record) / name)]) + ([] if live is None else [live])
    return [MessageRecorder(sinks)]
