<!-- The shared scene: floor, a 1.5 m x 1 m table whose top is the plane z = 0 centred at the origin, lights and
     cameras. The robot is attached at (-0.6, 0, 0) by panda_precision_bench.scene, tasks add their objects. -->
<mujoco model="panda_precision_bench">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global offwidth="640" offheight="480" azimuth="150" elevation="-25"/>
  </visual>
  <asset>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.82 0.82 0.82" rgb2="0.72 0.72 0.72" width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="6 6"/>
    <material name="table" rgba="0.62 0.55 0.47 1"/>
  </asset>
  <worldbody>
    <light pos="0 -0.5 2.5" dir="0 0.2 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.05" pos="0 0 -0.4" material="floor" contype="1" conaffinity="1"/>
    <body name="table" pos="0 0 -0.2">
      <geom name="table_top" type="box" size="0.75 0.5 0.2" material="table" friction="0.6 0.005 0.0001"/>
    </body>
    <camera name="front" pos="0.85 -1.0 0.8" xyaxes="0.690 0.724 0 -0.307 0.293 0.905" fovy="45"/>
    <camera name="side" pos="-0.2 -1.1 0.55" xyaxes="0.996 -0.091 0 0.037 0.411 0.911" fovy="55"/>
  </worldbody>
</mujoco>
