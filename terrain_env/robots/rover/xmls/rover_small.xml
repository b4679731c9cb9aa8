<!-- Small 4-wheel skid-steer robot like paper 001's (our own model): 0.6 kg, 65 mm wheels,
     wheelbase 0.12 m, track 0.14 m, top speed ~0.6 m/s (all four wheels driven).
     Wheels collide as spheres (cylinders jitter on heightfields) with condim 6 so the
     terrain's rolling and torsional friction act. Physics at 400 Hz. -->
<mujoco model="rover_small">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0025" integrator="implicitfast" magnetic="0 21.0 -43.0"/>
  <visual><global offwidth="640" offheight="480"/></visual>
  <default>
    <default class="wheel_col">
      <geom type="sphere" size="0.0325" condim="6" friction="0.9 0.005 0.001" mass="0.04"
            solref="0.012 1" rgba="0.1 0.1 0.1 1" group="3"/>
    </default>
    <default class="wheel_vis">
      <geom type="cylinder" size="0.0325 0.008" euler="1.5708 0 0" contype="0" conaffinity="0"
            mass="0" rgba="0.15 0.15 0.15 1" group="1"/>
    </default>
    <!-- Tyre vertical compliance (the Jackal model's, scaled by mass): with rigid wheels the
         stick-slip of skid-steer scrub shakes the chassis. -->
    <default class="tyre"><joint type="slide" axis="0 0 1" stiffness="180" damping="3.5"
                                 range="-0.01 0.01" armature="0.0005"/></default>
    <default class="wheel_joint"><joint type="hinge" axis="0 1 0" damping="0.0005" armature="0.0001"/></default>
    <!-- A soft velocity loop (kv 0.5 Nm s/rad): stiffer loops, or adding integral action,
         fight the skid-steer scrub when turning and chatter (measured: 6.8 m/s^2 RMS on
         concrete at kv 3, 0.95 at kv 0.5). -->
    <velocity kv="0.004" forcerange="-0.15 0.15" ctrlrange="-40 40"/>
  </default>
  <worldbody>
    <light pos="0 0 6" dir="0 0 -1" directional="true"/>
    <body name="chassis" pos="0 0 0.05">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="-0.8 -0.8 0.6" xyaxes="0.707 -0.707 0 0.35 0.35 0.87"/>
      <geom name="chassis" type="box" size="0.08 0.05 0.02" mass="0.44" rgba="0.85 0.7 0.1 1"/>
      <geom name="lid" type="box" size="0.06 0.04 0.005" pos="0 0 0.025" mass="0" rgba="0.2 0.2 0.2 1"/>
      <site name="imu" pos="0 0 0.02" size="0.005"/>
      <body name="wheel_FL" pos="0.06 0.07 -0.012">
        <joint name="tyre_FL" class="tyre"/>
        <joint name="wheel_FL" class="wheel_joint"/>
        <geom class="wheel_col" name="wheel_FL"/><geom class="wheel_vis"/>
      </body>
      <body name="wheel_FR" pos="0.06 -0.07 -0.012">
        <joint name="tyre_FR" class="tyre"/>
        <joint name="wheel_FR" class="wheel_joint"/>
        <geom class="wheel_col" name="wheel_FR"/><geom class="wheel_vis"/>
      </body>
      <body name="wheel_RL" pos="-0.06 0.07 -0.012">
        <joint name="tyre_RL" class="tyre"/>
        <joint name="wheel_RL" class="wheel_joint"/>
        <geom class="wheel_col" name="wheel_RL"/><geom class="wheel_vis"/>
      </body>
      <body name="wheel_RR" pos="-0.06 -0.07 -0.012">
        <joint name="tyre_RR" class="tyre"/>
        <joint name="wheel_RR" class="wheel_joint"/>
        <geom class="wheel_col" name="wheel_RR"/><geom class="wheel_vis"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="wheel_FL" joint="wheel_FL"/>
    <velocity name="wheel_FR" joint="wheel_FR"/>
    <velocity name="wheel_RL" joint="wheel_RL"/>
    <velocity name="wheel_RR" joint="wheel_RR"/>
  </actuator>
  <!-- Order matters: terrain_env.robots.rover maps these columns to stream channels. -->
  <sensor>
    <accelerometer name="acc" site="imu"/>
    <gyro name="gyro" site="imu"/>
    <magnetometer name="mag" site="imu"/>
    <framequat name="quat" objtype="site" objname="imu"/>
    <jointpos name="wheel_pos_FL" joint="wheel_FL"/>
    <jointpos name="wheel_pos_FR" joint="wheel_FR"/>
    <jointpos name="wheel_pos_RL" joint="wheel_RL"/>
    <jointpos name="wheel_pos_RR" joint="wheel_RR"/>
    <jointvel name="wheel_vel_FL" joint="wheel_FL"/>
    <jointvel name="wheel_vel_FR" joint="wheel_FR"/>
    <jointvel name="wheel_vel_RL" joint="wheel_RL"/>
    <jointvel name="wheel_vel_RR" joint="wheel_RR"/>
    <actuatorfrc name="torque_FL" actuator="wheel_FL"/>
    <actuatorfrc name="torque_FR" actuator="wheel_FR"/>
    <actuatorfrc name="torque_RL" actuator="wheel_RL"/>
    <actuatorfrc name="torque_RR" actuator="wheel_RR"/>
    <!-- ground truth, not part of the stream -->
    <framepos name="true_pos" objtype="site" objname="imu"/>
    <velocimeter name="true_vel" site="imu"/>
  </sensor>
</mujoco>
