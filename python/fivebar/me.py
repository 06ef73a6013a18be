"""The ParallelRobot FMU through Model Exchange, integrated by fmpy's own CVode solver
(fmpy.sundials.CVodeSolver, BDF with fmpy's dense finite-difference Newton matrix), driven like
a co-simulation plant: :meth:`MePlant.step` holds the joint torques over [t, t + h) (zero-order
hold: the torques are set and CVode restarted at t, the FMI way of a discontinuous input) and
returns the outputs at t + h.

Why not ``fmpy.simulate_fmu`` with an input table for a zero-order hold: fmpy applies its inputs
in CVode's root function, which CVode evaluates first at the restart time of an input event, where
fmpy takes the value *before* the jump; the first internal step after each input event then runs
with the previous torque (measured: 8e-3 rad after 2 s of scenario (a)). ``simulate_fmu`` is used
for the runs without input events (free fall, constant torques).

The singular set ends the integration: the event indicator's zero makes :meth:`step` raise
:class:`SingularStop` with the time of the event and the FMU's message.
"""

from __future__ import annotations

from ctypes import c_double

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Model
from fmpy.sundials import CVodeSolver

from .fmu import FMU, FMU_DIR, FMUError, quiet_debug


class SingularStop(RuntimeError):
    """The Model Exchange plant reached the singular set at time ``t``."""

    def __init__(self, t: float, message: str):
        super().__init__(message)
        self.t = t


class _NoInput:
    """fmpy's solver re-applies inputs in its root function; the torques here are set by step()."""

    def apply(self, *args, **kwargs):
        pass


def fmu_path(name: str, version: int) -> str:
    return str(FMU_DIR / f"{name}.fmu") if version == 2 else str(FMU_DIR / "fmi3" / f"{name}.fmu")


class MePlant:
    """ParallelRobot as a Model Exchange instance (formulation 3, the reduced ODE) under fmpy's
    CVode at relative tolerance ``rtol``; ``params`` are start values (name -> float)."""

    OUTPUTS = ("q1", "q2", "q3", "q4", "dq1", "dq2", "x", "y", "singularity")

    def __init__(self, version: int = 2, rtol: float = 1e-10, params: dict | None = None,
                 instance_name: str = "me_plant", max_step: float = float("inf")):
        p = fmu_path("ParallelRobot", version)
        self.md = read_model_description(p)
        self.version = version
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        cls = FMU2Model if version == 2 else FMU3Model
        self.messages: list[str] = []
        self.fmu = cls(guid=self.md.guid, unzipDirectory=extract(p),
                       modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=instance_name)
        if version == 2:
            self.fmu.instantiate(callbacks=None, loggingOn=True)
            quiet_debug(self.fmu)
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
            self.fmu.setInteger([self.vr["formulation"]], [3])
        else:
            self.fmu.instantiate(logMessage=self._log3, loggingOn=True)
            quiet_debug(self.fmu)
            self.fmu.enterInitializationMode(startTime=0.0)
            self.fmu.setInt64([self.vr["formulation"]], [3])
        for k, v in (params or {}).items():
            self._set([k], [v])
        self.fmu.exitInitializationMode()
        self._event_update()
        self.fmu.enterContinuousTimeMode()
        self.nx = self.md.numberOfContinuousStates
        self.nz = self.md.numberOfEventIndicators
        get_dx = self.fmu.getContinuousStateDerivatives if version == 3 else self.fmu.getDerivatives
        self.solver = CVodeSolver(nx=self.nx, nz=self.nz, get_x=self.fmu.getContinuousStates,
                                  set_x=self.fmu.setContinuousStates, get_dx=get_dx,
                                  get_z=self.fmu.getEventIndicators,
                                  get_nominals=self.fmu.getNominalsOfContinuousStates,
                                  set_time=self.fmu.setTime, input=_NoInput(), startTime=0.0,
                                  maxStep=max_step, relativeTolerance=rtol, maxNumSteps=100_000)
        self.t = 0.0
        self._out = [self.vr[n] for n in self.OUTPUTS]

    def _log3(self, env, status, category, message):
        self.messages.append(message.decode() if isinstance(message, bytes) else str(message))

    def _set(self, names, values):
        (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)([self.vr[n] for n in names], list(values))

    def _event_update(self) -> bool:
        """The event iteration; True when the FMU asks to terminate."""
        while True:
            r = self.fmu.newDiscreteStates() if self.version == 2 else self.fmu.updateDiscreteStates()
            need, terminate = r[0], r[1]
            if terminate or not need:
                return bool(terminate)

    def outputs(self) -> dict:
        vals = (self.fmu.getReal if self.version == 2 else self.fmu.getFloat64)(self._out)
        return dict(zip(self.OUTPUTS, vals))

    def states(self) -> list[float]:
        buf = (c_double * self.nx)()
        self.fmu.getContinuousStates(buf, self.nx)
        return list(buf)

    def step(self, tau, h: float) -> dict:
        """Integrates from self.t to self.t + h with the torques ``tau`` held; the outputs there."""
        self._set(["tau1", "tau2"], tau)
        t_end = self.t + h
        while self.t < t_end:
            self.solver.reset(self.t)
            state_event, _, t = self.solver.step(self.t, t_end)
            self.fmu.setTime(t)
            self.t = t
            if state_event:
                self.fmu.enterEventMode()
                if self._event_update():
                    raise SingularStop(t, " ".join(self.messages) or f"terminateSimulation at t = {t}")
                self.fmu.enterContinuousTimeMode()
        return self.outputs()

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


