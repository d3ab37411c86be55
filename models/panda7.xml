<!--
  impc-bench 7-DoF arm: the Franka Emika Panda (robot=panda7), written from published numbers.
  No number here is fitted to any result of this benchmark.

  Kinematics: Franka's modified (Craig) Denavit-Hartenberg frames, as the joint origins of
    franka_description (frankaemika/franka_ros, franka_description/robots/common/franka_arm.xacro):
    joint1 xyz 0 0 0.333; joint2 rpy -pi/2 0 0; joint3 xyz 0 -0.316 0, rpy pi/2 0 0;
    joint4 xyz 0.0825 0 0, rpy pi/2 0 0; joint5 xyz -0.0825 0.384 0, rpy -pi/2 0 0;
    joint6 rpy pi/2 0 0; joint7 xyz 0.088 0 0, rpy pi/2 0 0; flange (link8) 0 0 0.107 on link7.
    Every joint turns about its frame's z axis. A rotation of +-pi/2 about x is the quaternion
    (1, +-1, 0, 0) (MuJoCo normalises it).
  Links (mass, centre of mass and the full inertia about it, in the link frame): the identification
    of Gaz, Cognetti, Oliva, Robuffo Giordano, De Luca, "Dynamic Identification of the Franka Emika
    Panda Robot With Retrieval of Feasible Parameters Using Penalty-Based Optimization", IEEE RA-L 4(4),
    2019: its feasible parameter set p-hat (supplementary material, Tables VIII-IX), as distributed in
    franka_description/robots/common/inertial.yaml (the file names that paper as its source). (The
    authors' franka_model.h holds only the friction constants and function declarations, not these
    masses.) MuJoCo's fullinertia order is
    ixx iyy izz ixy ixz iyz, the yaml's xx yy zz xy xz yz. link0 is fixed to the world (no effect on
    the dynamics, kept for completeness). No hand: the flange carries the `payload` point mass,
    0 kg by default (robot.payload_mass sets it; the Panda's rated payload is 3 kg).
  Joint friction (frictionloss, Coulomb, N m): Gaz et al.'s sigmoid model
    tau_f,j = FI_1j / (1 + exp(-FI_2j (qdot_j + FI_3j))) - FI_1j / (1 + exp(-FI_2j FI_3j)),
    FI_1 = 0.54615 0.87224 0.64068 1.2794 0.83904 0.30301 0.56489,
    FI_2 = 5.1181 9.0657 10.136 5.5903 8.3469 17.133 10.336,
    FI_3 = 0.039533 0.025882 -0.04607 0.036194 0.026226 -0.021047 0.0035526.
    The sigmoid saturates at +-FI_1j / 2 away from rest (|FI_3| < 0.05 rad/s), which is MuJoCo's
    frictionloss: 0.2731 0.4361 0.3203 0.6397 0.4195 0.1515 0.2824. MuJoCo's Coulomb friction is
    itself smoothed near zero velocity (a soft constraint), standing in for the sigmoid's slope;
    the small offsets FI_3 (an asymmetry) are left out. The model has no viscous term: damping 0.
  Rotor inertia (armature): not published by Franka or Gaz et al. (their link parameters are
    identified with whatever rotor inertia is identifiable lumped into them). A geared joint always
    reflects its rotor's inertia times the square of its ratio, so zero would be implausible; we add
    it as a stated assumption, not a datum: strain-wave gears of ~1:100 (the usual ratio for joints of
    this torque class) and rotors of 5e-6 kg m^2 (87 N m joints) and 1.5e-6 kg m^2 (12 N m joints),
    i.e. 0.05 and 0.015 kg m^2 at the joint. robot.* variations and payloads act on top of it.
  Actuators: joint-torque motors with Franka's published torque limits (franka_description
    robots/panda/joint_limits.yaml; Franka's "Robot and interface specifications" page):
    87 N m on joints 1-4, 12 N m on joints 5-7. Position and velocity limits of the same file are
    in conf/robot/panda7.yaml (the benchmark's scenarios set them, not the model).
-->
<mujoco model="panda7">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.92 0.92 0.95 1"/>
  </default>
  <worldbody>
    <body name="link0">
      <inertial pos="-0.041018 -0.00014 0.049974" mass="0.629769"
                fullinertia="0.00315 0.00388 0.004285 8.2904e-07 0.00015 8.2299e-06"/>
      <geom type="cylinder" size="0.06 0.07" pos="0 0 0.07" rgba="0.3 0.3 0.3 1"/>
      <body name="link1" pos="0 0 0.333">
        <joint name="joint1" type="hinge" axis="0 0 1" armature="0.05" frictionloss="0.2731"/>
        <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684"
                  fullinertia="0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169"/>
        <geom type="capsule" fromto="0 0 -0.25 0 0 0" size="0.06"/>
        <body name="link2" quat="1 -1 0 0">
          <joint name="joint2" type="hinge" axis="0 0 1" armature="0.05" frictionloss="0.4361"/>
          <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926"
                    fullinertia="0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704"/>
          <geom type="capsule" fromto="0 0 0 0 -0.316 0" size="0.055"/>
          <body name="link3" pos="0 -0.316 0" quat="1 1 0 0">
            <joint name="joint3" type="hinge" axis="0 0 1" armature="0.05" frictionloss="0.3203"/>
            <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604"
                      fullinertia="0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805"/>
            <geom type="capsule" fromto="0 0 0 0.0825 0 0" size="0.05"/>
            <body name="link4" pos="0.0825 0 0" quat="1 1 0 0">
              <joint name="joint4" type="hinge" axis="0 0 1" armature="0.05" frictionloss="0.6397"/>
              <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895"
                        fullinertia="0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641"/>
              <geom type="capsule" fromto="0 0 0 -0.0825 0.384 0" size="0.05"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="1 -1 0 0">
                <joint name="joint5" type="hinge" axis="0 0 1" armature="0.015" frictionloss="0.4195"/>
                <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946"
                          fullinertia="0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229"/>
                <geom type="capsule" fromto="0 0 -0.2 0 0 0" size="0.045"/>
                <body name="link6" quat="1 1 0 0">
                  <joint name="joint6" type="hinge" axis="0 0 1" armature="0.015" frictionloss="0.1515"/>
                  <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555"
                            fullinertia="0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341"/>
                  <geom type="capsule" fromto="0 0 0 0.088 0 0" size="0.04"/>
                  <body name="link7" pos="0.088 0 0" quat="1 1 0 0">
                    <joint name="joint7" type="hinge" axis="0 0 1" armature="0.015" frictionloss="0.2824"/>
                    <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522"
                              fullinertia="0.012516 0.010027 0.004815 -0.000428 -0.001196 -0.000741"/>
                    <geom type="cylinder" size="0.04 0.0535" pos="0 0 0.0535"/>
                    <body name="payload" pos="0 0 0.107">
                      <!-- a point mass at the flange; its mass is set at load time from robot.payload_mass -->
                      <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
                      <site name="tool" size="0.01"/>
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
  <actuator>
    <motor name="motor1" joint="joint1" gear="1" ctrlrange="-87 87"/>
    <motor name="motor2" joint="joint2" gear="1" ctrlrange="-87 87"/>
    <motor name="motor3" joint="joint3" gear="1" ctrlrange="-87 87"/>
    <motor name="motor4" joint="joint4" gear="1" ctrlrange="-87 87"/>
    <motor name="motor5" joint="joint5" gear="1" ctrlrange="-12 12"/>
    <motor name="motor6" joint="joint6" gear="1" ctrlrange="-12 12"/>
    <motor name="motor7" joint="joint7" gear="1" ctrlrange="-12 12"/>
  </actuator>
</mujoco>
