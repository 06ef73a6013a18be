within FiveBar.Examples;
model SineVoltages "Armature voltages Va1 = 2 sin(pi t) V, Va2 = 2 cos(pi t) V through (5.2)"
  import SI = FiveBar.Units.SI;
  constant Real pi = 3.141592653589793;
  parameter SI.Voltage amplitude = 2 "Voltage amplitude";
  FiveBar.ParallelRobot robot "Unloaded robot, Table 2-1";
  FiveBar.DCMotor motor1(Ts = 0.8e-3) "Motor of joint 1, torque held over 0.8 ms";
  FiveBar.DCMotor motor2(Ts = 0.8e-3) "Motor of joint 2, torque held over 0.8 ms";
equation
  motor1.v = amplitude * sin(pi * time);
  motor2.v = amplitude * cos(pi * time);
  connect(motor1.flange, robot.flange_1);
  connect(motor2.flange, robot.flange_2);
  annotation(
    experiment(StartTime = 0, StopTime = 2, Tolerance = 1e-10),
    Documentation(info = "<html><p>Scenario (b) of the plant tests: the voltage excitation of the physics tests,
sampled with the motor torque every 0.8 ms (zero-order hold) as in the DCMotors FMU.</p></html>"));
end SineVoltages;
