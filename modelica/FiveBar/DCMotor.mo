within FiveBar;
model DCMotor "DC gear motor of section 5.1, equation (5.2), with the driver limit and the options of the DCMotors FMU"
  import SI = FiveBar.Units.SI;
  parameter Real G(unit = "1") = 99 "Gear ratio (section 5.1)";
  parameter SI.ElectricalTorqueConstant Kt = 0.02282 "Torque constant (section 5.1)";
  parameter SI.ElectricalBackEMFConstant Ke = 0.02282 "Back-EMF constant (section 5.1)";
  parameter SI.Resistance R = 0.640 "Armature resistance (section 5.1)";
  parameter SI.Voltage Vmax = 15 "Driver voltage limit (section 5.1)";
  parameter SI.Inductance L = 0 "Armature inductance; 0 = the algebraic model (5.2) of the thesis";
  parameter SI.RotationalDampingConstant b = 0 "Viscous friction at the joint (not in the thesis; 0 = off)";
  parameter SI.Torque Fc = 0 "Coulomb friction at the joint, smoothed by tanh(w/w_c) (not in the thesis; 0 = off)";
  parameter SI.AngularVelocity w_c = 1e-3 "Smoothing speed of the Coulomb friction";
  parameter Boolean backlash = false "Gear backlash as a voltage dead zone [v_minus, v_plus] (off = the thesis's model)";
  parameter SI.Voltage v_plus = 0.05 "Upper edge of the dead zone (section 5.1 compensation: +0.05 V motor 1, +0.35 V motor 2)";
  parameter SI.Voltage v_minus = -0.65 "Lower edge of the dead zone (section 5.1 compensation: -0.65 V)";
  parameter SI.Current i_start = 0 "Initial armature current of the continuous motor with L > 0 (0: the current of (5.2) at rest with no voltage)";
  parameter SI.Time Ts = 0 "0: continuous motor; > 0: torque computed at t = k Ts and held (zero-order hold, as the DCMotors FMU under a master with communication step Ts)";

  input SI.Voltage v "Armature voltage command (saturated at +-Vmax inside)";
  FiveBar.Interfaces.Flange_b flange "Gear output shaft: connect to a joint flange of the robot";
  SI.AngularVelocity w "Link speed (gear output shaft)";
  SI.Voltage v_sat "Command after the driver limit +-Vmax";
  SI.Voltage v_eff "Voltage reaching the armature after the driver limit and the dead zone";
  SI.Current i(start = i_start) "Armature current (sampled motor with L > 0: the mean over the next Ts)";
  SI.Torque tau "Torque exerted on the joint";
  SI.Current iSteady "Current of the algebraic model (5.2) at the present voltage and speed";
  SI.Current iStart "Armature current at a sampling instant: the last one advanced over Ts (L > 0), else iSteady";

  discrete SI.Time tNext(start = if Ts > 0 then 0 else 1e100, fixed = true) "Next sampling instant (never for the continuous motor)";
  discrete SI.Current iNow(start = 0, fixed = true) "Armature current at the last sampling instant";
  discrete SI.Current iInf(start = 0, fixed = true) "Steady-state current (v_eff - Ke G w)/R of the last sample";
  discrete SI.Current iMean(start = 0, fixed = true) "Current held over the sampling interval";
  discrete SI.Torque tauHeld(start = 0, fixed = true) "Torque held over the sampling interval";
protected
  final parameter Real decay = if L > 0 and Ts > 0 then exp(-R * Ts / L) else 0 "e^(-R Ts/L): current decay over one interval";
  final parameter Real meanFactor = if L > 0 and Ts > 0 then (1 - decay) / (R * Ts / L) else 1 "Mean of e^(-R s/L) over s in [0, Ts]";
equation
  w = der(flange.phi);
  v_sat = min(max(v, -Vmax), Vmax);
  if backlash then
    v_eff = if v_sat > v_plus then v_sat - v_plus elseif v_sat < v_minus then v_sat - v_minus else 0;
  else
    v_eff = v_sat;
  end if;
  // Sampled motor: the DCMotors FMU's step. At t_k the current is advanced exactly over the past
  // interval with the voltage and speed held (L di/dt = v_eff - R i - Ke G w), and the torque of the
  // mean current over the next interval is held until t_k+1; the first sample (t = 0) starts from
  // the algebraic current (5.2). Every value assigned in the when-clause is written in continuous
  // variables and pre() values only, so it does not depend on the order of the clause's equations.
  iSteady = (v_eff - Ke * G * w) / R;
  iStart = if pre(tNext) < 0.5 * Ts or L <= 0 then iSteady else pre(iInf) + (pre(iNow) - pre(iInf)) * decay;
  when time >= pre(tNext) then
    iInf = iSteady;
    iNow = iStart;
    iMean = iSteady + (iStart - iSteady) * meanFactor;
    tauHeld = G * Kt * (iSteady + (iStart - iSteady) * meanFactor) - b * w - Fc * tanh(w / w_c);
    tNext = pre(tNext) + Ts;
  end when;
  if Ts > 0 then
    i = iMean;
    tau = tauHeld;
  elseif L > 0 then
    // Armature circuit with inductance (future work of section 6.2).
    L * der(i) = v_eff - R * i - Ke * G * w;
    tau = G * Kt * i - b * w - Fc * tanh(w / w_c);
  else
    // (5.2): i = (Va - Ke G w)/R, tau = G Kt i.
    R * i = v_eff - Ke * G * w;
    tau = G * Kt * i - b * w - Fc * tanh(w / w_c);
  end if;
  flange.tau = -tau;
  annotation(Documentation(info = "<html>
<p>Equation (5.2) of the thesis: the driver limits the command to |Va| &le; Vmax, the armature current is
i = (Va - Ke G w)/R and the joint torque tau = G Kt i, with G = 99, Kt = Ke = 0.02282, R = 0.640 Ohm,
Vmax = 15 V (section 5.1); w is the speed of the gear output shaft (the link).</p>
<p>Options, all off by default, as in the project's DCMotors FMU (<code>core/src/control/motor.rs</code>):
armature inductance L (L di/dt = Va - R i - Ke G w), viscous friction b, Coulomb friction Fc tanh(w/w_c),
and gear backlash as a voltage dead zone: the armature sees Va - v_plus above v_plus, Va - v_minus below
v_minus and 0 in between (the model whose exact inverse is the compensation of section 5.1).</p>
<p><code>Ts &gt; 0</code> reproduces the FMU under a co-simulation master with communication step Ts: the
torque is computed from the voltage and speed at t = k Ts and held until the next instant (for L &gt; 0 the
current is integrated exactly over each interval and the held torque is that of its mean over the next
interval). <code>Ts = 0</code> is the continuous motor; with L &gt; 0 its current starts at
<code>i_start</code> (the FMU starts from the current of (5.2) at its initial inputs, which is 0 at rest
with no voltage).</p>
<p>The flange is a <code>Flange_b</code>: connect it to <code>ParallelRobot.flange_1</code> or
<code>flange_2</code>; the motor housing is the robot's base.</p>
</html>"));
end DCMotor;
