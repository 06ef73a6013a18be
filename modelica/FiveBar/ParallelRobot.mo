within FiveBar;
model ParallelRobot "Five-bar mechanism: unreduced DAE in q1..q4 with loop-closure constraints (2.6) and Lagrange multipliers"
  import SI = FiveBar.Units.SI;
  parameter FiveBar.Parameters p "Link parameters (Table 2-1), c, g and load";
  // Lumped parameters Θ of section 2.1 (2.18), with the end-effector load added to θ1, θ3, θ5, θ7, θ9
  // (a point mass at the tip of link 3 has the structure of arm 1's terms).
  final parameter SI.MomentOfInertia theta1 = p.m1 * p.l1 ^ 2 + p.m3 * p.a1 ^ 2 + p.I1 + p.mL * p.a1 ^ 2 "θ1";
  final parameter SI.MomentOfInertia theta2 = p.m2 * p.l2 ^ 2 + p.m4 * p.a2 ^ 2 + p.I2 "θ2";
  final parameter SI.MomentOfInertia theta3 = p.m3 * p.l3 ^ 2 + p.I3 + p.mL * p.a3 ^ 2 "θ3";
  final parameter SI.MomentOfInertia theta4 = p.m4 * p.l4 ^ 2 + p.I4 "θ4";
  final parameter SI.MomentOfInertia theta5 = p.m3 * p.a1 * p.l3 + p.mL * p.a1 * p.a3 "θ5";
  final parameter SI.MomentOfInertia theta6 = p.m4 * p.a2 * p.l4 "θ6";
  final parameter SI.Torque theta7 = (p.m1 * p.l1 + p.m3 * p.a1 + p.mL * p.a1) * p.g "θ7";
  final parameter SI.Torque theta8 = (p.m2 * p.l2 + p.m4 * p.a2) * p.g "θ8";
  final parameter SI.Torque theta9 = (p.m3 * p.l3 + p.mL * p.a3) * p.g "θ9";
  final parameter SI.Torque theta10 = p.m4 * p.l4 * p.g "θ10";

  // Initial state: the actuated joints; the passive ones follow from σ (2.10).
  parameter SI.Angle q1_start = 1.5707963267948966 "Initial q1 (Configuration 1: 90 deg)";
  parameter SI.Angle q2_start = 1.5707963267948966 "Initial q2 (Configuration 1: 90 deg)";
  parameter SI.AngularVelocity w1_start = 0 "Initial dq1/dt";
  parameter SI.AngularVelocity w2_start = 0 "Initial dq2/dt";
  // σ (2.10) as the intersection of the circles of radii a3, a4 about the elbows, to the left of
  // elbow 1 -> elbow 2 (the assembly mode of Configuration 1), in the frame of arm 1's base;
  // four-quadrant angles (docs/model.md, departure from the printed σ3, σ4).
  final parameter SI.Position e1x = p.a1 * cos(q1_start) "Elbow 1, x";
  final parameter SI.Position e1y = p.a1 * sin(q1_start) "Elbow 1, y";
  final parameter SI.Position e2x = p.c + p.a2 * cos(q2_start) "Elbow 2, x";
  final parameter SI.Position e2y = p.a2 * sin(q2_start) "Elbow 2, y";
  final parameter SI.Length dElbow = sqrt((e2x - e1x) ^ 2 + (e2y - e1y) ^ 2) "Distance between the elbows";
  final parameter SI.Length along = (p.a3 ^ 2 - p.a4 ^ 2 + dElbow ^ 2) / (2 * dElbow) "Foot of the end effector along elbow 1 -> elbow 2";
  final parameter SI.Length height = sqrt(max(p.a3 ^ 2 - along ^ 2, 0)) "Height of the end effector over that line";
  final parameter SI.Position eex = e1x + (e2x - e1x) / dElbow * along - (e2y - e1y) / dElbow * height "Initial end effector, x (arm 1 frame)";
  final parameter SI.Position eey = e1y + (e2y - e1y) / dElbow * along + (e2x - e1x) / dElbow * height "Initial end effector, y";
  final parameter SI.Angle q3_start = atan2(sin(atan2(eey - e1y, eex - e1x) - q1_start), cos(atan2(eey - e1y, eex - e1x) - q1_start)) "Initial q3 = σ3(q1, q2)";
  final parameter SI.Angle q4_start = atan2(sin(atan2(eey - e2y, eex - e2x) - q2_start), cos(atan2(eey - e2y, eex - e2x) - q2_start)) "Initial q4 = σ4(q1, q2)";

  FiveBar.Interfaces.Flange_a flange_1 "Joint 1: flange_1.phi = q1, flange_1.tau = u1";
  FiveBar.Interfaces.Flange_a flange_2 "Joint 2: flange_2.phi = q2, flange_2.tau = u2";

  output SI.Angle q1(start = q1_start, fixed = true) "Angle of link 1 from the x axis";
  output SI.Angle q2(start = q2_start, fixed = true) "Angle of link 2 from the x axis";
  output SI.Angle q3(start = q3_start) "Angle of link 3 relative to link 1";
  output SI.Angle q4(start = q4_start) "Angle of link 4 relative to link 2";
  SI.AngularVelocity w1(start = w1_start, fixed = true) "dq1/dt";
  SI.AngularVelocity w2(start = w2_start, fixed = true) "dq2/dt";
  SI.AngularVelocity w3(start = 0) "dq3/dt";
  SI.AngularVelocity w4(start = 0) "dq4/dt";
  SI.Force lambda1 "Lagrange multiplier of constraint φ1 (x)";
  SI.Force lambda2 "Lagrange multiplier of constraint φ2 (y)";
  SI.Torque u1 "Joint torque at q1 (from flange_1)";
  SI.Torque u2 "Joint torque at q2 (from flange_2)";
  output SI.Position x "End effector x (along arm 1; base joints at -c/2 and +c/2)";
  output SI.Position y "End effector y (up, against gravity)";
  output SI.Energy energy "Mechanical energy T + V";
  output Real singularity "Singularity measure sin(q1 + q3 - q2 - q4), zero where links 3 and 4 are collinear";
  SI.Energy kinetic "Kinetic energy T = 1/2 dq'/dt' D' dq'/dt";
  SI.Energy potential "Potential energy V, zero with all links horizontal";
  // Entries of D' (2.3), C' (2.4), g' (2.5) and Φ_q' (rows 1-2 of ψ_q', 2.15).
  SI.MomentOfInertia d11, d13, d33, d22, d24, d44;
  SI.AngularMomentum h1w1, h1w3, h1w13, h2w2, h2w4, h2w24 "Coriolis/centrifugal factors θ5 sin q3, θ6 sin q4 times joint rates";
  SI.Torque g1, g2, g3, g4;
  SI.Length J11, J12, J13, J14, J21, J22, J23, J24;
