<!-- The table and a Panda-like arm, included by every scene (src/sim/assets/*.xml).

     Kinematics follow the Franka Panda's modified-DH table: joint offsets 0.333, 0.316, 0.0825,
     0.384, 0.088 and 0.107 m, the hand turned -45 degrees about the flange axis, the tool centre
     point ("grip" site) 0.1034 m beyond the flange. Links are capsules between joint origins.
     Seven joints are held by position servos (kp 4500/4500/3500/3500/2000/2000/2000, torque
     limits 87 and 12 N m) with joint damping, which the Euler integrator treats implicitly:
     cheaper than the implicit integrator and stable at the 10 ms step that keeps the simulator
     fast (env.h steps it 5 times per 50 ms control step). The env's controller turns 4-D
     end-effector commands into servo set points by damped least squares on mj_jacSite. The two
     fingers slide 0-4 cm each, coupled by a tendon and an equality, and squeeze with a
     force-controlled motor (20 N); their armature makes the limits and contacts stiff enough.

     World frame: the arm's base at the origin, +x away from the robot, +y to its left, z up; the
     table top is the plane z = 0. Collision groups: the world and the objects have contype 1 and
     conaffinity 1; arm links have contype 2, so they hit the world and the objects but not each
     other; arm geoms are in group 1, so rays cast for the objects can skip them.

     Round supports (plate, bowl floor) collide as boxes under a visual-only cylinder: MuJoCo 2.2.2
     meets a cylinder with a single contact point, on which a cube set down rocks and slides at
     this step size. Collision geoms drawn over by a visual one are in group 3 (hidden). -->
<mujoco model="interp-tabletop">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" integrator="Euler" cone="elliptic" impratio="10" jacobian="sparse"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.55 0.55 0.55"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.72 0.80 0.88" rgb2="0.30 0.36 0.44" width="256" height="256"/>
    <texture name="floor" type="2d" builtin="checker" width="256" height="256" rgb1="0.78 0.80 0.82" rgb2="0.70 0.72 0.74"/>
    <material name="floor" texture="floor" texrepeat="6 6"/>
    <material name="wood" rgba="0.62 0.46 0.30 1"/>
    <material name="arm" rgba="0.93 0.93 0.93 1"/>
    <material name="joint" rgba="0.25 0.25 0.28 1"/>
    <material name="finger" rgba="0.18 0.18 0.20 1"/>
  </asset>

  <default>
    <geom condim="3" friction="1 0.01 0.001" solref="0.01 1"/>
    <default class="arm">
      <geom contype="2" conaffinity="1" material="arm" condim="3" group="1"/>
      <joint damping="1" armature="0.1"/>
    </default>
    <default class="object">
      <geom contype="1" conaffinity="1" density="400"/>
    </default>
    <default class="fixture">
      <geom contype="1" conaffinity="1" material="wood"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0.6 -0.4 1.6" dir="-0.3 0.2 -1" diffuse="0.6 0.6 0.6" castshadow="true"/>
    <camera name="front" pos="1.55 0 0.75" xyaxes="0 1 0 -0.42 0 0.91"/>
    <camera name="side" pos="0.55 -1.25 0.65" xyaxes="1 0 0 0 0.45 0.89"/>
    <camera name="top" pos="0.55 0 1.35" xyaxes="0 1 0 -1 0 0"/>
    <geom name="floor" type="plane" pos="0 0 -0.75" size="3 3 0.1" material="floor" contype="0" conaffinity="0"/>
    <body name="table">
      <geom name="table_top" class="fixture" type="box" pos="0.55 0 -0.025" size="0.42 0.55 0.025"/>
      <geom class="fixture" type="box" pos="0.18 0.5 -0.39" size="0.025 0.025 0.34" contype="0" conaffinity="0"/>
      <geom class="fixture" type="box" pos="0.18 -0.5 -0.39" size="0.025 0.025 0.34" contype="0" conaffinity="0"/>
      <geom class="fixture" type="box" pos="0.92 0.5 -0.39" size="0.025 0.025 0.34" contype="0" conaffinity="0"/>
      <geom class="fixture" type="box" pos="0.92 -0.5 -0.39" size="0.025 0.025 0.34" contype="0" conaffinity="0"/>
    </body>

    <body name="link0" childclass="arm">
      <geom type="cylinder" pos="0 0 0.07" size="0.07 0.07" material="joint"/>
      <body name="link1" pos="0 0 0.333">
        <joint name="joint1" damping="120" axis="0 0 1" range="-2.8973 2.8973"/>
        <geom type="capsule" fromto="0 0 -0.19 0 0 -0.02" size="0.06"/>
        <geom type="cylinder" fromto="0 0.06 0 0 -0.06 0" size="0.06" material="joint" contype="0" conaffinity="0"/>
        <body name="link2" quat="0.70710678 -0.70710678 0 0">
          <joint name="joint2" damping="120" axis="0 0 1" range="-1.7628 1.7628"/>
          <geom type="capsule" fromto="0 -0.03 0 0 -0.24 0" size="0.06"/>
          <body name="link3" pos="0 -0.316 0" quat="0.70710678 0.70710678 0 0">
            <joint name="joint3" damping="120" axis="0 0 1" range="-2.8973 2.8973"/>
            <geom type="capsule" fromto="0 0 -0.06 0.0825 0 -0.02" size="0.055"/>
            <body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0">
              <joint name="joint4" damping="120" axis="0 0 1" range="-3.0718 -0.0698"/>
              <geom type="capsule" fromto="0 0 0 -0.0825 0.06 0" size="0.055"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="0.70710678 -0.70710678 0 0">
                <joint name="joint5" damping="25" axis="0 0 1" range="-2.8973 2.8973"/>
                <geom type="capsule" fromto="0 0 -0.30 0 0 -0.06" size="0.045"/>
                <geom type="capsule" fromto="0 0.07 -0.02 0 0.07 -0.12" size="0.03"/>
                <body name="link6" quat="0.70710678 0.70710678 0 0">
                  <joint name="joint6" damping="25" axis="0 0 1" range="-0.0175 3.7525"/>
                  <geom type="capsule" fromto="0 0 -0.03 0.088 0 0" size="0.045" material="joint"/>
                  <body name="link7" pos="0.088 0 0" quat="0.70710678 0.70710678 0 0">
                    <joint name="joint7" damping="25" axis="0 0 1" range="-2.8973 2.8973"/>
                    <geom type="cylinder" fromto="0 0 -0.03 0 0 0.08" size="0.045"/>
                    <body name="hand" pos="0 0 0.107" quat="0.92387953 0 0 -0.38268343">
                      <geom name="hand" type="box" pos="0 0 0.03" size="0.03 0.1 0.025" material="joint"/>
                      <site name="grip" pos="0 0 0.1034" size="0.006" rgba="1 0.2 0.2 0.6" group="3"/>
                      <body name="finger_left" pos="0 0 0.0584">
                        <joint name="finger_left" type="slide" axis="0 1 0" range="0 0.04" damping="10" armature="1" solreflimit="0.01 1"/>
                        <geom name="finger_left" type="box" pos="0 0.008 0.0275" size="0.01 0.008 0.0275" material="finger" friction="1.5 0.02 0.002" condim="4"/>
                      </body>
                      <body name="finger_right" pos="0 0 0.0584">
                        <joint name="finger_right" type="slide" axis="0 -1 0" range="0 0.04" damping="10" armature="1" solreflimit="0.01 1"/>
                        <geom name="finger_right" type="box" pos="0 -0.008 0.0275" size="0.01 0.008 0.0275" material="finger" friction="1.5 0.02 0.002" condim="4"/>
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

  <tendon>
    <fixed name="fingers">
      <joint joint="finger_left" coef="1"/>
      <joint joint="finger_right" coef="1"/>
    </fixed>
  </tendon>
  <equality>
    <joint joint1="finger_left" joint2="finger_right" polycoef="0 1 0 0 0" solref="0.01 1"/>
  </equality>

  <actuator>
    <general name="joint1" biastype="affine" joint="joint1" gainprm="4500" biasprm="0 -4500 0" ctrlrange="-2.8973 2.8973" forcerange="-87 87"/>
    <general name="joint2" biastype="affine" joint="joint2" gainprm="4500" biasprm="0 -4500 0" ctrlrange="-1.7628 1.7628" forcerange="-87 87"/>
    <general name="joint3" biastype="affine" joint="joint3" gainprm="3500" biasprm="0 -3500 0" ctrlrange="-2.8973 2.8973" forcerange="-87 87"/>
    <general name="joint4" biastype="affine" joint="joint4" gainprm="3500" biasprm="0 -3500 0" ctrlrange="-3.0718 -0.0698" forcerange="-87 87"/>
    <general name="joint5" biastype="affine" joint="joint5" gainprm="2000" biasprm="0 -2000 0" ctrlrange="-2.8973 2.8973" forcerange="-12 12"/>
    <general name="joint6" biastype="affine" joint="joint6" gainprm="2000" biasprm="0 -2000 0" ctrlrange="-0.0175 3.7525" forcerange="-12 12"/>
    <general name="joint7" biastype="affine" joint="joint7" gainprm="2000" biasprm="0 -2000 0" ctrlrange="-2.8973 2.8973" forcerange="-12 12"/>
    <!-- + opens, - closes; 20 N per finger at |ctrl| = 1 -->
    <motor name="gripper" tendon="fingers" gear="20" ctrlrange="-1 1"/>
  </actuator>

</mujoco>
