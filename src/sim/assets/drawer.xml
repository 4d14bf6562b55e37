<!-- A cabinet with one drawer on a slide joint, at the right of the table. The drawer opens toward
     the robot (-x) up to 12 cm; its front stands 2 cm proud of the cabinet, and its handle is a bar
     4 cm in front of that front wall, so closed fingers fit behind it to pull and in front of it to
     push. The expert finds the handle by its name: a drawer's handle geom is "<drawer>_handle". -->
<mujoco>
  <worldbody>
    <body name="cabinet" pos="0.65 -0.32 0">
      <geom class="fixture" type="box" pos="0 0.1175 0.06" size="0.125 0.0075 0.06"/>
      <geom class="fixture" type="box" pos="0 -0.1175 0.06" size="0.125 0.0075 0.06"/>
      <geom class="fixture" type="box" pos="0.1175 0 0.06" size="0.0075 0.11 0.06"/>
      <geom class="fixture" type="box" pos="0 0 0.1125" size="0.125 0.125 0.0075"/>
    </body>
    <body name="drawer" pos="0.615 -0.32 0">
      <joint name="drawer" type="slide" axis="-1 0 0" range="0 0.12" damping="8" armature="0.05"/>
      <geom class="fixture" type="box" pos="0 0 0.008" size="0.11 0.105 0.005" rgba="0.75 0.62 0.45 1" density="300"/>
      <geom class="fixture" type="box" pos="-0.105 0 0.043" size="0.005 0.105 0.03" rgba="0.75 0.62 0.45 1" density="300"/>
      <geom class="fixture" type="box" pos="0.105 0 0.043" size="0.005 0.105 0.03" rgba="0.75 0.62 0.45 1" density="300"/>
      <geom class="fixture" type="box" pos="0 0.1 0.043" size="0.11 0.005 0.03" rgba="0.75 0.62 0.45 1" density="300"/>
      <geom class="fixture" type="box" pos="0 -0.1 0.043" size="0.11 0.005 0.03" rgba="0.75 0.62 0.45 1" density="300"/>
      <geom class="fixture" type="box" pos="-0.13 0.07 0.05" size="0.02 0.008 0.008" rgba="0.3 0.3 0.32 1" density="300"/>
      <geom class="fixture" type="box" pos="-0.13 -0.07 0.05" size="0.02 0.008 0.008" rgba="0.3 0.3 0.32 1" density="300"/>
      <geom name="drawer_handle" class="fixture" type="box" pos="-0.156 0 0.05" size="0.006 0.085 0.008" rgba="0.3 0.3 0.32 1" density="300"/>
    </body>
  </worldbody>
</mujoco>
