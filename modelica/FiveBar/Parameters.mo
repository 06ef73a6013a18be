within FiveBar;
record Parameters "Link parameters of Table 2-1, base distance c, gravity g and end-effector load"
  import SI = FiveBar.Units.SI;
  parameter SI.Mass m1 = 0.1950 "Mass of link 1 (actuated, arm 1)";
  parameter SI.Mass m2 = 0.1950 "Mass of link 2 (actuated, arm 2)";
  parameter SI.Mass m3 = 0.2538 "Mass of link 3 (passive, arm 1)";
  parameter SI.Mass m4 = 0.2538 "Mass of link 4 (passive, arm 2)";
  parameter SI.Length a1 = 0.4600 "Length of link 1";
  parameter SI.Length a2 = 0.4600 "Length of link 2";
  parameter SI.Length a3 = 0.4600 "Length of link 3 (joint 3 to the end effector)";
  parameter SI.Length a4 = 0.4600 "Length of link 4 (joint 4 to the end effector)";
  parameter SI.Length l1 = 0.3367 "Lower joint of link 1 to its centre of mass";
  parameter SI.Length l2 = 0.3367 "Lower joint of link 2 to its centre of mass";
  parameter SI.Length l3 = 0.2400 "Lower joint of link 3 to its centre of mass";
  parameter SI.Length l4 = 0.2400 "Lower joint of link 4 to its centre of mass";
  parameter SI.MomentOfInertia I1 = 4.567e-3 "Moment of inertia of link 1 about its centre of mass";
  parameter SI.MomentOfInertia I2 = 4.567e-3 "Moment of inertia of link 2 about its centre of mass";
  parameter SI.MomentOfInertia I3 = 8.626e-3 "Moment of inertia of link 3 about its centre of mass";
  parameter SI.MomentOfInertia I4 = 8.626e-3 "Moment of inertia of link 4 about its centre of mass";
  parameter SI.Length c = 0.4240 "Distance between the two motor shafts (section 2.1)";
  parameter SI.Acceleration g = 9.81 "Gravitational acceleration (section 2.1)";
  parameter SI.Mass mL = 0 "Point load at the end effector (tip of link 3); chapter 5 uses 0.1, 0.161, 0.261 kg";
  annotation(Documentation(info = "<html>
<p>Table 2-1 of the thesis (index i = link i of Fig. 2-1; links 1, 2 actuated, 3, 4 passive), the base
distance c = 0.4240 m and g = 9.81 m/s&sup2; of section 2.1, and an optional point mass mL at the end
effector. These are the defaults of the Rust <code>RobotParams::thesis()</code>.</p>
<p>Change a link length with a modifier, e.g. <code>FiveBar.ParallelRobot robot(p(a3 = 0.5, a4 = 0.5))</code>.</p>
</html>"));
end Parameters;
