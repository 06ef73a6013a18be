within FiveBar;
package Interfaces "Rotational flanges with the structure of Modelica.Mechanics.Rotational.Interfaces"
  import SI = FiveBar.Units.SI;
  connector Flange_a "Rotational flange (filled): absolute angle and cut torque"
    SI.Angle phi "Absolute rotation angle of the flange";
    flow SI.Torque tau "Cut torque in the flange, positive into the component";
    annotation(Documentation(info = "<html><p>Same variables, types and signs as
<code>Modelica.Mechanics.Rotational.Interfaces.Flange_a</code>.</p></html>"));
  end Flange_a;
  connector Flange_b "Rotational flange (non-filled): absolute angle and cut torque"
    SI.Angle phi "Absolute rotation angle of the flange";
    flow SI.Torque tau "Cut torque in the flange, positive into the component";
    annotation(Documentation(info = "<html><p>Same variables, types and signs as
<code>Modelica.Mechanics.Rotational.Interfaces.Flange_b</code>.</p></html>"));
  end Flange_b;
  annotation(Documentation(info = "<html>
<p>The flanges carry the absolute angle <code>phi</code> and the cut torque <code>flow tau</code>, exactly the
two variables of the Modelica Standard Library's rotational flanges, so a flange of this library connects
to any MSL component: two connectors are compatible in Modelica when they have the same variable names,
types and prefixes, whatever package declares them.</p>
<p>Example with the standard library loaded (OpenModelica, Dymola): drive joint 1 by an MSL torque source
through a gear and add bearing friction,</p>
<pre>
  FiveBar.ParallelRobot robot;
  Modelica.Mechanics.Rotational.Sources.Torque torque1;
  Modelica.Mechanics.Rotational.Components.Damper bearing1(d = 0.01);
  Modelica.Mechanics.Rotational.Components.Fixed fixed;
  Modelica.Blocks.Sources.Sine command(amplitude = 0.5, f = 1);
equation
  connect(command.y, torque1.tau);
  connect(torque1.flange, robot.flange_1);
  connect(bearing1.flange_a, robot.flange_1);
  connect(bearing1.flange_b, fixed.flange);
</pre>
<p><code>robot.flange_1.tau</code> is the joint torque u1 applied to link 1 (positive in the direction of
increasing q1); the robot's flanges rotate with the links (<code>flange_1.phi = q1</code>), so a motor stator
must be fixed to the ground (the base of the robot).</p>
</html>"));
end Interfaces;
