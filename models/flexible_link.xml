<!--
  A horizontal single-link flexible arm (the benchmark of Ryu, Kwon & Hannaford 2004; values
  inside the typical ranges of REFERENCE.md, all ASSUMED, none from the paper):

    beam: uniform aluminium strip, L = 1 m, rho A = 0.5 kg/m, EI = 3 N m^2 (a strip
          111 mm tall and 1.67 mm thick: E = 70 GPa, rho = 2700 kg/m^3), bending in the
          horizontal plane; structural damping ratio 0.01 on the first mode (assumed);
    hub:  motor rotor + hub inertia 0.05 kg m^2 about the vertical axis, torque limit +-5 N m;
    sensors (the sampled side reads both at 1 kHz): a hub encoder and a tip sensor giving the
          tip's angle seen from the hub (resolutions in the scenario).

  DISCRETISATION ("hinged rigid segments", N = 10, l = L/N = 0.1 m): a half segment (l/2) is
  welded to the hub, then N hinges at (i + 1/2) l, i = 0..N-1, each with stiffness k = EI/l =
  30 N m/rad; the last segment is l/2 long. Placing the springs at mid-points of a uniform
  split is the rectangle rule for the beam's strain energy; with a full segment at the root
  instead, the beam is about 1/N too soft (-9% on the first mode at N = 10). Each segment is a
  thin rod: mass rho A l, inertia m l^2/12 about its centre.
  Hinge damping c = 2 zeta k / omega_1 = 0.0696669 N m s (stiffness-proportional, zeta on mode 1;
  omega_1 = 1.8751^2 sqrt(EI/(rho A L^4)) = 8.61241 rad/s).
  The values below are derived from the <custom> numerics; tests/test_flexible.py checks that
  they agree, and the plant re-derives them when a scenario overrides a numeric.

  Gravity is off: it acts along the hinge axes and does no work in the horizontal plane.
  Contact is off. Integrator implicitfast (the hinge dampers implicit). Units SI.
-->
<mujoco model="flexible_link">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="1e-4" integrator="implicitfast" gravity="0 0 0">
    <flag contact="disable"/>
  </option>

  <custom>
    <numeric name="beam_length" data="1"/>
    <numeric name="beam_EI" data="3"/>
    <numeric name="beam_rhoA" data="0.5"/>
    <numeric name="beam_segments" data="10"/>
    <numeric name="beam_damping_ratio" data="0.01"/>
    <numeric name="hub_inertia" data="0.05"/>
  </custom>

  <default>
    <geom contype="0" conaffinity="0" rgba="0.75 0.77 0.80 1"/>
    <default class="bend">
      <joint type="hinge" axis="0 0 1" stiffness="30" damping="0.0696669"/>
    </default>
    <default class="strip">
      <geom rgba="0.78 0.80 0.83 1"/>
    </default>
  </default>

  <worldbody>
    <light pos="0.5 -1 1.5" dir="-0.3 0.6 -1"/>
    <geom name="base" type="cylinder" pos="0 0 -0.08" size="0.06 0.02" rgba="0.3 0.3 0.32 1"/>
    <body name="hub">
      <joint name="hub" type="hinge" axis="0 0 1"/>
      <!-- Motor rotor + hub: 0.05 kg m^2 about z (assumed). -->
      <inertial pos="0 0 0" mass="1.0" diaginertia="0.05 0.05 0.05"/>
      <geom name="hub" type="cylinder" size="0.04 0.05" rgba="0.2 0.45 0.75 1" mass="0"/>
      <!-- The half segment welded to the hub: rho A l/2 = 0.025 kg. -->
      <body name="root">
        <inertial pos="0.025 0 0" mass="0.025" diaginertia="1e-7 5.20833e-06 5.20833e-06"/>
        <geom type="box" pos="0.025 0 0" size="0.025 0.00083 0.055" class="strip"/>
      <body name="seg1" pos="0.05 0 0">
        <joint name="bend1" class="bend"/>
        <inertial pos="0.05 0 0" mass="0.05" diaginertia="1e-7 4.16667e-05 4.16667e-05"/>
        <geom type="box" pos="0.05 0 0" size="0.05 0.00083 0.055" class="strip"/>
        <body name="seg2" pos="0.1 0 0">
          <joint name="bend2" class="bend"/>
          <inertial pos="0.05 0 0" mass="0.05" diaginertia="1e-7 4.16667e-05 4.16667e-05"/>
          <geom type="box" pos="0.05 0 0" size="0.05 0.00083 0.055" class="strip"/>
          <body name="seg3" pos="0.1 0 0">
            <joint name="bend3" class="bend"/>
            <inertial pos="0.05 0 0" mass="0.05" diaginertia="1e-7 4.16667e-05 4.16667e-05"/>
            <geom type="box" pos="0.05 0 0" size="0.05 0.00083 0.055" class="strip"/>
            <body name="seg4" pos="0.1 0 0">
              <joint name="bend4" class="bend"/>
              <inertial pos="0.05 0 0" mass="0.05" diaginertia="1e-7 4.16667e-05 4.16667e-05"/>
              <geom type="box" pos="0.05 0 0" size="0.05 0.00083 0.055" class="strip"/>
              <body name="seg5" pos="0.1 0 0">
                <joint name="bend5" class="bend"/>
                <inertial pos="0.05 0 0" mass="0.05" diaginertia="1e-7 4.16667e-05 4.16667e-05"/>
                <geom type="box" pos="0.05 0 0" size="0.05 0.00083 0.055" class="strip"/>
                <body name="seg6" pos="0.1 0 0">
                  <joint name="bend6" class="bend"/>
                  <inertial pos="0.05 0 0" mass="0.05" diaginertia="1e-7 4.16667e-05 4.16667e-05"/>
                  <geom type="box" pos="0.05 0 0" size="0.05 0.00083 0.055" class="strip"/>
                  <body name="seg7" pos="0.1 0 0">
                    <joint name="bend7" class="bend"/>
                    <inertial pos="0.05 0 0" mass="0.05" diaginertia="1e-7 4.16667e-05 4.16667e-05"/>
                    <geom type="box" pos="0.05 0 0" size="0.05 0.00083 0.055" class="strip"/>
                    <body name="seg8" pos="0.1 0 0">
                      <joint name="bend8" class="bend"/>
                      <inertial pos="0.05 0 0" mass="0.05" diaginertia="1e-7 4.16667e-05 4.16667e-05"/>
                      <geom type="box" pos="0.05 0 0" size="0.05 0.00083 0.055" class="strip"/>
                      <body name="seg9" pos="0.1 0 0">
                        <joint name="bend9" class="bend"/>
                        <inertial pos="0.05 0 0" mass="0.05" diaginertia="1e-7 4.16667e-05 4.16667e-05"/>
                        <geom type="box" pos="0.05 0 0" size="0.05 0.00083 0.055" class="strip"/>
                        <body name="seg10" pos="0.1 0 0">
                          <joint name="bend10" class="bend"/>
                          <inertial pos="0.025 0 0" mass="0.025" diaginertia="1e-7 5.20833e-06 5.20833e-06"/>
                          <geom type="box" pos="0.025 0 0" size="0.025 0.00083 0.055" class="strip"/>
                          <site name="tip" pos="0.05 0 0" size="0.01"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Hub motor: torque = ctrl [N m], limit +-5 N m (assumed). -->
    <motor name="hub" joint="hub" ctrlrange="-5 5"/>
  </actuator>
</mujoco>
