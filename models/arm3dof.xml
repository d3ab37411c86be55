<!--
  impc-bench 3-DoF arm: a small custom arm like the paper's (Wang et al., TCST 2022, Fig. 1).
  The paper's identified model is not public; every number below is chosen to be physically
  plausible for a ~1 kg arm driven by Maxon motors through 1:100 gears, not fitted to any result.

  Kinematics: joint 1 yaws about the vertical axis, joints 2 (shoulder) and 3 (elbow) pitch about y.
  At q = 0 both links point straight up, so the arm starts in a zero-torque equilibrium.

  Per joint (joint side, after the 1:100 gear):
    armature     reflected rotor + gearbox inertia, J_rotor * 100^2
                 (J_rotor = 4.5e-6, 0.8e-6, 0.9e-6 kg m^2: RE 35 / RE 25 / RE 16 class motors)
    damping      viscous friction F(qdot) [N m s/rad]: 0.33, 0.16, 0.09
    frictionloss Coulomb friction [N m]: 1.3, 1.5, 0.5
                 (both as measured on a published small 3R arm with RH-series harmonic drives)
  Links (point masses include the next joint's motor and gearbox):
    link1  1.0 kg on the yaw axis (joint-2 motor and housing)
    link2  0.5 kg, 0.20 m, centre of mass 0.10 m above the shoulder
    link3  0.3 kg, 0.15 m, centre of mass 0.075 m above the elbow
    payload: a point mass at the tool tip, 0 kg by default (robot.payload_mass sets it)
  Actuators: joint-torque motors, hardware limit +-5 N m (above the 4 N m of Scenario 1).
-->
<mujoco model="arm3dof">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1"/>
  </default>
  <worldbody>
    <geom name="base" type="cylinder" size="0.06 0.03" pos="0 0 0.03" rgba="0.3 0.3 0.3 1"/>
    <body name="link1" pos="0 0 0.06">
      <joint name="joint1" type="hinge" axis="0 0 1" armature="0.045" damping="0.33" frictionloss="1.3"/>
      <inertial pos="0 0 0.04" mass="1.0" diaginertia="0.0012 0.0012 0.0008"/>
      <geom type="cylinder" size="0.04 0.04" pos="0 0 0.04"/>
      <body name="link2" pos="0 0 0.08">
        <joint name="joint2" type="hinge" axis="0 1 0" armature="0.008" damping="0.16" frictionloss="1.5"/>
        <inertial pos="0 0 0.10" mass="0.5" diaginertia="0.0017 0.0017 0.0001"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.02"/>
        <body name="link3" pos="0 0 0.2">
          <joint name="joint3" type="hinge" axis="0 1 0" armature="0.009" damping="0.09" frictionloss="0.5"/>
          <inertial pos="0 0 0.075" mass="0.3" diaginertia="0.00056 0.00056 0.00005"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.15" size="0.015"/>
          <body name="payload" pos="0 0 0.15">
            <!-- a point mass; its mass is set at load time from robot.payload_mass -->
            <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
            <site name="tool" size="0.01"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor1" joint="joint1" gear="1" ctrlrange="-5 5"/>
    <motor name="motor2" joint="joint2" gear="1" ctrlrange="-5 5"/>
    <motor name="motor3" joint="joint3" gear="1" ctrlrange="-5 5"/>
  </actuator>
</mujoco>
