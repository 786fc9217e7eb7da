<!--
  Three-link crawling robot with telescopic links and switchable-friction supports
  (Vorochaeva & Savin, 2020). Planar chain O1-O2-O3-O4 moving on a horizontal plane.

  Each link i is two elements joined by a slide joint along the link ("element 4" is the outer
  tube carrying the linear drive, "element 5" the inner rod): l_i = l_i^0 + slide_i.
  Rotary drives at O2 and O3 turn about the vertical axis. The supports O1..O4 are the only
  geoms that touch the floor; their friction coefficient is switched at run time between
  f_max (support fixed) and f_min (support free) by crawler_env.physics.set_support_modes.
  Each link also carries two massless collision capsules (one per element, together spanning
  O_i to O_i+1 with the pads' radius) that touch the walls of a scene and nothing else.

  The root body (link_1) carries planar translation, vertical translation and yaw, so gravity
  loads the supports and friction, not a kinematic constraint, holds or releases them.

  Values here are exactly the defaults of crawler_env.params.RobotParams: this file, loaded
  as it is, is the robot that RobotParams() builds (tests/test_model.py compiles both and
  compares every array of the compiled models). crawler_env.builder rewrites lengths, limits,
  masses, gains and friction from another RobotParams via MjSpec. See README.md in this
  folder for where each number comes from.
-->
<mujoco model="telescopic_crawler">
  <compiler angle="radian" autolimits="true"/>

  <!-- PGS, not the default Newton: with 4 point contacts and 13 dofs it gives the same demo
       maneuver, support holding and sliding (the no-slip pass decides those) in 1/1.35 of
       Newton's closed-loop time; warm start off made it 6 % faster still. Measured by
       scripts/solver_choice.py; see models/README.md. -->
  <option timestep="0.002" integrator="implicitfast" solver="PGS" cone="elliptic"
    impratio="10" noslip_iterations="1">
    <flag warmstart="disable"/>
  </option>

  <default>
    <default class="crawler">
      <geom contype="0" conaffinity="0" group="2" density="0"/>
      <default class="telescope">
        <joint type="slide" axis="1 0 0" armature="0.02" damping="1.0" limited="true"
          solreflimit="0.004 1" solimplimit="0.95 0.99 0.001"/>
        <position kp="400" kv="30" forcerange="-20 20"/>
      </default>
      <default class="rotary">
        <joint type="hinge" axis="0 0 1" armature="0.0002" damping="0.005" range="-3.05 3.05"/>
        <position kp="10" kv="0.8" forcerange="-2 2" ctrlrange="-3.05 3.05"/>
      </default>
      <default class="element_outer">
        <geom type="capsule" size="0.008" rgba="0.25 0.32 0.42 1"/>
      </default>
      <default class="element_inner">
        <geom type="capsule" size="0.005" rgba="0.78 0.80 0.84 1"/>
      </default>
      <default class="support">
        <!-- Collision pad: priority 1 so that the support's own friction, not the floor's, is
             the contact coefficient (MuJoCo otherwise takes the element-wise max). -->
        <geom type="sphere" size="0.01" contype="1" conaffinity="0" group="3" priority="1"
          condim="3" friction="0.6 0 0" solref="0.004 1" solimp="0.95 0.99 0.001"
          rgba="0.2 0.2 0.2 0.5"/>
      </default>
      <default class="pad">
        <!-- The pad drive of eq. (2) presses the active pad onto the floor through a stiff
             spring: equal springs on a chain with no roll/pitch freedom share the weight
             equally among the supports in contact, which makes the normal loads well defined. -->
        <joint type="slide" axis="0 0 1" stiffness="3000" damping="40" range="-0.004 0.004"
          springref="0"/>
      </default>
      <default class="link_collision">
        <!-- The link's footprint for the walls of a scene (models/scenes): contype 2 meets a
             wall's conaffinity 2; the floor (conaffinity 1), the supports and the other links
             (conaffinity 0) are never touched. Massless, so the robot's dynamics are those
             of the visual elements. -->
        <geom type="capsule" size="0.01" contype="2" conaffinity="0" group="3" condim="3"
          friction="0.3 0 0" rgba="0.95 0.6 0.1 0.4"/>
      </default>
      <default class="support_visual">
        <!-- A disc above the tubes in the support's mode colour (red f_max, blue f_min),
             massless and contact-free: what shows the mode at a glance. -->
        <geom type="cylinder" size="0.025 0.002" rgba="0.85 0.15 0.1 1"/>
      </default>
      <site size="0.004" rgba="1 1 0 1" group="4"/>
    </default>
  </default>

  <custom>
    <!-- Read by crawler_env.physics (pure functions of the model): the two friction
         coefficients of eq. (2) and the nominal link lengths l_i^0. -->
    <numeric name="f_max" data="0.6"/>
    <numeric name="f_min" data="0.1"/>
    <numeric name="l0_m" data="0.2 0.2 0.2"/>
  </custom>

  <worldbody>
    <body name="link_1" pos="0 0 0.01" childclass="crawler">
      <!-- Follows the robot's centre of mass from above and behind: camera_id=0 renders the
           whole robot at every length and pose of the default scale. -->
      <camera name="track" mode="trackcom" pos="0.3 -0.6 0.8" xyaxes="1 0 0 0 0.8 0.6"/>
      <joint name="root_x" type="slide" axis="1 0 0" limited="false" damping="0"/>
      <joint name="root_y" type="slide" axis="0 1 0" limited="false" damping="0"/>
      <joint name="root_z" type="slide" axis="0 0 1" limited="false" damping="0"/>
      <joint name="root_yaw" type="hinge" axis="0 0 1" limited="false" damping="0"/>
      <site name="O1"/>
      <body name="pad_O1">
        <joint name="pad_O1" class="pad"/>
        <geom name="support_O1" class="support" mass="0.05"/>
      </body>
      <geom name="support_O1_visual" class="support_visual" pos="0 0 0.016"/>
      <geom name="link_1_element_4" class="element_outer" fromto="0.01 0 0.006 0.11 0 0.006"
        mass="0.2"/>
      <geom name="link_1_collision_4" class="link_collision" fromto="0 0 0.006 0.11 0 0.006"/>
      <body name="link_1_element_5">
        <joint name="slide_1" class="telescope" range="-0.05 0.05"/>
        <geom name="link_1_element_5" class="element_inner" fromto="0.05 0 0.006 0.19 0 0.006"
          mass="0.1"/>
        <geom name="link_1_collision_5" class="link_collision" fromto="0.05 0 0.006 0.2 0 0.006"/>
        <body name="link_2" pos="0.2 0 0">
          <joint name="hinge_2" class="rotary"/>
          <site name="O2"/>
          <body name="pad_O2">
            <joint name="pad_O2" class="pad"/>
            <geom name="support_O2" class="support" mass="0.05"/>
          </body>
          <geom name="support_O2_visual" class="support_visual" pos="0 0 0.016"/>
          <geom name="link_2_element_4" class="element_outer" fromto="0.01 0 0.006 0.11 0 0.006"
            mass="0.2"/>
          <geom name="link_2_collision_4" class="link_collision" fromto="0 0 0.006 0.11 0 0.006"/>
          <body name="link_2_element_5">
            <joint name="slide_2" class="telescope" range="-0.05 0.05"/>
            <geom name="link_2_element_5" class="element_inner"
              fromto="0.05 0 0.006 0.19 0 0.006" mass="0.1"/>
            <geom name="link_2_collision_5" class="link_collision"
              fromto="0.05 0 0.006 0.2 0 0.006"/>
            <body name="link_3" pos="0.2 0 0">
              <joint name="hinge_3" class="rotary"/>
              <site name="O3"/>
              <body name="pad_O3">
                <joint name="pad_O3" class="pad"/>
                <geom name="support_O3" class="support" mass="0.05"/>
              </body>
              <geom name="support_O3_visual" class="support_visual" pos="0 0 0.016"/>
              <geom name="link_3_element_4" class="element_outer"
                fromto="0.01 0 0.006 0.11 0 0.006" mass="0.2"/>
              <geom name="link_3_collision_4" class="link_collision"
                fromto="0 0 0.006 0.11 0 0.006"/>
              <body name="link_3_element_5">
                <joint name="slide_3" class="telescope" range="-0.05 0.05"/>
                <geom name="link_3_element_5" class="element_inner"
                  fromto="0.05 0 0.006 0.19 0 0.006" mass="0.1"/>
                <geom name="link_3_collision_5" class="link_collision"
                  fromto="0.05 0 0.006 0.2 0 0.006"/>
                <site name="O4" pos="0.2 0 0"/>
                <body name="pad_O4" pos="0.2 0 0">
                  <joint name="pad_O4" class="pad"/>
                  <geom name="support_O4" class="support" mass="0.05"/>
                </body>
                <geom name="support_O4_visual" class="support_visual" pos="0.2 0 0.016"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="drive_l1" class="telescope" joint="slide_1" ctrlrange="-0.05 0.05"/>
    <position name="drive_l2" class="telescope" joint="slide_2" ctrlrange="-0.05 0.05"/>
    <position name="drive_l3" class="telescope" joint="slide_3" ctrlrange="-0.05 0.05"/>
    <position name="drive_O2" class="rotary" joint="hinge_2"/>
    <position name="drive_O3" class="rotary" joint="hinge_3"/>
  </actuator>

  <keyframe>
    <!-- Straight chain along +x, all links at l^0, resting on the four supports. -->
    <key name="home" qpos="0 0 0 0 0 0 0 0 0 0 0 0 0" ctrl="0 0 0 0 0"/>
  </keyframe>
</mujoco>
