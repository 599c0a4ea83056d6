# The 120 kN/m wall hit by the bare device (no hand): the handle is thrown at the wall at
# 0.2 m/s and nothing holds it. With no PC a ZOH spring returns more energy than it took.
name: excalibur_wall_no_hand
duration: 0.5
hand:
  enabled: false
initial:
  position: [0.0, 0.0, 0.003]
  velocity: [0.0, 0.0, -0.2]
environment:
  type: wall
  stiffness: 120000.0
