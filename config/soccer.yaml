# Soccer world parameters (fuzzy_irl_ros.envs.soccer.SoccerConfig).
# SI units (m, s, kg, rad). Load with SoccerConfig.from_yaml('config/soccer.yaml').
# Field x in [-L/2, L/2], y in [-W/2, W/2]; the goal mouth is in the +x end wall.
soccer:
  field_length: 2.2  # x extent (m); goal is in the +x end wall
  field_width: 1.8  # y extent (m)
  goal_width: 0.5  # goal mouth opening (m)
  goal_depth: 0.18  # goal box depth behind the goal line (m)
  wall_elasticity: 0.6
  wall_friction: 0.4
  robot_size: 0.18  # square side (m)
  robot_mass: 1.5  # kg
  wheel_base: 0.15  # distance between wheels (m)
  max_wheel_speed: 1.0  # |wheel rim speed| limit (m/s)
  drive_wheel_speed: 0.5  # wheel speed for forward/backward actions
  turn_wheel_speed: 0.2  # wheel speed (opposite signs) for rotations
  max_accel: 4.0  # forward acceleration limit (m/s^2)
  max_ang_accel: 60.0  # yaw acceleration limit (rad/s^2)
  lateral_friction: 0.8  # tyre friction coefficient for skid removal
  robot_elasticity: 0.3
  robot_friction: 0.5
  ball_radius: 0.0215  # m (golf ball)
  ball_mass: 0.046  # kg
  ball_elasticity: 0.7
  ball_friction: 0.3
  ball_damping: 0.6  # exponential velocity decay rate (1/s)
  ball_rolling_decel: 0.15  # constant rolling-friction deceleration (m/s^2)
  dt: 0.01  # physics step (s)
  substeps: 10  # physics steps per control step (control period = dt*substeps)
  solver_iterations: 10
  collision_slop: 0.0005  # allowed shape overlap (m); pymunk's default 0.1 is pixel-scale
  max_steps: 400  # truncation cap (control steps)
  corner_margin: 0.07  # ball within this of two walls at a corner = lodged
  n_angle_bins: 18
  n_distance_bins: 10
  distance_max: 1.5  # nominal upper edge of the last distance bin (distances beyond also land in it); null = field diagonal
  start_margin: 0.2  # robot centre kept this far from the walls
  ball_start_x: [-0.7, 0.7]
  ball_start_y: [-0.6, 0.6]
  min_start_separation: 0.3  # robot-ball centre distance at start
