within FiveBar.Examples;
model ShortCircuit "Both motors short-circuited (Va = 0): the robot sinks from Configuration 1 against the back-EMF damping"
  FiveBar.ParallelRobot robot "Unloaded robot, Table 2-1";
  FiveBar.DCMotor motor1(Ts = 0.8e-3) "Motor of joint 1, torque held over 0.8 ms";
  FiveBar.DCMotor motor2(Ts = 0.8e-3) "Motor of joint 2, torque held over 0.8 ms";
equation
  motor1.v = 0;
  motor2.v = 0;
  connect(motor1.flange, robot.flange_1);
  connect(motor2.flange, robot.flange_2);
  annotation(
    experiment(StartTime = 0, StopTime = 2, Tolerance = 1e-10),
    Documentation(info = "<html><p>Scenario (a) of the plant tests: armature voltages zero, so each joint sees
the damping torque -G&sup2; Kt Ke / R w = -7.97 N.m.s/rad w of (5.2), computed every 0.8 ms and held.</p></html>"));
end ShortCircuit;
