<mujoco model="quadruped">
  <!-- 12-DoF quadruped of JueYing Lite2 size (paper 002): 0.54 x 0.315 m, 0.355 m standing,
       9.92 kg. Scale 1.0. Order FL FR RL RR x
       (hip abduction, thigh, calf). Thigh/calf angle > 0 swings the foot backward. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0025" integrator="implicitfast"/>
  <default>
    <default class="robot">
      <joint damping="0.05" armature="0.01" frictionloss="0.02"/>
      <position kp="80.000" kv="2.0000"/>
      <default class="abduction">
        <joint axis="1 0 0" range="-0.6 0.6"/>
        <position ctrlrange="-0.6 0.6" forcerange="-20.000 20.000"/>
      </default>
      <default class="thigh">
        <joint axis="0 1 0" range="-1.2 2.6"/>
        <position ctrlrange="-1.2 2.6" forcerange="-25.000 25.000"/>
      </default>
      <default class="calf">
        <joint axis="0 1 0" range="-2.6 -0.5"/>
        <position ctrlrange="-2.6 -0.5" forcerange="-30.000 30.000"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
      </default>
      <default class="collision">
        <geom contype="1" conaffinity="0" group="1" rgba="0.55 0.57 0.62 1"/>
      </default>
      <default class="foot">
        <geom type="sphere" contype="1" conaffinity="0" condim="3" friction="0.9 0.01 0.001"
              priority="0" group="1" rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
  </default>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 5" dir="0.3 0.2 -1" diffuse="0.6 0.6 0.6"/>
    <body name="trunk" pos="0 0 0.3100" childclass="robot">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="5.6000" diaginertia="0.019800 0.107700 0.118200"/>
      <geom name="trunk_geom" class="collision" type="box" size="0.2350 0.0900 0.0500"/>
      <site name="imu" pos="0 0 0" size="0.01" group="4"/>
      <body name="FL_hip" pos="0.1850 0.0550 0">
        <inertial pos="0 0.0200 0" mass="0.4000" diaginertia="0.000400 0.000500 0.000400"/>
        <joint name="FL_hip_joint" class="abduction"/>
        <geom class="visual" type="cylinder" size="0.0400 0.0300" quat="0.7071 0.7071 0 0"/>
        <body name="FL_thigh" pos="0 0.0750 0">
          <inertial pos="0 0 -0.0400" mass="0.5500" diaginertia="0.002100 0.002100 0.000300"/>
          <joint name="FL_thigh_joint" class="thigh"/>
          <geom class="collision" type="capsule" size="0.0180" fromto="0 0 -0.0300 0 0 -0.1700"/>
          <body name="FL_calf" pos="0 0 -0.2000">
            <inertial pos="0 0 -0.1000" mass="0.1300" diaginertia="0.000450 0.000450 0.000030"/>
            <joint name="FL_calf_joint" class="calf"/>
            <geom class="collision" type="capsule" size="0.0120" fromto="0 0 -0.0300 0 0 -0.1600"/>
            <geom name="FL_foot" class="foot" pos="0 0 -0.2000" size="0.0200"/>
            <site name="FL_foot_site" pos="0 0 -0.2000" size="0.0240" group="4" rgba="1 0 0 0.3"/>
          </body>
        </body>
      </body>
      <body name="FR_hip" pos="0.1850 -0.0550 0">
        <inertial pos="0 -0.0200 0" mass="0.4000" diaginertia="0.000400 0.000500 0.000400"/>
        <joint name="FR_hip_joint" class="abduction"/>
        <geom class="visual" type="cylinder" size="0.0400 0.0300" quat="0.7071 0.7071 0 0"/>
        <body name="FR_thigh" pos="0 -0.0750 0">
          <inertial pos="0 0 -0.0400" mass="0.5500" diaginertia="0.002100 0.002100 0.000300"/>
          <joint name="FR_thigh_joint" class="thigh"/>
          <geom class="collision" type="capsule" size="0.0180" fromto="0 0 -0.0300 0 0 -0.1700"/>
          <body name="FR_calf" pos="0 0 -0.2000">
            <inertial pos="0 0 -0.1000" mass="0.1300" diaginertia="0.000450 0.000450 0.000030"/>
            <joint name="FR_calf_joint" class="calf"/>
            <geom class="collision" type="capsule" size="0.0120" fromto="0 0 -0.0300 0 0 -0.1600"/>
            <geom name="FR_foot" class="foot" pos="0 0 -0.2000" size="0.0200"/>
            <site name="FR_foot_site" pos="0 0 -0.2000" size="0.0240" group="4" rgba="1 0 0 0.3"/>
          </body>
        </body>
      </body>
      <body name="RL_hip" pos="-0.1850 0.0550 0">
        <inertial pos="0 0.0200 0" mass="0.4000" diaginertia="0.000400 0.000500 0.000400"/>
        <joint name="RL_hip_joint" class="abduction"/>
        <geom class="visual" type="cylinder" size="0.0400 0.0300" quat="0.7071 0.7071 0 0"/>
        <body name="RL_thigh" pos="0 0.0750 0">
          <inertial pos="0 0 -0.0400" mass="0.5500" diaginertia="0.002100 0.002100 0.000300"/>
          <joint name="RL_thigh_joint" class="thigh"/>
          <geom class="collision" type="capsule" size="0.0180" fromto="0 0 -0.0300 0 0 -0.1700"/>
          <body name="RL_calf" pos="0 0 -0.2000">
            <inertial pos="0 0 -0.1000" mass="0.1300" diaginertia="0.000450 0.000450 0.000030"/>
            <joint name="RL_calf_joint" class="calf"/>
            <geom class="collision" type="capsule" size="0.0120" fromto="0 0 -0.0300 0 0 -0.1600"/>
            <geom name="RL_foot" class="foot" pos="0 0 -0.2000" size="0.0200"/>
            <site name="RL_foot_site" pos="0 0 -0.2000" size="0.0240" group="4" rgba="1 0 0 0.3"/>
          </body>
        </body>
      </body>
      <body name="RR_hip" pos="-0.1850 -0.0550 0">
        <inertial pos="0 -0.0200 0" mass="0.4000" diaginertia="0.000400 0.000500 0.000400"/>
        <joint name="RR_hip_joint" class="abduction"/>
        <geom class="visual" type="cylinder" size="0.0400 0.0300" quat="0.7071 0.7071 0 0"/>
        <body name="RR_thigh" pos="0 -0.0750 0">
          <inertial pos="0 0 -0.0400" mass="0.5500" diaginertia="0.002100 0.002100 0.000300"/>
          <joint name="RR_thigh_joint" class="thigh"/>
          <geom class="collision" type="capsule" size="0.0180" fromto="0 0 -0.0300 0 0 -0.1700"/>
          <body name="RR_calf" pos="0 0 -0.2000">
            <inertial pos="0 0 -0.1000" mass="0.1300" diaginertia="0.000450 0.000450 0.000030"/>
            <joint name="RR_calf_joint" class="calf"/>
            <geom class="collision" type="capsule" size="0.0120" fromto="0 0 -0.0300 0 0 -0.1600"/>
            <geom name="RR_foot" class="foot" pos="0 0 -0.2000" size="0.0200"/>
            <site name="RR_foot_site" pos="0 0 -0.2000" size="0.0240" group="4" rgba="1 0 0 0.3"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="FL_hip_motor" joint="FL_hip_joint" class="abduction"/>
    <position name="FL_thigh_motor" joint="FL_thigh_joint" class="thigh"/>
    <position name="FL_calf_motor" joint="FL_calf_joint" class="calf"/>
    <position name="FR_hip_motor" joint="FR_hip_joint" class="abduction"/>
    <position name="FR_thigh_motor" joint="FR_thigh_joint" class="thigh"/>
    <position name="FR_calf_motor" joint="FR_calf_joint" class="calf"/>
    <position name="RL_hip_motor" joint="RL_hip_joint" class="abduction"/>
    <position name="RL_thigh_motor" joint="RL_thigh_joint" class="thigh"/>
    <position name="RL_calf_motor" joint="RL_calf_joint" class="calf"/>
    <position name="RR_hip_motor" joint="RR_hip_joint" class="abduction"/>
    <position name="RR_thigh_motor" joint="RR_thigh_joint" class="thigh"/>
    <position name="RR_calf_motor" joint="RR_calf_joint" class="calf"/>
  </actuator>
  <sensor>
    <accelerometer name="acc" site="imu"/>
    <gyro name="gyro" site="imu"/>
    <framequat name="quat" objtype="site" objname="imu"/>
    <jointpos name="joint_pos_FL_hip" joint="FL_hip_joint"/>
    <jointpos name="joint_pos_FL_thigh" joint="FL_thigh_joint"/>
    <jointpos name="joint_pos_FL_calf" joint="FL_calf_joint"/>
    <jointpos name="joint_pos_FR_hip" joint="FR_hip_joint"/>
    <jointpos name="joint_pos_FR_thigh" joint="FR_thigh_joint"/>
    <jointpos name="joint_pos_FR_calf" joint="FR_calf_joint"/>
    <jointpos name="joint_pos_RL_hip" joint="RL_hip_joint"/>
    <jointpos name="joint_pos_RL_thigh" joint="RL_thigh_joint"/>
    <jointpos name="joint_pos_RL_calf" joint="RL_calf_joint"/>
    <jointpos name="joint_pos_RR_hip" joint="RR_hip_joint"/>
    <jointpos name="joint_pos_RR_thigh" joint="RR_thigh_joint"/>
    <jointpos name="joint_pos_RR_calf" joint="RR_calf_joint"/>
    <jointvel name="joint_vel_FL_hip" joint="FL_hip_joint"/>
    <jointvel name="joint_vel_FL_thigh" joint="FL_thigh_joint"/>
    <jointvel name="joint_vel_FL_calf" joint="FL_calf_joint"/>
    <jointvel name="joint_vel_FR_hip" joint="FR_hip_joint"/>
    <jointvel name="joint_vel_FR_thigh" joint="FR_thigh_joint"/>
    <jointvel name="joint_vel_FR_calf" joint="FR_calf_joint"/>
    <jointvel name="joint_vel_RL_hip" joint="RL_hip_joint"/>
    <jointvel name="joint_vel_RL_thigh" joint="RL_thigh_joint"/>
    <jointvel name="joint_vel_RL_calf" joint="RL_calf_joint"/>
    <jointvel name="joint_vel_RR_hip" joint="RR_hip_joint"/>
    <jointvel name="joint_vel_RR_thigh" joint="RR_thigh_joint"/>
    <jointvel name="joint_vel_RR_calf" joint="RR_calf_joint"/>
    <actuatorfrc name="joint_torque_FL_hip" actuator="FL_hip_motor"/>
    <actuatorfrc name="joint_torque_FL_thigh" actuator="FL_thigh_motor"/>
    <actuatorfrc name="joint_torque_FL_calf" actuator="FL_calf_motor"/>
    <actuatorfrc name="joint_torque_FR_hip" actuator="FR_hip_motor"/>
    <actuatorfrc name="joint_torque_FR_thigh" actuator="FR_thigh_motor"/>
    <actuatorfrc name="joint_torque_FR_calf" actuator="FR_calf_motor"/>
    <actuatorfrc name="joint_torque_RL_hip" actuator="RL_hip_motor"/>
    <actuatorfrc name="joint_torque_RL_thigh" actuator="RL_thigh_motor"/>
    <actuatorfrc name="joint_torque_RL_calf" actuator="RL_calf_motor"/>
    <actuatorfrc name="joint_torque_RR_hip" actuator="RR_hip_motor"/>
    <actuatorfrc name="joint_torque_RR_thigh" actuator="RR_thigh_motor"/>
    <actuatorfrc name="joint_torque_RR_calf" actuator="RR_calf_motor"/>
    <touch name="foot_force_FL" site="FL_foot_site"/>
    <touch name="foot_force_FR" site="FR_foot_site"/>
    <touch name="foot_force_RL" site="RL_foot_site"/>
    <touch name="foot_force_RR" site="RR_foot_site"/>
  </sensor>
</mujoco>
