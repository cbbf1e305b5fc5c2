# Hyundai Ioniq Electric 2020: the paper's car and hybridtrack's default vehicle (SPEC section 2).
# Units are in the key names (hybridtrack/vehicle/files.py); every value's source beside it.
# "estimate" marks a value no publication gives.
name: ioniq-electric-2020
description: Hyundai Ioniq Electric 2020, the car of the paper (Seo et al., DGIST)
geometry:
  wheelbase_m: 2.70            # Hyundai data sheet (SPEC section 2)
  length_m: 4.47               # Hyundai data sheet
  width_m: 1.82                # Hyundai data sheet
  front_overhang_m: 0.90       # bumper to front axle, SPEC section 2 ("about 0.9 m")
steering:
  steering_ratio: 14.7         # the authors' scaling: 525 deg steering wheel <-> 35.75 deg road wheel
  max_steer_rad: 0.624         # road-wheel angle limit, SPEC section 2 (35.75 deg)
  max_steer_rate_rad_s: 0.50   # road wheel; estimate for the EPS motor (~420 deg/s at the steering wheel)
  lag_s: 0.08                  # first-order lag of the EPS position loop; estimate
  dead_time_s: 0.05            # CAN + EPS dead time; estimate
mounts:                        # from the front bumper / above the ground, paper Fig. 3
  gnss_from_bumper_m: 0.825    # GNSS antenna, paper Fig. 3
  gnss_height_m: 0.93          # paper Fig. 3
  imu_from_bumper_m: 3.78      # IMU, paper Fig. 3
  imu_height_m: 0.80           # paper Fig. 3
mass:
  mass_kg: 1650.0              # 1527 kg kerb (Hyundai) + driver and equipment; estimate
  cg_to_front_m: 1.13          # about 58 % of the weight on the front axle; estimate
  yaw_inertia_kg_m2: 2900.0    # ~ m lf lr; estimate
  cg_height_m: 0.55            # estimate
tyres:                         # CommonRoad single-track form: cornering stiffness per unit axle load
  friction: 1.0                # dry asphalt
  cornering_front_per_rad: 15.0  # estimate, softer than the rear (understeer)
  cornering_rear_per_rad: 20.0   # estimate
longitudinal:
  max_accel_m_s2: 3.0          # drive and brake limit of the models
  max_speed_m_s: 45.0          # the models' limit
camera:                        # Logitech Brio class (SPEC section 3), images in CULane geometry
  width_px: 1640               # CULane's image width (SPEC section 3)
  height_px: 590               # CULane's image height
  hfov_deg: 90.0               # the Brio's field of view (paper Table 1): fx = fy = 820 px
  cx_px: 819.5                 # the image centre, (1640 - 1) / 2 (no calibration published)
  cy_px: 294.5                 # (590 - 1) / 2
  from_bumper_m: 2.13          # paper Fig. 3
  height_m: 1.55               # paper Fig. 3
  left_m: 0.0                  # on the car's centre line (paper Fig. 3 shows no offset)
  pitch_deg: 2.0               # optical axis below the horizon; estimate
