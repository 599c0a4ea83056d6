# A bilateral virtual spring-damper held in the hand: the sampled spring of Colgate & Schenkel's
# condition b > K T/2 + |B|. With the device's 9 N s/m and T = 1 ms the spring is passive up to
# K = 18 kN/m with B = 0; this one (60 kN/m) is not, and the observers show it.
name: excalibur_spring_probe
duration: 1.0
environment:
  type: spring
  stiffness: 60000.0     # N/m
  damping: 0.0           # N s/m
  anchor: [0.0, 0.0, 0.0]
initial:
  position: [0.0, 0.0, 0.002]
  velocity: [0.0, 0.0, 0.0]
hand:
  # Fu & Cavusoglu baseline-range grasp; the set-point holds the handle 2 mm from the anchor.
  grasp_stiffness: 500.0
  grasp_damping: 1.5
  mass: 0.2
  arm_stiffness: 200.0
  arm_damping: 10.0
  setpoint:
    - [0.0, 0.0, 0.0, 0.002]
