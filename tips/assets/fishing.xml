<!--
  Robot fishing: a KUKA LBR iiwa 7 R800 reduced to its joints 2, 4 and 6 (the others held at zero),
  moving in the x-z plane, with a ball on a thread to be swung into a cup on a stand.

  Lengths (m) of the LBR iiwa 7 R800: base to joint 2 0.340, joint 2 to joint 4 0.400, joint 4 to
  joint 6 0.400, joint 6 to the flange 0.126 (KUKA's dimension drawing of the LBR iiwa 7 R800: flange
  1266 mm above the base with the arm upright; the same axis heights, 0.340 / 0.740 / 1.140 m, are in
  the Explicit robotics toolbox's iiwa7 model). Masses and centres of mass: that model's links
  2+3, 4+5 and 6+7 lumped per segment (the arm is gravity-compensated and position-controlled, so
  they matter little).

  Joint angles are 0 with the arm upright and positive toward +x; the limits are [0, 90] degrees.
  Each joint has a position servo (integrated-velocity actuator: its activation is the reference
  angle) and a velocity actuator fed the same reference velocity (feed-forward), so the joint
  follows a reference ramp without lag. The environment (tips/envs/fishing.py) turns a relative
  joint-angle command into that ramp.

  The thread is a spatial tendon from the flange to the ball's centre with its length limited to
  [0, 0.30] m: taut it holds the ball, slack it lets the ball lie in the cup. The ball moves in the
  x-z plane (slides x and z, rolling about y), as the real one did between the cup's side supports.
  Only the ball collides: with the floor, the cup, the supports and the stand. The thread and the arm
  do not collide with anything.

  Timestep 2 ms (implicitfast): the ball moves at most ~1 cm per step at the fastest impacts the arm can
  cause (~5 m/s), half its radius and half the cup bottom's thickness, so it cannot tunnel (the drop
  test in tests/test_fishing.py checks this at 6 m/s).
