# The device alone on a bilateral virtual spring-damper (no hand), the setting of Colgate &
# Schenkel's passivity condition b > K T/2 + |B|. The handle starts at the anchor moving at
# 5 cm/s along z, so the VE stores no energy at t = 0 (E(0) = 0).
name: device_spring
duration: 2.0
hand:
  enabled: false
initial:
  position: [0.0, 0.0, 0.0]
  velocity: [0.0, 0.0, 0.05]
environment:
  type: spring
  stiffness: 10000.0
  damping: 0.0
  anchor: [0.0, 0.0, 0.0]
