"""The comma2k19 example end to end, as issue 36's "done when" runs it: the segment imported
(``--poses laika``), a map taught from its own fixes (``maps from-track``), and replay with the
RAV4 of pp-gps, stanley-plus, mpc-gps and ``hybrid`` against the human driver, each beside the
zero-steering baseline; and the same drive as another stack records it (Autoware's topic names
and VelocityReport, no --topic) giving the same figures."""

from pathlib import Path

import pytest

pytest.importorskip("rosbags", reason="ROS 2 bags need the bags extra (pip install 'hybridtrack[bags]')")
pytest.importorskip("lanelet2", reason="Lanelet2 maps need the maps extra (pip install 'hybridtrack[maps]')")

from hybridtrack.bags.comma2k19 import VEHICLE, import_segment  # noqa: E402
from hybridtrack.bags.replay import replay  # noqa: E402
from hybridtrack.bags.track import from_track  # noqa: E402
from hybridtrack.maps.scenario import lanelet_scenario  # noqa: E402
from hybridtrack.vehicle.files import load_vehicle  # noqa: E402

SEGMENT = (Path(__file__).resolve().parents[3] / "shared" / "data" / "comma2k19" / "Example_1"
           / "b0c9d2329ad1606b|2018-08-02--08-34-47" / "40")
TRACKERS = ["pp-gps", "stanley-plus", "mpc-gps", "hybrid"]

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not SEGMENT.is_dir(), reason=f"the comma2k19 example segment is not at {SEGMENT}")]


@pytest.fixture(scope="module")
def drives(tmp_path_factory):
    """The replay of both styles of the imported drive on the taught map: {style: ReplayResult}."""
    out = tmp_path_factory.mktemp("comma")
    car = load_vehicle(VEHICLE)
    results = {}
    for style in ("standard", "autoware"):
        bag = out / f"bag_{style}"
        import_segment(SEGMENT, bag, poses="laika", style=style)
        if style == "standard":
            _, route = from_track(bag, out / "comma.osm")
            road = lanelet_scenario(out / "comma.osm", *route)
        # the autoware-style bag replays without --vehicle: the RAV4 the import named in its custom_data
        results[style] = replay(bag, TRACKERS, road, vehicle=car if style == "standard" else None)
    return results


def test_every_tracker_steers_like_the_driver_at_least_as_well_as_steering_straight(drives):
    """Issue 36's targets: a command on at least 99 % of the cycles, an RMSE(steer) against the
    driver at most 1.2 x the zero-steering baseline's on the same cycles, and a mean (command -
    driven) under 0.02 deg (a heading taken from true north instead of the grid, or a stale fix,
    shows as a standing bias of 0.1-0.4 deg)."""
    res = drives["standard"]
    assert not res.not_run and not res.errors
    for name in TRACKERS:
        c = res.comparison(name)
        assert res.as_dict()["trackers"][name]["command_share"] >= 0.99, name
        zero = c["baselines"]["zero"]["rmse_steer_vs_driven_deg"]
        assert c["rmse_steer_vs_driven_deg"] <= 1.2 * zero, (name, c["rmse_steer_vs_driven_deg"], zero)
        assert abs(c["mean_command_minus_driven_deg"]) < 0.02, (name, c["mean_command_minus_driven_deg"])


def test_another_stacks_recording_of_the_drive_gives_the_same_figures(drives):
    a, b = drives["standard"], drives["autoware"]
    assert a.vehicle == b.vehicle == "toyota-rav4-2017" and a.vehicle_note is None
    assert b.inputs["wheel"].startswith("/vehicle/status/velocity_status")  # VelocityReport, found by type
    for name in TRACKERS:
        ca, cb = a.comparison(name), b.comparison(name)
        assert abs(ca["rmse_steer_vs_driven_deg"] - cb["rmse_steer_vs_driven_deg"]) < 0.005, name
        assert abs(ca["mean_command_minus_driven_deg"] - cb["mean_command_minus_driven_deg"]) < 0.005, name
