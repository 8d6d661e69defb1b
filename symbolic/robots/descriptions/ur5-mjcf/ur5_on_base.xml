<!--
  ur5_on_base.xml: a UR5 arm on a planar mobile base (x, y, yaw in one body).

  Made by make_ur5_on_base.py (next to this file) with MuJoCo 4.1.0 from
  example-robot-data 6.0.0's ur_description/urdf/ur5_robot.urdf (BSD; see README.md and
  LICENSE here):
  * by script: the URDF's <visual>/<collision> removed (meshes not shipped),
    <compiler fusestatic="false" discardvisual="true"/> added, converted by MuJoCo's URDF
    importer (MjModel.from_xml_string + mj_saveLastXML, 6 significant digits);
  * added by hand (the arm moved under "base" in the XML tree, the rest through MjSpec):
    the UR's massless frame body "base" renamed "ur_base"; damping 0.5 and armature 0.01
    on the arm joints; site "tool" 2 cm out of tool0's flange; body "base" with slide
    base_x, slide base_y, hinge base_yaw (as Menagerie's TidyBot), 60 kg inertial,
    cylinder footprint r = 0.3 m, arm root base_link at 0 0 0.4;
    gravity 0 0 -9.81; motors on the base joints.
-->
<mujoco model="ur5_on_base">
  <compiler angle="radian"/>

  <option gravity="0 0 -9.81"/>

  <worldbody>
    <body name="base">
      <inertial pos="0 0 0.2" mass="60" diaginertia="2.5 2.5 1.35"/>
      <joint name="base_x" type="slide" axis="1 0 0"/>
      <joint name="base_y" type="slide" axis="0 1 0"/>
      <joint name="base_yaw"/>
      <geom name="footprint" size="0.3 0.15" pos="0 0 0.15" type="cylinder"/>
      <body name="base_link" pos="0 0 0.4">
        <inertial pos="0 0 0" quat="0.5 0.5 -0.5 0.5" mass="4" diaginertia="0.0072 0.00443333 0.00443333"/>
        <body name="shoulder_link" pos="0 0 0.089159">
          <inertial pos="0 0 0" mass="3.7" diaginertia="0.0102675 0.0102675 0.00666"/>
          <joint name="shoulder_pan_joint" range="-6.28319 6.28319" actuatorfrcrange="-150 150" armature="0.01" damping="0.5"/>
          <body name="upper_arm_link" pos="0 0.13585 0" quat="0.707107 0 0.707107 0">
            <inertial pos="0 0 0.28" mass="8.393" diaginertia="0.226891 0.226891 0.0151074"/>
            <joint name="shoulder_lift_joint" range="-6.28319 6.28319" actuatorfrcrange="-150 150" armature="0.01" damping="0.5" axis="0 1 0"/>
            <body name="forearm_link" pos="0 -0.1197 0.425">
              <inertial pos="0 0 0.25" mass="2.275" diaginertia="0.0494433 0.0494433 0.004095"/>
              <joint name="elbow_joint" range="-3.14159 3.14159" actuatorfrcrange="-150 150" armature="0.01" damping="0.5" axis="0 1 0"/>
              <body name="wrist_1_link" pos="0 0 0.39225" quat="0.707107 0 0.707107 0">
                <inertial pos="0 0 0" quat="0.5 0.5 -0.5 0.5" mass="1.219" diaginertia="0.21942 0.111173 0.111173"/>
                <joint name="wrist_1_joint" range="-6.28319 6.28319" actuatorfrcrange="-28 28" armature="0.01" damping="0.5" axis="0 1 0"/>
                <body name="wrist_2_link" pos="0 0.093 0">
                  <inertial pos="0 0 0" quat="0.5 0.5 -0.5 0.5" mass="1.219" diaginertia="0.21942 0.111173 0.111173"/>
                  <joint name="wrist_2_joint" range="-6.28319 6.28319" actuatorfrcrange="-28 28" armature="0.01" damping="0.5"/>
                  <body name="wrist_3_link" pos="0 0 0.09465">
                    <inertial pos="0 0 0" quat="0.5 0.5 -0.5 0.5" mass="0.1879" diaginertia="0.033822 0.0171365 0.0171365"/>
                    <joint name="wrist_3_joint" range="-6.28319 6.28319" actuatorfrcrange="-28 28" armature="0.01" damping="0.5" axis="0 1 0"/>
                    <body name="ee_link" pos="0 0.0823 0" quat="0.707107 0 0 0.707107">
                      <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
                    </body>
                    <body name="tool0" pos="0 0.0823 0" quat="0.707107 -0.707107 0 0">
                      <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
                      <site name="tool" pos="0 0 0.02"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
        <body name="ur_base" quat="0 0 0 -1">
          <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="base_x_motor" joint="base_x" ctrlrange="-1 1" ctrllimited="true" gear="400"/>
    <general name="base_y_motor" joint="base_y" ctrlrange="-1 1" ctrllimited="true" gear="400"/>
    <general name="base_yaw_motor" joint="base_yaw" ctrlrange="-1 1" ctrllimited="true" gear="150"/>
  </actuator>
</mujoco>
