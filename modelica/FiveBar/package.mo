package FiveBar "Planar five-bar parallel robot of the thesis (Table 2-1), its DC motors (5.2) and examples"
  annotation(
    version = "0.1.0",
    Documentation(info = "<html>
<p>The closed-chain five-bar robot of the master's thesis <em>Adaptive Control of A Parallel Robot
Via Backstepping Technique</em>, chapter 2: two actuated links (1, 2) driven at the base joints q1, q2,
two passive links (3, 4) with relative angles q3, q4, joined at the end effector. The model is the
unreduced Lagrangian DAE in the four joint angles with the two loop-closure constraints (2.6) and their
Lagrange multipliers, written with the corrections listed in the project's <code>docs/model.md</code>.</p>
<ul>
<li><code>Units</code>: the SI types used here, named as in <code>Modelica.Units.SI</code>.</li>
<li><code>Parameters</code>: Table 2-1, the base distance c, g and the end-effector load.</li>
<li><code>Interfaces</code>: rotational flanges with the structure of
<code>Modelica.Mechanics.Rotational.Interfaces.Flange_a/_b</code>.</li>
<li><code>ParallelRobot</code>: the mechanism, driven through two flanges at q1 and q2.</li>
<li><code>DCMotor</code>: the gear motor of section 5.1, equation (5.2), with the driver limit and the
options of the DCMotors FMU.</li>
<li><code>Examples</code>: free fall, short-circuited motors, sinusoidal voltages.</li>
</ul>
<p>The same equations are implemented in Rust (SUNDIALS IDA) in the project's <code>core/</code> crate; the
project's CI simulates the examples with a Modelica tool and compares them with it.</p>
</html>"));
end FiveBar;
