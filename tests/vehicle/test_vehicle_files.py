"""Vehicle files (vehicle/files.py): the shipped cars, every key checked, and the vehicle carried
to every run and its record."""

import math
import pickle
import re

import numpy as np
import pytest
import yaml

from hybridtrack.sensors.camera import CameraModel
from hybridtrack.vehicle import IONIQ_ELECTRIC_2020, VehicleParams
from hybridtrack.vehicle.files import (
    KEYS,
    VehicleFileError,
    load_vehicle,
    parse_vehicle,
    resolve_vehicle,
    shipped_vehicles,
)

RAV4 = "toyota-rav4-2017"


def _ioniq_data() -> dict:
    return yaml.safe_load(shipped_vehicles()["ioniq-electric-2020"].read_text())


def _write(tmp_path, data, name="car.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_the_shipped_ioniq_is_the_default_vehicle_exactly():
    ioniq = load_vehicle("ioniq-electric-2020")
    assert ioniq == IONIQ_ELECTRIC_2020 and load_vehicle(None) is IONIQ_ELECTRIC_2020
    cam = CameraModel.from_vehicle(ioniq)
    f = 820.0 / math.tan(math.radians(90.0) / 2.0)  # the 90 deg Brio at 1640 px, to the last bit
    assert np.array_equal(cam.K, [[f, 0.0, 819.5], [0.0, f, 294.5], [0.0, 0.0, 1.0]])
    assert (cam.width, cam.height, cam.height_m, cam.pitch) == (1640, 590, 1.55, math.radians(2.0))
    assert cam.x == IONIQ_ELECTRIC_2020.wheelbase + 0.90 - 2.13


def test_the_shipped_rav4_carries_openpilots_and_comma2k19s_figures():
    rav = load_vehicle(RAV4)
    assert (rav.name, rav.wheelbase, rav.steering_ratio) == (RAV4, 2.65, 16.88)
    cam = CameraModel.from_vehicle(rav)
    assert np.array_equal(cam.K, [[910.0, 0.0, 582.0], [0.0, 910.0, 437.0], [0.0, 0.0, 1.0]])
    assert (cam.width, cam.height) == (1164, 874)
    assert cam.x == pytest.approx(1.6)  # the device about 1.6 m ahead of the rear axle
    assert rav.max_steer == pytest.approx(math.radians(32.6))
    assert rav != IONIQ_ELECTRIC_2020


@pytest.mark.parametrize("name", sorted(shipped_vehicles()))
def test_every_key_of_a_shipped_file_says_its_source(name):
    path = shipped_vehicles()[name]
    assert yaml.safe_load(path.read_text())["name"] == name == path.stem
    lines = [ln for ln in path.read_text().splitlines() if re.match(r"\s+\w+:\s*\S", ln)]
    assert len(lines) >= len(KEYS)
    for ln in lines:
        assert "#" in ln, f"{path.name}: no source beside {ln.strip()!r}"


def test_a_vehicle_is_found_by_name_or_path_and_an_unknown_one_is_refused(tmp_path):
    path = _write(tmp_path, _ioniq_data())
    assert resolve_vehicle(RAV4) == shipped_vehicles()[RAV4]
    assert load_vehicle(str(path)) == IONIQ_ELECTRIC_2020
    assert load_vehicle(path).source == str(path)
    with pytest.raises(VehicleFileError, match=r"'no-such-car': neither a shipped vehicle \(ioniq-electric-2020, "
                                               r"toyota-rav4-2017\) nor a vehicle file"):
        load_vehicle("no-such-car")


def _with(change):
    data = _ioniq_data()
    change(data)
    return data


@pytest.mark.parametrize("change, key, problem", [
    (lambda d: d["geometry"].pop("wheelbase_m"), "geometry.wheelbase_m", "missing"),
    (lambda d: d.pop("camera"), "camera", "missing"),
    (lambda d: d["camera"].pop("pitch_deg"), "camera.pitch_deg", r"missing \(or camera.pitch_rad\)"),
    (lambda d: d["geometry"].update(wheelbase=2.7), "geometry.wheelbase", "unknown key; valid keys here: wheelbase_m"),
    (lambda d: d.update(brakes={}), "brakes", "unknown key"),
    (lambda d: d["geometry"].update(wheelbase_m=0.0), "geometry.wheelbase_m", "must be finite and > 0, got 0.0"),
    (lambda d: d["geometry"].update(wheelbase_m=-2.7), "geometry.wheelbase_m", "must be finite and > 0"),
    (lambda d: d["steering"].update(steering_ratio=0), "steering.steering_ratio", "must be finite and > 0"),
    (lambda d: d["steering"].update(steering_ratio="14.7"), "steering.steering_ratio", "must be a number, got '14.7'"),
    (lambda d: d["mass"].update(mass_kg=True), "mass.mass_kg", "must be a number, got True"),
    (lambda d: d["mass"].update(mass_kg=float("nan")), "mass.mass_kg", "must be finite, got nan"),
    (lambda d: d["tyres"].update(cornering_rear_per_rad=float("inf")), "tyres.cornering_rear_per_rad",
     "must be finite, got inf"),
    (lambda d: d["steering"].update(max_steer_deg=35.0), "steering.max_steer_deg",
     "give one of steering.max_steer_deg and steering.max_steer_rad, not both"),
    (lambda d: d["steering"].update(max_steer_rad=1.7), "steering.max_steer_rad", "must be below 90 deg"),
    (lambda d: d["mass"].update(cg_to_front_m=3.0), "mass.cg_to_front_m",
     r"must be shorter than the wheelbase \(2.7 m\), got 3.0"),
    (lambda d: d["camera"].update(width_px=1640.0), "camera.width_px", "must be a whole number of pixels"),
    (lambda d: d["camera"].update(height_m=0.0), "camera.height_m", "must be finite and > 0"),
    (lambda d: d["camera"].update(pitch_deg=-95.0), "camera.pitch_deg", r"must be within \+-90 deg, got -95.0 deg$"),
    (lambda d: d["steering"].update(max_steer_rate_rad_s=-0.5), "steering.max_steer_rate_rad_s",
     "must be finite and > 0, got -0.5"),
    (lambda d: d["camera"].update(fx_px=820.0, fy_px=820.0), "camera.fx_px", "the focal length is camera.fx_px and"),
    (lambda d: d["camera"].pop("hfov_deg"), "camera.fx_px", "missing: give camera.fx_px and camera.fy_px"),
    (lambda d: d["camera"].update(hfov_deg=180.0), "camera.hfov_deg",
     "must be a field of view between 0 and 180 deg, got 180.0"),
    (lambda d: d.update(name=""), "name", "must be a non-empty string"),
    (lambda d: d.update(geometry=[2.7]), "geometry", "must be a mapping of its keys, got list"),
])
def test_a_bad_key_is_a_typed_error_naming_the_file_and_the_key(tmp_path, change, key, problem):
    path = _write(tmp_path, _with(change))
    with pytest.raises(VehicleFileError, match=rf"vehicle file {re.escape(str(path))}: {re.escape(key)}: {problem}"):
        load_vehicle(path)


def test_a_key_given_twice_or_text_that_is_no_vehicle_is_refused(tmp_path):
    text = shipped_vehicles()["ioniq-electric-2020"].read_text()
    twice = text.replace("  length_m: 4.47", "  length_m: 4.47\n  length_m: 5.0")
    with pytest.raises(VehicleFileError, match=r"car.yaml: not valid YAML \(.*key 'length_m' given twice"):
        parse_vehicle(twice, "car.yaml")
    with pytest.raises(VehicleFileError, match="car.yaml: must be a mapping of name, description, geometry"):
        parse_vehicle("- 1\n- 2\n", "car.yaml")
    with pytest.raises(VehicleFileError, match="car.yaml: not valid YAML"):
        parse_vehicle("name: [unclosed\n", "car.yaml")


def test_angles_in_degrees_or_radians_and_the_focal_length_from_the_field_of_view(tmp_path):
    data = _ioniq_data()
    data["steering"].pop("max_steer_rad")
    data["steering"]["max_steer_deg"] = 30.0
    data["camera"].pop("pitch_deg")
    data["camera"]["pitch_rad"] = 0.05
    data["camera"].pop("hfov_deg")
    data["camera"].update(fx_px=700.0, fy_px=710.0)
    v = load_vehicle(_write(tmp_path, data))
    assert v.max_steer == pytest.approx(math.radians(30.0)) and v.camera.pitch == 0.05
    assert (v.camera.fx, v.camera.fy) == (700.0, 710.0)
    data["camera"].pop("fx_px")
    data["camera"].pop("fy_px")
    data["camera"]["hfov_rad"] = math.pi / 3
    v = load_vehicle(_write(tmp_path, data))
    assert v.camera.fx == v.camera.fy == pytest.approx(820.0 / math.tan(math.pi / 6))
    assert v.camera.hfov == pytest.approx(math.pi / 3)


def test_vehicle_params_refuse_a_zero_steering_ratio_and_cross_process_boundaries():
    with pytest.raises(ValueError, match="steering_ratio must be finite and > 0"):
        VehicleParams(steering_ratio=0.0)
    rav = load_vehicle(RAV4)
    back = pickle.loads(pickle.dumps(rav))  # as a task's argument travels to a worker
    assert back == rav and back.source == rav.source


def test_a_bench_on_the_local_pool_drives_the_vehicle_it_is_given_and_says_so():
    from hybridtrack.runs.reference import run_bench

    rav = load_vehicle(RAV4)
    runs = run_bench(["straight"], ["reference", "pp-gps"], seed=0, workers=2, vehicle=rav)
    assert [r["vehicle"] for r in runs] == [RAV4, RAV4]
    default = run_bench(["straight"], ["pp-gps"], seed=0, workers=1)
    assert default[0]["vehicle"] == "ioniq-electric-2020"
    # another wheelbase and steering: another drive (pp-gps's steering is atan(2 L sin(alpha) / ld))
    assert runs[1]["rmse_steer_deg"] != default[0]["rmse_steer_deg"]


def test_a_fault_run_records_the_vehicle_and_its_replay_command_names_it():
    from hybridtrack.campaign.faults import replay_command

    rav = load_vehicle(RAV4)
    cmd = replay_command("shuttle", "hybrid", 5, "mid", None, "oracle", rav)
    assert cmd.endswith(f"--vehicle {rav.source}")
    assert "--vehicle" not in replay_command("shuttle", "hybrid", 5, "mid", None, "oracle", IONIQ_ELECTRIC_2020)


def test_the_vehicles_command_lists_the_shipped_cars():
    from typer.testing import CliRunner

    from hybridtrack.cli.main import app

    out = CliRunner().invoke(app, ["vehicles"], terminal_width=250)
    assert out.exit_code == 0, out.output
    for name in shipped_vehicles():
        assert name in out.output
    assert "16.88" in out.output and "1164 x 874 px, f 910.0/910.0 px" in out.output


def test_the_vehicle_reaches_rays_workers_and_they_drive_it_as_the_local_pool_does():
    pytest.importorskip("ray", reason="Ray is not installed (pip install 'hybridtrack[ray]')")
    from hybridtrack.campaign.faults import run_faults

    rav = load_vehicle(RAV4)
    timing = {"step_time_us_median", "perception_ms_median"}

    def runs(executor: str, vehicle) -> list[dict]:
        out = run_faults(["straight"], ["pp-gps"], runs=2, seed=3, executor=executor, workers=2, vehicle=vehicle)
        return [{k: v for k, v in r.items() if k not in timing} for r in out["runs"]]

    on_ray = runs("ray", rav)
    assert on_ray == runs("local", rav)
    assert [r["vehicle"] for r in on_ray] == [RAV4, RAV4] and all(rav.source in r["replay"] for r in on_ray)
    ioniq = runs("local", IONIQ_ELECTRIC_2020)
    assert [r["rms_cross_track_m"] for r in on_ray] != [r["rms_cross_track_m"] for r in ioniq]
