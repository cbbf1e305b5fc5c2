# 2017 Toyota RAV4 (fourth generation, XA40): the car of comma2k19's example segment
# (../shared/data/comma2k19, dongle b0c9d2329ad1606b). Units are in the key names
# (hybridtrack/vehicle/files.py); every value's source beside it. "estimate" marks a value no
# publication gives. openpilot = commaai/openpilot, selfdrive/car/toyota/interface.py (CAR.RAV4)
# and selfdrive/car/__init__.py (its scaling of unknown values from a Honda Civic).
name: toyota-rav4-2017
description: 2017 Toyota RAV4 with a comma EON on the windscreen (comma2k19)
geometry:
  wheelbase_m: 2.65            # openpilot (Toyota's figure: 2.66 m)
  length_m: 4.57               # Toyota's launch figure for the fourth generation (4570 mm); the 2016 facelift's bumpers add a few cm: estimate
  width_m: 1.845               # Toyota's launch figure (1845 mm)
  front_overhang_m: 0.93       # half the 1.91 m the two overhangs add to the wheelbase, a little less in front: estimate
steering:
  steering_ratio: 16.88        # openpilot ("14.5 is spec end-to-end"; 16.88 is the ratio its model fits on the road)
  max_steer_deg: 32.6          # from the 36.7 ft (11.19 m) kerb-to-kerb turning circle and the 1.56 m track: atan(L / (sqrt(R^2 - L^2) - t/2)); 2.68 turns lock to lock at 14.5 give 33.3 deg: estimate
  max_steer_rate_rad_s: 0.50   # road wheel; the Ioniq's EPS figure: estimate
  lag_s: 0.08                  # EPS position loop; the Ioniq's figure: estimate
  dead_time_s: 0.05            # with the lag about openpilot's 0.12 s steerActuatorDelay for Toyotas: estimate
mounts:                        # from the front bumper / above the ground: the u-blox receiver and the IMU are in the EON, with the camera
  gnss_from_bumper_m: 1.98     # the EON (see camera.from_bumper_m): estimate
  gnss_height_m: 1.22          # the EON (see camera.height_m): estimate
  imu_from_bumper_m: 1.98      # the EON: estimate
  imu_height_m: 1.22           # the EON: estimate
mass:
  mass_kg: 1791.6              # openpilot: 3650 lb (between the RAV4 and the RAV4 hybrid) + 136 kg of cargo and driver
  cg_to_front_m: 1.166         # openpilot: 0.44 x wheelbase (its figure for Toyotas)
  yaw_inertia_kg_m2: 2951.0    # openpilot's scaling: 2500 kg m^2 x (m / 1462 kg) x (L / 2.70 m)^2: estimate
  cg_height_m: 0.65            # a compact SUV: estimate
tyres:                         # CommonRoad single-track form: cornering stiffness per unit axle load
  friction: 1.0                # dry asphalt
  cornering_front_per_rad: 12.35  # openpilot's scaling with tire_stiffness_factor 0.5533: 121600 N/rad over the 9842 N front axle load: estimate
  cornering_rear_per_rad: 19.53   # the same: 151034 N/rad over 7733 N: estimate
longitudinal:
  max_accel_m_s2: 3.0          # drive and brake limit of the models (as the Ioniq's)
  max_speed_m_s: 45.0          # the models' limit (as the Ioniq's)
camera:                        # the EON's road camera, as comma2k19 gives it
  width_px: 1164               # comma2k19 camera_intrinsics.txt (the video's size)
  height_px: 874               # comma2k19 camera_intrinsics.txt
  fx_px: 910.0                 # comma2k19 camera_intrinsics.txt (openpilot's eon_focal_length)
  fy_px: 910.0                 # comma2k19 camera_intrinsics.txt
  cx_px: 582.0                 # comma2k19 camera_intrinsics.txt
  cy_px: 437.0                 # comma2k19 camera_intrinsics.txt
  from_bumper_m: 1.98          # the EON about 1.6 m ahead of the rear axle (comma2k19 README; estimate): 2.65 + 0.93 - 1.6
  height_m: 1.22               # openpilot's height of a comma device above the road (common/transformations/model.py, model_height), the same for every car; not measured on this one: estimate
  left_m: 0.0                  # behind the mirror, on the centre line: estimate
  pitch_deg: 3.2               # from preview.png: its three painted lines meet at (595.0, 385.9) px, pitch = atan((437 - 385.9) / 910) (lanes/horizon.py): estimate
