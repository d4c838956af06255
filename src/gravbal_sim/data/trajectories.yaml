# gravbal_sim trajectories: data, read by gravbal_sim/trajectory.py, sampled in closed form.
#
# space: joint      waypoints in rad; `move: T` is a rest-to-rest quintic of T seconds to the next
#                   q, `dwell: T` holds the posture. A `raster` is expanded into such waypoints.
# space: cartesian  the platform point in the robot base frame (m, z up); `line: [x, y, z]` goes
#                   to that point, `arc` turns about `centre` (normal, angle_deg) from the current
#                   point; each segment is rest-to-rest with the speed level's v and a (see
#                   speed_levels below). The simulator turns it into joint motion with the robot's
#                   inverse kinematics.
# Every trajectory ends where it starts, so a looping simulator never jumps.

# Baradat et al. 2008, Table 2: maximum platform acceleration a (m/s^2) and velocity v (m/s) of
# the three examined motions.
speed_levels:
  table2_slow:   {a: 0.10, v: 0.26}
  table2_medium: {a: 1.05, v: 0.79}
  table2_fast:   {a: 4.13, v: 1.57}

trajectories:
  # PUMA 560 pick-and-place cycle inside the default analysis region of data/puma560.yaml
  # (analysis_region: q2 in [-0.8, 0.2], q3 in [1.9, 2.9]; a test checks every sample stays in
  # it). Wrist centre (base frame, m), from the model:
  #   above pick  (-0.6, -0.6, 2.6): ( 0.711, -0.304,  0.082)
  #   pick        (-0.6,  0.0, 2.7): ( 0.609, -0.235, -0.383)
  #   above place ( 0.6, -0.6, 2.6): ( 0.541,  0.552,  0.082)
  #   place       ( 0.6,  0.0, 2.7): ( 0.440,  0.483, -0.383)
  # i.e. a 0.465 m vertical lift and a 1.2 rad swing of joint 1; 6.8 s per cycle.
  puma560_pick_and_place:
    robot: puma560
    space: joint
    description: "pick-and-place cycle: down, grip, up, swing, down, release, up, swing back"
    waypoints:
      - {q: [-0.6, -0.6, 2.6]}                # above pick
      - {q: [-0.6, 0.0, 2.7], move: 0.8}      # down to pick
      - {dwell: 0.3}                          # grip
      - {q: [-0.6, -0.6, 2.6], move: 0.8}     # up
      - {q: [0.6, -0.6, 2.6], move: 1.5}      # swing to above place
      - {q: [0.6, 0.0, 2.7], move: 0.8}       # down to place
      - {dwell: 0.3}                          # release
      - {q: [0.6, -0.6, 2.6], move: 0.8}      # up
      - {q: [-0.6, -0.6, 2.6], move: 1.5}     # swing back

  # PUMA 560 workspace raster: boustrophedon over q2 x q3 of the data file's analysis_region,
  # `rows` rows of constant q2 from lower to upper, each sweeping q3 end to end in `sweep`
  # seconds, `step` seconds between rows, from and back to q.
  puma560_workspace_raster:
    robot: puma560
    space: joint
    description: "raster over the analysis region (q2 rows, q3 sweeps), q1 = 0"
    raster:
      q: [0.0, -0.3, 2.4]           # start and end posture (the region's centre)
      axes: [1, 2]                  # joint indices: rows of axis 1 (q2), sweeps of axis 2 (q3)
      region: analysis_region
      rows: 6
      sweep: 1.2
      step: 0.4
      return: 1.0

  # Delta (Baradat 2008 Fig. 14): "a straight line with respect to Z axis and a circle in the
  # space". The figure's dimensions are not in the text; the path is the reconstruction in
  # gravbal_analysis/data/delta.yaml (`trajectory`: line_top, line_bottom, circle_centre; a test
  # keeps the two equal): 0.7 m down a vertical line above actuator 1, a stop, a full
  # horizontal circle of radius 0.3 m about the base axis through the line's lower end, and
  # (for looping) back up the line. Run at each of Table 2's speed levels.
  delta_fig14_line_circle:
    robot: delta
    space: cartesian
    description: "Baradat Fig. 14: line along z, horizontal circle, line back"
    speed_levels: [table2_slow, table2_medium, table2_fast]
    speed_level: table2_medium
    start: [0.3, 0.0, -0.65]
    segments:
      - {line: [0.3, 0.0, -1.35]}
      - {dwell: 0.2}
      - {arc: {centre: [0.0, 0.0, -1.35], normal: [0.0, 0.0, 1.0], angle_deg: 360.0}}
      - {dwell: 0.2}
      - {line: [0.3, 0.0, -0.65]}
      - {dwell: 0.2}

  # Delta (Baradat 2008 Table 8): the 800 mm straight line through the nine measured points,
  # from point 1 to point 9 and back, at each of Table 2's speed levels. The nine points (mm)
  # are kept here as data; a test checks they lie on the line.
  delta_table8_line:
    robot: delta
    space: cartesian
    description: "Baradat Table 8: 800 mm line, point 1 to point 9 and back"
    speed_levels: [table2_slow, table2_medium, table2_fast]
    speed_level: table2_medium
    table8_points_mm:
      - [400.0, 0.0, -900.0]
      - [325.5, 41.7, -949.9]
      - [249.9, 84.4, -1000.2]
      - [175.6, 127.5, -1050.0]
      - [100.3, 169.9, -1100.1]
      - [25.5, 212.4, -1149.8]
      - [-49.9, 255.4, -1199.7]
      - [-124.8, 298.3, -1249.6]
      - [-200.8, 340.7, -1299.8]
    start: [0.4, 0.0, -0.9]
    segments:
      - {line: [-0.2008, 0.3407, -1.2998]}
      - {dwell: 0.5}
      - {line: [0.4, 0.0, -0.9]}
      - {dwell: 0.5}
