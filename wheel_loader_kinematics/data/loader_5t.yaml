# Built-in 5-tonne-class wheel loader front end (Z-bar linkage), hinge-point description.
# Rationale: the package README, section "The built-in 5-t loader"; every number below is a
# design choice of the 5-t (ZL50) class, verified by `wheel-loader-kinematics report loader_5t`.
#
# Machine frame (REP 103): x forward, z up, linkage in the x-z plane, metres.
# Origin: on the ground, directly below the front axle centre.
# Layout pose = dig position: lift arm at its dig angle (-31 deg), bucket floor flat on the
# ground (heel and tip at z = 0).
name: loader_5t
description: 5-tonne-class wheel loader, Z-bar linkage, 3 m3 bucket
length_unit: m
ground_z: 0.0
front_x: 0.80          # front tyre face (1.6 m tyres on the front axle), reference of dump reach
carry_height: 0.75     # bucket pivot O5 height in the carry position
relief_pressure: 18.0e+6  # main relief valve, Pa
lift_arms: 2           # two lift arms in parallel: pins A and O5 are pairs
bellcranks: 1          # one bellcrank and link between the arms (Z-bar)
hinge_points:
  A: [-0.600, 2.000]   # lift-arm pivot on the front frame
  B: [-1.100, 0.550]   # lift-cylinder base on the front frame
  D: [-0.178, 1.779]   # bucket-cylinder base on the front frame
  C: [-0.060, 1.442]   # lift-cylinder rod pin on the lift arm
  F: [1.070, 1.086]    # bellcrank pivot on the lift arm (O4)
  O5: [1.972, 0.455]   # bucket pivot on the lift arm
  E: [1.344, 1.943]    # bucket-cylinder rod pin on the bellcrank (upper arm)
  G: [1.404, 0.250]    # link pin on the bellcrank (lower arm)
  H: [1.632, 0.750]    # link pin on the bucket
  T: [3.252, 0.000]    # cutting-edge tip
  heel: [2.072, 0.000] # rear end of the bucket floor
lift_cylinder:         # two cylinders in parallel, one on each lift arm
  min_length: 1.340
  max_length: 2.190
  bore: 0.160
  rod: 0.080
  count: 2
bucket_cylinder:       # one cylinder between the lift arms
  min_length: 1.450
  max_length: 1.850
  bore: 0.180
  rod: 0.090
  count: 1
bucket:
  capacity: 3.0        # heaped, m3 (ISO 7546), nominal
  width: 2.80
  rated_load: 5000.0   # kg (ISO 14397-1 rated operating load)
  mass: 1500.0         # empty bucket, kg
  load_point: [2.414, 0.437]   # load centre at the layout (centroid of the struck section)
  mass_point: [2.250, 0.400]   # bucket centre of mass at the layout
  outline:             # bucket section at the layout, tip first, for drawings and capacity
    - [3.252, 0.000]
    - [2.072, 0.000]
    - [1.960, 0.130]
    - [1.900, 0.400]
    - [1.920, 0.750]
    - [2.020, 1.000]
    - [2.300, 1.120]
