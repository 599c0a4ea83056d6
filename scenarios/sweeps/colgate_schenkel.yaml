# Theory check (Colgate & Schenkel 1994/97): a ZOH spring-damper K + B(1 - z^-1)/T on a device
# with viscous damping b is passive iff b > K T / 2 + |B|. The linear case: ideal encoders, no
# Coulomb friction, no saturation, no PC. b = 9 N s/m (models/excalibur.xml), T = 1 ms, so the
# boundary is K = 2 (9 - |B|) / 1e-3: 18 kN/m at B = 0.
name: colgate_schenkel
base: ../device_spring.yaml
set:
  encoder.resolution: 0.0
  device.frictionloss: 0.0
  device.force_limit: 10000.0
  passivity.max_damping: null
duration: 2.0
tolerance: 1.0e-6        # J
axes:
  - key: environment.stiffness
    linspace: [2000.0, 34000.0, 17]
  - key: environment.damping
    linspace: [-6.0, 6.0, 7]
variants: [none]
