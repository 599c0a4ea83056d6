# The flexible link tracking a 0.2 Hz, 0.3 rad sine at the tip (same link and gains as
# flexible_step.yaml).
system: flexible_link
name: flexible_tracking
duration: 10.0
link:
  hub_resolution: 1.0e-5   # rad per count (as in flexible_step.yaml)
  tip_resolution: 1.0e-5
reference:
  type: sine
  amplitude: 0.3           # rad
  frequency: 0.2           # Hz
control:
  kp: 10.0
  kd: 2.0
  hub_damping: 3.0
  margin: 0.3
  max_hub_damping: 10.0