-->
<mujoco model="tips-fishing">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" gravity="0 0 -9.81"/>

  <visual>
    <global offwidth="640" offheight="480" azimuth="90" elevation="-8"/>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.35 0.35 0.35" specular="0 0 0"/>
  </visual>

  <default>
    <geom contype="0" conaffinity="0" density="0"/>
    <joint armature="1" damping="0"/>
    <default class="arm">
      <geom type="capsule" size="0.05" rgba="0.92 0.92 0.92 1"/>
    </default>
    <default class="solid">
      <geom contype="1" conaffinity="1" friction="0.5 0.02 0.002" solref="0.004 1" rgba="0.35 0.55 0.8 1"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.78" rgb2="0.74 0.74 0.7" width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
    <texture type="skybox" builtin="gradient" rgb1="0.95 0.95 0.95" rgb2="0.7 0.72 0.75" width="32" height="32"/>
  </asset>

  <worldbody>
    <light pos="0.5 -2 2.5" dir="0 0.6 -0.8" diffuse="0.5 0.5 0.5"/>
    <geom name="floor" class="solid" type="plane" size="2 1 0.05" material="floor"/>
    <camera name="side" pos="0.45 -2.1 0.62" xyaxes="1 0 0 0 0 1" fovy="40"/>

    <!-- the fixed base and the link to joint 2 -->
    <geom name="base" type="cylinder" size="0.09 0.17" pos="0 0 0.17" rgba="0.3 0.3 0.3 1"/>
    <body name="segment2" pos="0 0 0.34" gravcomp="1">
      <joint name="j2" type="hinge" axis="0 1 0" range="0 1.5707963"/>
      <inertial pos="0 0 0.160" mass="7.49" diaginertia="0.14 0.14 0.02"/>
      <geom class="arm" fromto="0 0 0 0 0 0.4"/>
      <body name="segment4" pos="0 0 0.4" gravcomp="1">
        <joint name="j4" type="hinge" axis="0 1 0" range="0 1.5707963"/>
        <inertial pos="0 0 0.138" mass="6.35" diaginertia="0.09 0.09 0.02"/>
        <geom class="arm" fromto="0 0 0 0 0 0.4" size="0.045"/>
        <body name="segment6" pos="0 0 0.4" gravcomp="1">
          <joint name="j6" type="hinge" axis="0 1 0" range="0 1.5707963"/>
          <inertial pos="0 0 0.028" mass="2.85" diaginertia="0.0083 0.0083 0.005"/>
          <geom class="arm" fromto="0 0 0 0 0 0.1" size="0.04"/>
          <geom type="cylinder" size="0.035 0.013" pos="0 0 0.113" rgba="0.3 0.3 0.3 1"/>
          <site name="flange" pos="0 0 0.126" size="0.01" rgba="0.2 0.2 0.2 1"/>
        </body>
      </body>
    </body>

    <!-- the ball: 2 cm radius, 20 g; its slide damping stands for air drag and the thread's friction -->
    <body name="ball" pos="0 0 0">
      <joint name="ball_x" type="slide" axis="1 0 0" damping="0.01" armature="0"/>
      <joint name="ball_z" type="slide" axis="0 0 1" damping="0.01" armature="0"/>
      <joint name="ball_roll" type="hinge" axis="0 1 0" damping="1e-5" armature="0"/>
      <geom name="ball" class="solid" type="sphere" size="0.02" mass="0.02" rgba="0.85 0.2 0.15 1"/>
      <site name="ball" size="0.004"/>
    </body>

    <!-- the cup on its stand at x = 0.78: 12 cm wide inside (inner half-width 0.06), inner bottom at z = 0.14, rim at 0.21;
         two side supports on the y sides reach 5 cm above the rim -->
    <body name="cup" pos="0.78 0 0">
      <geom name="stand" class="solid" type="box" size="0.065 0.065 0.06" pos="0 0 0.06" rgba="0.3 0.3 0.3 1"/>
      <geom name="cup_bottom" class="solid" type="box" size="0.065 0.065 0.01" pos="0 0 0.13"/>
      <geom name="cup_wall_back" class="solid" type="box" size="0.0025 0.065 0.035" pos="-0.0625 0 0.175"/>
      <geom name="cup_wall_front" class="solid" type="box" size="0.0025 0.065 0.035" pos="0.0625 0 0.175"/>
      <geom name="cup_wall_left" class="solid" type="box" size="0.065 0.0025 0.035" pos="0 0.0625 0.175"/>
      <geom name="cup_wall_right" class="solid" type="box" size="0.065 0.0025 0.035" pos="0 -0.0625 0.175"/>
      <geom name="support_left" class="solid" type="box" size="0.075 0.003 0.06" pos="0 0.0685 0.2" rgba="0.55 0.55 0.5 0.4"/>
      <geom name="support_right" class="solid" type="box" size="0.075 0.003 0.06" pos="0 -0.0685 0.2" rgba="0.55 0.55 0.5 0.4"/>
      <site name="cup_target" pos="0 0 0.16" size="0.005" rgba="0 0.6 0 1"/>
    </body>
  </worldbody>

  <tendon>
    <spatial name="thread" range="0 0.30" width="0.0015" rgba="0.15 0.15 0.15 1" solreflimit="0.004 1" solimplimit="0.99 0.999 0.001">
      <site site="flange"/>
      <site site="ball"/>
    </spatial>
  </tendon>

  <!-- gains for a ~60 rad/s servo on each joint's inertia with the arm stretched -->
  <actuator>
    <intvelocity name="servo_j2" joint="j2" kp="19400" actrange="0 1.5707963"/>
    <intvelocity name="servo_j4" joint="j4" kp="6600" actrange="0 1.5707963"/>
    <intvelocity name="servo_j6" joint="j6" kp="4000" actrange="0 1.5707963"/>
    <velocity name="feedforward_j2" joint="j2" kv="650"/>
    <velocity name="feedforward_j4" joint="j4" kv="220"/>
    <velocity name="feedforward_j6" joint="j6" kv="133"/>
  </actuator>
</mujoco>