class MeFMU(FMU):
    """A Model Exchange FMU (the plant or the motors) behind the co-simulation interface of
    fivebar.fmu.FMU, so that fivebar.loop.ClosedLoop drives it like the other FMUs: its step(t, h)
    (fast_step) holds the inputs set at t, restarts fmpy's CVode there and integrates to t + h.
    The CVode relative tolerance is ``rtol``, or the FMU's own ``rtol`` parameter when None (the
    tolerance the co-simulation plant would use)."""

    MODEL_EXCHANGE = True

    def __init__(self, name: str, role: str, instance_name: str | None = None, fmi: int = 2,
                 rtol: float | None = None):
        super().__init__(name, role, instance_name=instance_name or f"{name}_me", fmi=fmi)
        self.rtol = rtol
        self.solver = None
        self.t = 0.0

    def exit_initialization(self) -> None:
        s = self.slave
        s.exitInitializationMode()
        if self._event_update():
            raise FMUError(f"{self.name} (Model Exchange) asked to terminate at initialization: {self.last_messages(2)}")
        s.enterContinuousTimeMode()
        md = self.md
        rtol = self.rtol if self.rtol is not None else float(self.get_value("rtol") if self.has("rtol") else 1e-8)
        get_dx = s.getContinuousStateDerivatives if self.fmi == 3 else s.getDerivatives
        self.solver = CVodeSolver(nx=md.numberOfContinuousStates, nz=md.numberOfEventIndicators,
                                  get_x=s.getContinuousStates, set_x=s.setContinuousStates, get_dx=get_dx,
                                  get_z=s.getEventIndicators, get_nominals=s.getNominalsOfContinuousStates,
                                  set_time=s.setTime, input=_NoInput(), startTime=self.t0,
                                  relativeTolerance=rtol, maxNumSteps=100_000)
        self.t = self.t0
        self.state = "running"

    def enter_initialization(self, start: float, stop: float | None, tolerance: float | None = None) -> None:
        self.t0 = start
        super().enter_initialization(start, stop, tolerance)

    def _event_update(self) -> bool:
        while True:
            r = self.slave.newDiscreteStates() if self.fmi == 2 else self.slave.updateDiscreteStates()
            if r[1] or not r[0]:
                return bool(r[1])

    def reset(self) -> None:
        self.solver = None
        super().reset()

    def _advance(self, t: float, h: float) -> int:
        """fmi2DoStep's status for the interval [t, t + h] integrated by CVode (2: the FMU asked
        to terminate at an event, 3: CVode failed)."""
        s = self.slave
        t_end = t + h
        self.t = t
        try:
            while self.t < t_end:
                self.solver.reset(self.t)
                state_event, _, tr = self.solver.step(self.t, t_end)
                s.setTime(tr)
                self.t = tr
                if state_event:
                    s.enterEventMode()
                    if self._event_update():
                        return 2
                    s.enterContinuousTimeMode()
        except Exception as e:  # CVode's failure or an FMU call raising
            _LOG_ME.append(f"{self.name}: {e}")
            return 3
        return 0

    def fast_step(self):
        return self._advance


_LOG_ME: list[str] = []
