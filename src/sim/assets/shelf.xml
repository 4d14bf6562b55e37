<!-- A shelf at the back left of the table: a plank held by two posts at its far edge, open toward
     the robot, 40 cm above the table, with a mat under it. The plank bounds how high the arm may go
     over the mat: the hand fits under it only while the tool centre point is below about 13 cm. -->
<mujoco>
  <worldbody>
    <body name="shelf" pos="0.63 0.30 0">
      <geom class="fixture" type="box" pos="0.095 0.1 0.2" size="0.012 0.012 0.2"/>
      <geom class="fixture" type="box" pos="0.095 -0.1 0.2" size="0.012 0.012 0.2"/>
      <geom class="fixture" type="box" pos="0.02 0 0.4075" size="0.09 0.115 0.0075"/>
    </body>
    <body name="mat" pos="0.61 0.30 0">
      <geom class="fixture" type="box" pos="0 0 0.003" size="0.065 0.065 0.003" rgba="0.35 0.55 0.75 1"/>
    </body>
  </worldbody>
</mujoco>
