within FiveBar;
package Examples "Free fall, short-circuited motors and sinusoidal voltages from Configuration 1"
  annotation(Documentation(info = "<html><p>The scenarios of the project's plant tests
(<code>core/tests/plant_common</code>), each with an <code>experiment</code> annotation. The driven ones hold the
motor torque over 0.8 ms (<code>DCMotor.Ts</code>), as the DCMotors FMU does under a co-simulation master with
the thesis's sampling period; set <code>Ts = 0</code> for the continuous motor.</p></html>"));
end Examples;
