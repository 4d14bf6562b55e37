<!-- The spatial suite's scene: two identical red cubes; the instruction names the one to move by
     where it is (LIBERO-Spatial). -->
<mujoco model="spatial">
  <include file="robot.xml"/>
  <include file="drawer.xml"/>
  <include file="shelf.xml"/>
  <worldbody>
    <body name="cube_1" pos="0.45 0.1 0.02"><freejoint/><geom class="object" type="box" size="0.02 0.02 0.02" rgba="0.85 0.15 0.15 1"/></body>
    <body name="cube_2" pos="0.45 -0.05 0.02"><freejoint/><geom class="object" type="box" size="0.02 0.02 0.02" rgba="0.85 0.15 0.15 1"/></body>
    <body name="plate" pos="0.35 0.2 0.006"><freejoint/><geom class="object" type="box" size="0.055 0.055 0.005" rgba="0.95 0.95 0.93 1" density="600" group="3"/><geom type="cylinder" size="0.075 0.005" rgba="0.95 0.95 0.93 1" contype="0" conaffinity="0" mass="0.001"/></body>
    <body name="bowl" pos="0.35 -0.05 0.01">
      <freejoint/>
      <geom class="object" type="box" pos="0 0 0.005" size="0.045 0.045 0.005" rgba="0.9 0.75 0.3 1" group="3"/>
      <geom type="cylinder" pos="0 0 0.005" size="0.06 0.005" rgba="0.9 0.75 0.3 1" contype="0" conaffinity="0" mass="0.001"/>
      <geom class="object" type="box" euler="0 0 0" pos="0.065 0 0.03" size="0.006 0.027 0.02" rgba="0.9 0.75 0.3 1"/>
      <geom class="object" type="box" euler="0 0 0.785398" pos="0.045962 0.045962 0.03" size="0.006 0.027 0.02" rgba="0.9 0.75 0.3 1"/>
      <geom class="object" type="box" euler="0 0 1.570796" pos="0 0.065 0.03" size="0.006 0.027 0.02" rgba="0.9 0.75 0.3 1"/>
      <geom class="object" type="box" euler="0 0 2.356194" pos="-0.045962 0.045962 0.03" size="0.006 0.027 0.02" rgba="0.9 0.75 0.3 1"/>
      <geom class="object" type="box" euler="0 0 0" pos="-0.065 0 0.03" size="0.006 0.027 0.02" rgba="0.9 0.75 0.3 1"/>
      <geom class="object" type="box" euler="0 0 0.785398" pos="-0.045962 -0.045962 0.03" size="0.006 0.027 0.02" rgba="0.9 0.75 0.3 1"/>
      <geom class="object" type="box" euler="0 0 1.570796" pos="0 -0.065 0.03" size="0.006 0.027 0.02" rgba="0.9 0.75 0.3 1"/>
      <geom class="object" type="box" euler="0 0 2.356194" pos="0.045962 -0.045962 0.03" size="0.006 0.027 0.02" rgba="0.9 0.75 0.3 1"/>
    </body>
  </worldbody>
</mujoco>
