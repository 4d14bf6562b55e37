<!-- The object suite's scene: seven different objects and a basket (LIBERO-Object). -->
<mujoco model="object">
  <include file="robot.xml"/>
  <worldbody>
    <body name="basket" pos="0.36 -0.2 0.005">
      <freejoint/>
      <geom class="object" type="box" pos="0 0 0.005" size="0.08 0.08 0.005" rgba="0.55 0.38 0.2 1" density="500"/>
      <geom class="object" type="box" pos="0.075 0 0.04" size="0.005 0.08 0.03" rgba="0.55 0.38 0.2 1" density="500"/>
      <geom class="object" type="box" pos="-0.075 0 0.04" size="0.005 0.08 0.03" rgba="0.55 0.38 0.2 1" density="500"/>
      <geom class="object" type="box" pos="0 0.075 0.04" size="0.07 0.005 0.03" rgba="0.55 0.38 0.2 1" density="500"/>
      <geom class="object" type="box" pos="0 -0.075 0.04" size="0.07 0.005 0.03" rgba="0.55 0.38 0.2 1" density="500"/>
    </body>
    <body name="red_cube" pos="0.45 0.0 0.02"><freejoint/><geom class="object" type="box" size="0.02 0.02 0.02" rgba="0.85 0.15 0.15 1"/></body>
    <body name="green_cube" pos="0.45 0.1 0.02"><freejoint/><geom class="object" type="box" size="0.02 0.02 0.02" rgba="0.2 0.7 0.25 1"/></body>
    <body name="blue_cube" pos="0.55 0.0 0.02"><freejoint/><geom class="object" type="box" size="0.02 0.02 0.02" rgba="0.15 0.3 0.85 1"/></body>
    <body name="yellow_cube" pos="0.55 0.1 0.02"><freejoint/><geom class="object" type="box" size="0.02 0.02 0.02" rgba="0.95 0.8 0.15 1"/></body>
    <body name="soup_can" pos="0.45 0.2 0.035"><freejoint/><geom class="object" type="cylinder" size="0.022 0.035" rgba="0.75 0.1 0.1 1" density="600"/><geom type="cylinder" pos="0 0 0.01" size="0.0225 0.012" rgba="0.95 0.95 0.9 1" contype="0" conaffinity="0" mass="0.001"/></body>
    <body name="butter" pos="0.55 0.2 0.015"><freejoint/><geom class="object" type="box" size="0.045 0.025 0.015" rgba="0.98 0.92 0.55 1"/></body>
    <body name="milk" pos="0.55 0.3 0.045"><freejoint/><geom class="object" type="box" size="0.02 0.02 0.045" rgba="0.92 0.95 1 1"/><geom type="box" pos="0 0 0.02" size="0.0205 0.0205 0.012" rgba="0.2 0.45 0.85 1" contype="0" conaffinity="0" mass="0.001"/></body>
  </worldbody>
</mujoco>
