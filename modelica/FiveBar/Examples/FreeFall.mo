within FiveBar.Examples;
model FreeFall "The robot falling from rest at Configuration 1 with no joint torque"
  FiveBar.ParallelRobot robot "Unloaded robot, Table 2-1";
  annotation(
    experiment(StartTime = 0, StopTime = 0.43, Tolerance = 1e-10),
    Documentation(info = "<html><p>Both flanges unconnected (an unconnected flange has zero cut torque): the robot falls from q1 = q2 = 90 deg at
rest. The mechanical energy <code>robot.energy</code> is conserved. |sin(q1+q3-q2-q4)| decreases from 0.82 to 0.2
at t = 0.43 s (the window of the project's free-fall tests; links 3 and 4 become collinear later).</p></html>"));
end FreeFall;
