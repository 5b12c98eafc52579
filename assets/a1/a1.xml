<!--
  Unitree A1 for dhim: written for this project. The physical values (masses, CoMs,
  inertias, joint axes, offsets, ranges, damping, armature, frictionloss, torque limit)
  are facts of the robot as published in the MuJoCo Menagerie A1 description (BSD-3-Clause,
  derived from Unitree's URDF); see README.md beside this file.

  Collision: primitives only, and no box can touch the terrain (mujoco-warp 4.0.0 box-hfield
  fake contacts): trunk = two capsules, legs = capsules, feet = spheres, hips = cylinders.
  The robot never collides with itself: robot geoms have contype 0 / conaffinity 1, the
  terrain has contype 1 / conaffinity 0, so only robot-terrain pairs pass the filter.
  Each collision geom carries a class (trunk, hip, thigh, calf, foot); dhim.sim chooses at
  build time which classes touch the terrain (see SimCfg.terrain_collision_classes).

  Actuation: one position actuator per joint = the joint PD law, evaluated at every physics
  step by MuJoCo: tau = kp (q* - q) - kd qdot, clipped to +-33.5 N m (forcerange).
  kp/kd here are placeholders; dhim.sim writes the configured gains at build time.
-->
<mujoco model="a1">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.005" cone="elliptic" impratio="100"/>

  <default>
    <default class="a1">
      <geom contype="0" conaffinity="1" friction="0.6" margin="0.001" rgba="0.25 0.25 0.28 1"/>
      <joint armature="0.01" frictionloss="0.2"/>
      <position kp="40" kv="1" forcerange="-33.5 33.5"/>
      <default class="abduction">
        <joint axis="1 0 0" range="-0.802851 0.802851" damping="1"/>
      </default>
      <default class="hip">
        <joint axis="0 1 0" range="-1.0472 4.18879" damping="2"/>
      </default>
      <default class="knee">
        <joint axis="0 1 0" range="-2.69653 -0.916298" damping="2"/>
      </default>
      <default class="trunk"><geom type="capsule" size="0.058"/></default>
      <default class="hipcol"><geom type="cylinder" size="0.04 0.04" rgba="0.6 0.6 0.62 1"/></default>
      <default class="thigh"><geom type="capsule" size="0.015"/></default>
      <default class="calf"><geom type="capsule" size="0.01"/></default>
      <default class="foot">
        <geom type="sphere" size="0.02" friction="0.8 0.02 0.01" condim="6" priority="1"
              solimp="0.015 1 0.031" rgba="0.1 0.1 0.1 1"/>
      </default>
      <default class="visual"><geom contype="0" conaffinity="0" group="2" density="0"/></default>
    </default>
  </default>

  <worldbody>
    <body name="trunk" pos="0 0 0.43" childclass="a1">
      <inertial mass="4.713" pos="0 0.0041 -0.0005"
                fullinertia="0.0158533 0.0377999 0.0456542 -3.66e-05 -6.11e-05 -2.75e-05"/>
      <freejoint name="root"/>
      <site name="imu" pos="0 0 0"/>
      <geom class="visual" type="box" size="0.125 0.04 0.057" rgba="0.85 0.85 0.87 1"/>
      <geom name="trunk_left" class="trunk" fromto="-0.067 0.04 0 0.067 0.04 0"/>
      <geom name="trunk_right" class="trunk" fromto="-0.067 -0.04 0 0.067 -0.04 0"/>

      <!-- front right -->
      <body name="FR_hip" pos="0.183 -0.047 0">
        <inertial mass="0.696" pos="-0.003311 -0.000635 3.1e-05"
                  quat="0.507528 0.506268 0.491507 0.494499" diaginertia="0.000807752 0.00055293 0.000468983"/>
        <joint name="FR_hip_joint" class="abduction"/>
        <geom name="FR_hip" class="hipcol" pos="0 -0.055 0" zaxis="0 1 0"/>
        <body name="FR_thigh" pos="0 -0.08505 0">
          <inertial mass="1.013" pos="-0.003237 0.022327 -0.027326"
                    quat="0.999125 -0.00256393 -0.0409531 -0.00806091" diaginertia="0.00555739 0.00513936 0.00133944"/>
          <joint name="FR_thigh_joint" class="hip"/>
          <geom name="FR_thigh_0" class="thigh" fromto="-0.02 0 0 -0.02 0 -0.16"/>
          <geom name="FR_thigh_1" class="thigh" fromto="0 0 0 -0.02 0 -0.1"/>
          <geom name="FR_thigh_2" class="thigh" fromto="-0.02 0 -0.16 0 0 -0.2"/>
          <body name="FR_calf" pos="0 0 -0.2">
            <inertial mass="0.226" pos="0.00472659 0 -0.131975"
                      quat="0.706886 0.017653 0.017653 0.706886" diaginertia="0.00340344 0.00339393 3.54834e-05"/>
            <joint name="FR_calf_joint" class="knee"/>
            <geom name="FR_calf_0" class="calf" fromto="0 0 0 0.02 0 -0.13"/>
            <geom name="FR_calf_1" class="calf" fromto="0.02 0 -0.13 0 0 -0.2"/>
            <geom name="FR_foot" class="foot" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>

      <!-- front left -->
      <body name="FL_hip" pos="0.183 0.047 0">
        <inertial mass="0.696" pos="-0.003311 0.000635 3.1e-05"
                  quat="0.494499 0.491507 0.506268 0.507528" diaginertia="0.000807752 0.00055293 0.000468983"/>
        <joint name="FL_hip_joint" class="abduction"/>
        <geom name="FL_hip" class="hipcol" pos="0 0.055 0" zaxis="0 1 0"/>
        <body name="FL_thigh" pos="0 0.08505 0">
          <inertial mass="1.013" pos="-0.003237 -0.022327 -0.027326"
                    quat="0.999125 0.00256393 -0.0409531 0.00806091" diaginertia="0.00555739 0.00513936 0.00133944"/>
          <joint name="FL_thigh_joint" class="hip"/>
          <geom name="FL_thigh_0" class="thigh" fromto="-0.02 0 0 -0.02 0 -0.16"/>
          <geom name="FL_thigh_1" class="thigh" fromto="0 0 0 -0.02 0 -0.1"/>
          <geom name="FL_thigh_2" class="thigh" fromto="-0.02 0 -0.16 0 0 -0.2"/>
          <body name="FL_calf" pos="0 0 -0.2">
            <inertial mass="0.226" pos="0.00472659 0 -0.131975"
                      quat="0.706886 0.017653 0.017653 0.706886" diaginertia="0.00340344 0.00339393 3.54834e-05"/>
            <joint name="FL_calf_joint" class="knee"/>
            <geom name="FL_calf_0" class="calf" fromto="0 0 0 0.02 0 -0.13"/>
            <geom name="FL_calf_1" class="calf" fromto="0.02 0 -0.13 0 0 -0.2"/>
            <geom name="FL_foot" class="foot" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>

      <!-- rear right -->
      <body name="RR_hip" pos="-0.183 -0.047 0">
        <inertial mass="0.696" pos="0.003311 -0.000635 3.1e-05"
                  quat="0.491507 0.494499 0.507528 0.506268" diaginertia="0.000807752 0.00055293 0.000468983"/>
        <joint name="RR_hip_joint" class="abduction"/>
        <geom name="RR_hip" class="hipcol" pos="0 -0.055 0" zaxis="0 1 0"/>
        <body name="RR_thigh" pos="0 -0.08505 0">
          <inertial mass="1.013" pos="-0.003237 0.022327 -0.027326"
                    quat="0.999125 -0.00256393 -0.0409531 -0.00806091" diaginertia="0.00555739 0.00513936 0.00133944"/>
          <joint name="RR_thigh_joint" class="hip"/>
          <geom name="RR_thigh_0" class="thigh" fromto="-0.02 0 0 -0.02 0 -0.16"/>
          <geom name="RR_thigh_1" class="thigh" fromto="0 0 0 -0.02 0 -0.1"/>
          <geom name="RR_thigh_2" class="thigh" fromto="-0.02 0 -0.16 0 0 -0.2"/>
          <body name="RR_calf" pos="0 0 -0.2">
            <inertial mass="0.226" pos="0.00472659 0 -0.131975"
                      quat="0.706886 0.017653 0.017653 0.706886" diaginertia="0.00340344 0.00339393 3.54834e-05"/>
            <joint name="RR_calf_joint" class="knee"/>
            <geom name="RR_calf_0" class="calf" fromto="0 0 0 0.02 0 -0.13"/>
            <geom name="RR_calf_1" class="calf" fromto="0.02 0 -0.13 0 0 -0.2"/>
            <geom name="RR_foot" class="foot" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>

      <!-- rear left -->
      <body name="RL_hip" pos="-0.183 0.047 0">
        <inertial mass="0.696" pos="0.003311 0.000635 3.1e-05"
                  quat="0.506268 0.507528 0.494499 0.491507" diaginertia="0.000807752 0.00055293 0.000468983"/>
        <joint name="RL_hip_joint" class="abduction"/>
        <geom name="RL_hip" class="hipcol" pos="0 0.055 0" zaxis="0 1 0"/>
        <body name="RL_thigh" pos="0 0.08505 0">
          <inertial mass="1.013" pos="-0.003237 -0.022327 -0.027326"
                    quat="0.999125 0.00256393 -0.0409531 0.00806091" diaginertia="0.00555739 0.00513936 0.00133944"/>
          <joint name="RL_thigh_joint" class="hip"/>
          <geom name="RL_thigh_0" class="thigh" fromto="-0.02 0 0 -0.02 0 -0.16"/>
          <geom name="RL_thigh_1" class="thigh" fromto="0 0 0 -0.02 0 -0.1"/>
          <geom name="RL_thigh_2" class="thigh" fromto="-0.02 0 -0.16 0 0 -0.2"/>
          <body name="RL_calf" pos="0 0 -0.2">
            <inertial mass="0.226" pos="0.00472659 0 -0.131975"
                      quat="0.706886 0.017653 0.017653 0.706886" diaginertia="0.00340344 0.00339393 3.54834e-05"/>
            <joint name="RL_calf_joint" class="knee"/>
            <geom name="RL_calf_0" class="calf" fromto="0 0 0 0.02 0 -0.13"/>
            <geom name="RL_calf_1" class="calf" fromto="0.02 0 -0.13 0 0 -0.2"/>
            <geom name="RL_foot" class="foot" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <keyframe>
    <!-- nominal stance q-bar (hips +-0.1, thighs 0.8 front / 1.0 rear, calves -1.5), front feet
         just touching flat ground at z = 0 (the rear feet sit 9 mm higher at this pose) -->
    <key name="stance"
         qpos="0 0 0.3024 1 0 0 0  -0.1 0.8 -1.5  0.1 0.8 -1.5  -0.1 1.0 -1.5  0.1 1.0 -1.5"
         ctrl="-0.1 0.8 -1.5  0.1 0.8 -1.5  -0.1 1.0 -1.5  0.1 1.0 -1.5"/>
  </keyframe>

  <actuator>
    <position class="a1" name="FR_hip" joint="FR_hip_joint"/>
    <position class="a1" name="FR_thigh" joint="FR_thigh_joint"/>
    <position class="a1" name="FR_calf" joint="FR_calf_joint"/>
    <position class="a1" name="FL_hip" joint="FL_hip_joint"/>
    <position class="a1" name="FL_thigh" joint="FL_thigh_joint"/>
    <position class="a1" name="FL_calf" joint="FL_calf_joint"/>
    <position class="a1" name="RR_hip" joint="RR_hip_joint"/>
    <position class="a1" name="RR_thigh" joint="RR_thigh_joint"/>
    <position class="a1" name="RR_calf" joint="RR_calf_joint"/>
    <position class="a1" name="RL_hip" joint="RL_hip_joint"/>
    <position class="a1" name="RL_thigh" joint="RL_thigh_joint"/>
    <position class="a1" name="RL_calf" joint="RL_calf_joint"/>
  </actuator>
</mujoco>
