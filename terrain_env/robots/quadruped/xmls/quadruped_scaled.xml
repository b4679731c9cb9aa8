<mujoco model="quadruped_scaled">
  <!-- 12-DoF quadruped of JueYing Lite2 size (paper 002): 0.54 x 0.315 m, 0.355 m standing,
       17.14 kg. Scale 1.2. Order FL FR RL RR x
       (hip abduction, thigh, calf). Thigh/calf angle > 0 swings the foot backward. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0025" integrator="implicitfast"/>
  <default>
    <default class="big_robot">
      <joint damping="0.05" armature="0.01" frictionloss="0.02"/>
      <position kp="138.240" kv="4.1472"/>
      <default class="big_abduction">
        <joint axis="1 0 0" range="-0.6 0.6"/>
        <position ctrlrange="-0.6 0.6" forcerange="-41.472 41.472"/>
      </default>
      <default class="big_thigh">
        <joint axis="0 1 0" range="-1.2 2.6"/>
        <position ctrlrange="-1.2 2.6" forcerange="-51.840 51.840"/>
      </default>
      <default class="big_calf">
        <joint axis="0 1 0" range="-2.6 -0.5"/>
        <position ctrlrange="-2.6 -0.5" forcerange="-62.208 62.208"/>
      </default>
      <default class="big_visual">
        <geom contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
      </default>
      <default class="big_collision">
        <geom contype="1" conaffinity="0" group="1" rgba="0.55 0.57 0.62 1"/>
      </default>
      <default class="big_foot">
        <geom type="sphere" contype="1" conaffinity="0" condim="3" friction="0.9 0.01 0.001"
              priority="0" group="1" rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
  </default>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>
  <worldbody>
    <light name="big_sun" directional="true" pos="0 0 5" dir="0.3 0.2 -1" diffuse="0.6 0.6 0.6"/>
    <body name="big_trunk" pos="0 0 0.3720" childclass="big_robot">
      <freejoint name="big_root"/>
      <inertial pos="0 0 0" mass="9.6768" diaginertia="0.049269 0.267992 0.294119"/>
      <geom name="big_trunk_geom" class="big_collision" type="box" size="0.2820 0.1080 0.0600"/>
      <site name="big_imu" pos="0 0 0" size="0.01" group="4"/>
      <body name="big_FL_hip" pos="0.2220 0.0660 0">
        <inertial pos="0 0.0240 0" mass="0.6912" diaginertia="0.000995 0.001244 0.000995"/>
        <joint name="big_FL_hip_joint" class="big_abduction"/>
        <geom class="big_visual" type="cylinder" size="0.0480 0.0360" quat="0.7071 0.7071 0 0"/>
        <body name="big_FL_thigh" pos="0 0.0900 0">
          <inertial pos="0 0 -0.0480" mass="0.9504" diaginertia="0.005225 0.005225 0.000746"/>
          <joint name="big_FL_thigh_joint" class="big_thigh"/>
          <geom class="big_collision" type="capsule" size="0.0216" fromto="0 0 -0.0360 0 0 -0.2040"/>
          <body name="big_FL_calf" pos="0 0 -0.2400">
            <inertial pos="0 0 -0.1200" mass="0.2246" diaginertia="0.001120 0.001120 0.000075"/>
            <joint name="big_FL_calf_joint" class="big_calf"/>
            <geom class="big_collision" type="capsule" size="0.0144" fromto="0 0 -0.0360 0 0 -0.1920"/>
            <geom name="big_FL_foot" class="big_foot" pos="0 0 -0.2400" size="0.0240"/>
            <site name="big_FL_foot_site" pos="0 0 -0.2400" size="0.0288" group="4" rgba="1 0 0 0.3"/>
          </body>
        </body>
      </body>
      <body name="big_FR_hip" pos="0.2220 -0.0660 0">
        <inertial pos="0 -0.0240 0" mass="0.6912" diaginertia="0.000995 0.001244 0.000995"/>
        <joint name="big_FR_hip_joint" class="big_abduction"/>
        <geom class="big_visual" type="cylinder" size="0.0480 0.0360" quat="0.7071 0.7071 0 0"/>
        <body name="big_FR_thigh" pos="0 -0.0900 0">
          <inertial pos="0 0 -0.0480" mass="0.9504" diaginertia="0.005225 0.005225 0.000746"/>
          <joint name="big_FR_thigh_joint" class="big_thigh"/>
          <geom class="big_collision" type="capsule" size="0.0216" fromto="0 0 -0.0360 0 0 -0.2040"/>
          <body name="big_FR_calf" pos="0 0 -0.2400">
            <inertial pos="0 0 -0.1200" mass="0.2246" diaginertia="0.001120 0.001120 0.000075"/>
            <joint name="big_FR_calf_joint" class="big_calf"/>
            <geom class="big_collision" type="capsule" size="0.0144" fromto="0 0 -0.0360 0 0 -0.1920"/>
            <geom name="big_FR_foot" class="big_foot" pos="0 0 -0.2400" size="0.0240"/>
            <site name="big_FR_foot_site" pos="0 0 -0.2400" size="0.0288" group="4" rgba="1 0 0 0.3"/>
          </body>
        </body>
      </body>
      <body name="big_RL_hip" pos="-0.2220 0.0660 0">
        <inertial pos="0 0.0240 0" mass="0.6912" diaginertia="0.000995 0.001244 0.000995"/>
        <joint name="big_RL_hip_joint" class="big_abduction"/>
        <geom class="big_visual" type="cylinder" size="0.0480 0.0360" quat="0.7071 0.7071 0 0"/>
        <body name="big_RL_thigh" pos="0 0.0900 0">
          <inertial pos="0 0 -0.0480" mass="0.9504" diaginertia="0.005225 0.005225 0.000746"/>
          <joint name="big_RL_thigh_joint" class="big_thigh"/>
          <geom class="big_collision" type="capsule" size="0.0216" fromto="0 0 -0.0360 0 0 -0.2040"/>
          <body name="big_RL_calf" pos="0 0 -0.2400">
            <inertial pos="0 0 -0.1200" mass="0.2246" diaginertia="0.001120 0.001120 0.000075"/>
            <joint name="big_RL_calf_joint" class="big_calf"/>
            <geom class="big_collision" type="capsule" size="0.0144" fromto="0 0 -0.0360 0 0 -0.1920"/>
            <geom name="big_RL_foot" class="big_foot" pos="0 0 -0.2400" size="0.0240"/>
            <site name="big_RL_foot_site" pos="0 0 -0.2400" size="0.0288" group="4" rgba="1 0 0 0.3"/>
          </body>
        </body>
      </body>
      <body name="big_RR_hip" pos="-0.2220 -0.0660 0">
        <inertial pos="0 -0.0240 0" mass="0.6912" diaginertia="0.000995 0.001244 0.000995"/>
        <joint name="big_RR_hip_joint" class="big_abduction"/>
        <geom class="big_visual" type="cylinder" size="0.0480 0.0360" quat="0.7071 0.7071 0 0"/>
        <body name="big_RR_thigh" pos="0 -0.0900 0">
          <inertial pos="0 0 -0.0480" mass="0.9504" diaginertia="0.005225 0.005225 0.000746"/>
          <joint name="big_RR_thigh_joint" class="big_thigh"/>
          <geom class="big_collision" type="capsule" size="0.0216" fromto="0 0 -0.0360 0 0 -0.2040"/>
          <body name="big_RR_calf" pos="0 0 -0.2400">
            <inertial pos="0 0 -0.1200" mass="0.2246" diaginertia="0.001120 0.001120 0.000075"/>
            <joint name="big_RR_calf_joint" class="big_calf"/>
            <geom class="big_collision" type="capsule" size="0.0144" fromto="0 0 -0.0360 0 0 -0.1920"/>
            <geom name="big_RR_foot" class="big_foot" pos="0 0 -0.2400" size="0.0240"/>
            <site name="big_RR_foot_site" pos="0 0 -0.2400" size="0.0288" group="4" rgba="1 0 0 0.3"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="big_FL_hip_motor" joint="big_FL_hip_joint" class="big_abduction"/>
    <position name="big_FL_thigh_motor" joint="big_FL_thigh_joint" class="big_thigh"/>
    <position name="big_FL_calf_motor" joint="big_FL_calf_joint" class="big_calf"/>
    <position name="big_FR_hip_motor" joint="big_FR_hip_joint" class="big_abduction"/>
    <position name="big_FR_thigh_motor" joint="big_FR_thigh_joint" class="big_thigh"/>
    <position name="big_FR_calf_motor" joint="big_FR_calf_joint" class="big_calf"/>
    <position name="big_RL_hip_motor" joint="big_RL_hip_joint" class="big_abduction"/>
    <position name="big_RL_thigh_motor" joint="big_RL_thigh_joint" class="big_thigh"/>
    <position name="big_RL_calf_motor" joint="big_RL_calf_joint" class="big_calf"/>
    <position name="big_RR_hip_motor" joint="big_RR_hip_joint" class="big_abduction"/>
    <position name="big_RR_thigh_motor" joint="big_RR_thigh_joint" class="big_thigh"/>
    <position name="big_RR_calf_motor" joint="big_RR_calf_joint" class="big_calf"/>
  </actuator>
  <sensor>
    <accelerometer name="big_acc" site="big_imu"/>
    <gyro name="big_gyro" site="big_imu"/>
    <framequat name="big_quat" objtype="site" objname="big_imu"/>
    <jointpos name="big_joint_pos_FL_hip" joint="big_FL_hip_joint"/>
    <jointpos name="big_joint_pos_FL_thigh" joint="big_FL_thigh_joint"/>
    <jointpos name="big_joint_pos_FL_calf" joint="big_FL_calf_joint"/>
    <jointpos name="big_joint_pos_FR_hip" joint="big_FR_hip_joint"/>
    <jointpos name="big_joint_pos_FR_thigh" joint="big_FR_thigh_joint"/>
    <jointpos name="big_joint_pos_FR_calf" joint="big_FR_calf_joint"/>
    <jointpos name="big_joint_pos_RL_hip" joint="big_RL_hip_joint"/>
    <jointpos name="big_joint_pos_RL_thigh" joint="big_RL_thigh_joint"/>
    <jointpos name="big_joint_pos_RL_calf" joint="big_RL_calf_joint"/>
    <jointpos name="big_joint_pos_RR_hip" joint="big_RR_hip_joint"/>
    <jointpos name="big_joint_pos_RR_thigh" joint="big_RR_thigh_joint"/>
    <jointpos name="big_joint_pos_RR_calf" joint="big_RR_calf_joint"/>
    <jointvel name="big_joint_vel_FL_hip" joint="big_FL_hip_joint"/>
    <jointvel name="big_joint_vel_FL_thigh" joint="big_FL_thigh_joint"/>
    <jointvel name="big_joint_vel_FL_calf" joint="big_FL_calf_joint"/>
    <jointvel name="big_joint_vel_FR_hip" joint="big_FR_hip_joint"/>
    <jointvel name="big_joint_vel_FR_thigh" joint="big_FR_thigh_joint"/>
    <jointvel name="big_joint_vel_FR_calf" joint="big_FR_calf_joint"/>
    <jointvel name="big_joint_vel_RL_hip" joint="big_RL_hip_joint"/>
    <jointvel name="big_joint_vel_RL_thigh" joint="big_RL_thigh_joint"/>
    <jointvel name="big_joint_vel_RL_calf" joint="big_RL_calf_joint"/>
    <jointvel name="big_joint_vel_RR_hip" joint="big_RR_hip_joint"/>
    <jointvel name="big_joint_vel_RR_thigh" joint="big_RR_thigh_joint"/>
    <jointvel name="big_joint_vel_RR_calf" joint="big_RR_calf_joint"/>
    <actuatorfrc name="big_joint_torque_FL_hip" actuator="big_FL_hip_motor"/>
    <actuatorfrc name="big_joint_torque_FL_thigh" actuator="big_FL_thigh_motor"/>
    <actuatorfrc name="big_joint_torque_FL_calf" actuator="big_FL_calf_motor"/>
    <actuatorfrc name="big_joint_torque_FR_hip" actuator="big_FR_hip_motor"/>
    <actuatorfrc name="big_joint_torque_FR_thigh" actuator="big_FR_thigh_motor"/>
    <actuatorfrc name="big_joint_torque_FR_calf" actuator="big_FR_calf_motor"/>
    <actuatorfrc name="big_joint_torque_RL_hip" actuator="big_RL_hip_motor"/>
    <actuatorfrc name="big_joint_torque_RL_thigh" actuator="big_RL_thigh_motor"/>
    <actuatorfrc name="big_joint_torque_RL_calf" actuator="big_RL_calf_motor"/>
    <actuatorfrc name="big_joint_torque_RR_hip" actuator="big_RR_hip_motor"/>
    <actuatorfrc name="big_joint_torque_RR_thigh" actuator="big_RR_thigh_motor"/>
    <actuatorfrc name="big_joint_torque_RR_calf" actuator="big_RR_calf_motor"/>
    <touch name="big_foot_force_FL" site="big_FL_foot_site"/>
    <touch name="big_foot_force_FR" site="big_FR_foot_site"/>
    <touch name="big_foot_force_RL" site="big_RL_foot_site"/>
    <touch name="big_foot_force_RR" site="big_RR_foot_site"/>
  </sensor>
</mujoco>