equation
  // Flanges: the actuated joints.
  flange_1.phi = q1;
  flange_2.phi = q2;
  u1 = flange_1.tau;
  u2 = flange_2.tau;
  der(q1) = w1;
  der(q2) = w2;
  der(q3) = w3;
  der(q4) = w4;
  // (2.3) D': arm 1 couples through cos q3, arm 2 through cos q4 (the thesis prints d24 with cos q3;
  // docs/model.md: the Christoffel/skew-symmetry tests fail with it).
  d11 = theta1 + theta3 + 2 * theta5 * cos(q3);
  d13 = theta3 + theta5 * cos(q3);
  d33 = theta3;
  d22 = theta2 + theta4 + 2 * theta6 * cos(q4);
  d24 = theta4 + theta6 * cos(q4);
  d44 = theta4;
  // (2.4) C', the Christoffel form of D': the products C'_jk dq'_k/dt, with h = θ5 sin q3 (arm 1),
  // θ6 sin q4 (arm 2).
  h1w1 = theta5 * sin(q3) * w1;
  h1w3 = theta5 * sin(q3) * w3;
  h1w13 = theta5 * sin(q3) * (w1 + w3);
  h2w2 = theta6 * sin(q4) * w2;
  h2w4 = theta6 * sin(q4) * w4;
  h2w24 = theta6 * sin(q4) * (w2 + w4);
  // (2.5) g' = ∂V/∂q' (row 2 printed with q1, q3; it is ∂/∂q2 of arm 2's potential).
  g1 = theta7 * cos(q1) + theta9 * cos(q1 + q3);
  g2 = theta8 * cos(q2) + theta10 * cos(q2 + q4);
  g3 = theta9 * cos(q1 + q3);
  g4 = theta10 * cos(q2 + q4);
  // Φ_q' = ∂φ/∂q' (2.15, rows 1-2).
  J11 = -p.a1 * sin(q1) - p.a3 * sin(q1 + q3);
  J12 = p.a2 * sin(q2) + p.a4 * sin(q2 + q4);
  J13 = -p.a3 * sin(q1 + q3);
  J14 = p.a4 * sin(q2 + q4);
  J21 = p.a1 * cos(q1) + p.a3 * cos(q1 + q3);
  J22 = -p.a2 * cos(q2) - p.a4 * cos(q2 + q4);
  J23 = p.a3 * cos(q1 + q3);
  J24 = -p.a4 * cos(q2 + q4);
  // (2.1)-(2.2) with the constraint forces: D' d²q'/dt² + C' dq'/dt + g' = u' + Φ_q'ᵀ λ,
  // u' = (u1, u2, 0, 0) (the thesis prints the equation without Φ_q'ᵀ λ).
  d11 * der(w1) + d13 * der(w3) - h1w3 * w1 - h1w13 * w3 + g1 = u1 + J11 * lambda1 + J21 * lambda2;
  d22 * der(w2) + d24 * der(w4) - h2w4 * w2 - h2w24 * w4 + g2 = u2 + J12 * lambda1 + J22 * lambda2;
  d13 * der(w1) + d33 * der(w3) + h1w1 * w1 + g3 = J13 * lambda1 + J23 * lambda2;
  d24 * der(w2) + d44 * der(w4) + h2w2 * w2 + g4 = J14 * lambda1 + J24 * lambda2;
  // (2.6) loop closure φ(q') = 0: tip of arm 1 minus tip of arm 2, in the frame of arm 1's base.
  p.a1 * cos(q1) + p.a3 * cos(q1 + q3) - p.c - p.a2 * cos(q2) - p.a4 * cos(q2 + q4) = 0;
  p.a1 * sin(q1) + p.a3 * sin(q1 + q3) - p.a2 * sin(q2) - p.a4 * sin(q2 + q4) = 0;
  // Outputs (2.19)-(2.20) along arm 1, energy, singularity measure (section 2.2).
  x = p.a1 * cos(q1) + p.a3 * cos(q1 + q3) - p.c / 2;
  y = p.a1 * sin(q1) + p.a3 * sin(q1 + q3);
  kinetic = 0.5 * (d11 * w1 ^ 2 + 2 * d13 * w1 * w3 + d33 * w3 ^ 2 + d22 * w2 ^ 2 + 2 * d24 * w2 * w4 + d44 * w4 ^ 2);
  potential = theta7 * sin(q1) + theta9 * sin(q1 + q3) + theta8 * sin(q2) + theta10 * sin(q2 + q4);
  energy = kinetic + potential;
  singularity = sin(q1 + q3 - q2 - q4);
  annotation(
    experiment(StartTime = 0, StopTime = 0.43, Tolerance = 1e-10),
    Documentation(info = "<html>
<p>The unreduced model of chapter 2 in the four joint angles q' = (q1, q2, q3, q4): q1, q2 absolute
angles of the actuated links 1, 2 from the x axis, q3, q4 angles of the passive links 3, 4 relative to
links 1, 2. Base joints at (-c/2, 0) and (+c/2, 0), y up against gravity.</p>
<pre>
  D'(q') d²q'/dt² + C'(q', dq'/dt) dq'/dt + g'(q') = u' + Φ_q'ᵀ λ     (2.1)-(2.5)
  φ(q') = 0                                                           (2.6)
</pre>
<p>with the corrections of <code>docs/model.md</code>: the constraint forces Φ_q'ᵀ λ (not printed in
(2.1)-(2.2)), d24 = θ4 + θ6 cos q4 (printed with cos q3), row 2 of g' with q2, q2+q4 (printed with q1,
q1+q3), four-quadrant σ for the initial passive angles. The multipliers λ1, λ2 are the constraint forces
(N) at the end effector. The index is 3; the tool reduces it (differentiation of φ twice).</p>
<p>Flanges: <code>flange_1.phi = q1</code>, <code>flange_1.tau = u1</code> (and joint 2 likewise), the torques
acting on links 1, 2. Outputs: q1..q4, the end effector (x, y) along arm 1, the mechanical energy T + V and
the singularity measure sin(q1+q3-q2-q4) (its zero set is where det ψ_q' = a3 a4 sin(q1+q3-q2-q4)
vanishes; a DAE solver that selects q1, q2 as states fails there).</p>
<p>Initial state: q1 = q2 = 90 deg at rest (Configuration 1 of Fig. 3-1); q3, q4 from σ (2.10) in the assembly
mode of Configuration 1 (end effector to the left of elbow 1 -> elbow 2): q3 = -27.443 deg, q4 = +27.443 deg.</p>
</html>"));
end ParallelRobot;
