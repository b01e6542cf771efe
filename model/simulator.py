"""The plain physics object a host drives: parameters, inputs, outputs, ``advance(t, dt)``.

FMI-free (see ``model/simulator_api.md``); ``fmu_build`` wraps it in a pythonfmu slave.
"""
from __future__ import annotations

import copy
import io
import json
import math
import tomllib
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from model.equilibrium import static_equilibrium
from model.errors import SceneError, StepFailure
from model.kinds import kind_of, make_system
from model.scene.loader import scene_from_dict
from model.scene.types import Scene
from model.solvers import make_solver
from model.variables import OutputValues, VariableSpec


class Simulator:
    """One scene (longline or net): set parameters, ``initialize()``, then ``advance`` and read
    outputs."""

    def __init__(self, scene: Scene) -> None:
        self.base_scene = scene
        self.scene = scene
        self._raw = tomllib.loads(scene.source) if scene.source else None
        self.kind = kind = kind_of(scene)
        self._specs = (kind.parameter_specs(scene, self._raw) if self._raw else []) + \
            kind.input_specs(scene) + kind.output_specs(scene)
        self._by_name = {v.name: v for v in self._specs}
        self._values: dict[str, Any] = {v.name: v.start for v in self._specs if v.causality != "output"}
        self._overrides: dict[str, Any] = {}
        self._pending: SceneError | None = None
        self.system = None
        self.solver = None
        self.t = 0.0
        self._outputs: Mapping[str, Any] = {}       # an OutputValues after initialize
        e = scene.experiment
        self.default_experiment = (e.start, e.stop, e.step)
        self.static_result = None

    # ------------------------------------------------------------------ variables
    def variables(self) -> list[VariableSpec]:
        return list(self._specs)

    def set(self, name: str, value: Any) -> None:
        spec = self._by_name.get(name)
        if spec is None or spec.causality == "output":
            raise SceneError(name, value, "a parameter or input of this scene")
        value = self._check_type(spec, value)
        if spec.causality == "parameter":
            if self.system is not None:
                raise SceneError(name, value, "changes before initialization only (fixed parameter)")
            trial = dict(self._overrides, **{name: value})
            try:
                self.scene = self._scene_with(trial, name, value)
                self._pending = None
            except SceneError as exc:
                if exc.detail_key in self._target_keys(name) and not exc.cross_field:
                    raise
                # a cross-field rule (e.g. wave.height > 0 once wave.theory is set): hosts set
                # parameters in any order, so it is checked again at initialization
                self._pending = exc
            self._overrides = trial
            self._values[name] = value
        else:
            self._values[name] = value
            if self.system is not None:
                self._apply_inputs()

    def get(self, name: str) -> Any:
        spec = self._by_name.get(name)
        if spec is None:
            raise SceneError(name, None, "a variable of this scene")
        if spec.causality == "output":
            return self._outputs.get(name, spec.start)
        return self._values[name]

    @staticmethod
    def _check_type(spec: VariableSpec, value: Any) -> Any:
        if spec.type == "Real":
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise SceneError(spec.name, value, "a real number")
            value = float(value)
            if spec.range is not None:    # the scene key's range, open bounds as the loader has them
                ok = spec.range.contains(value)
                rng = spec.range
                if rng.lo_open:
                    text = (f"> {rng.lo:g}" if rng.hi is None else f"in ({rng.lo:g}, {rng.hi:g}]")
                else:
                    text = (f"in [{'-inf' if rng.lo is None else f'{rng.lo:g}'}, "
                            f"{'inf' if rng.hi is None else f'{rng.hi:g}'}]")
            else:
                ok = (spec.min is None or value >= spec.min) and (spec.max is None or value <= spec.max)
                text = (f"in [{'-inf' if spec.min is None else f'{spec.min:g}'}, "
                        f"{'inf' if spec.max is None else f'{spec.max:g}'}]")
            if not math.isfinite(value) or not ok:
                raise SceneError(spec.name, value, f"a finite real {text} {spec.unit}".rstrip())
            return value
        if spec.type == "Boolean":
            if isinstance(value, (bool, np.bool_)) or (isinstance(value, (int, np.integer)) and value in (0, 1)):
                return bool(value)
            raise SceneError(spec.name, value, "true or false")
        if spec.type == "String":
            if not isinstance(value, str):
                raise SceneError(spec.name, value, "a string")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, np.integer, float, np.floating)) \
                or not float(value).is_integer():
            raise SceneError(spec.name, value, "an integer" + ("" if spec.min is None else f" >= {spec.min:g}"))
        value = int(value)
        if (spec.min is not None and value < spec.min) or (spec.max is not None and value > spec.max):
            lo = "-inf" if spec.min is None else f"{spec.min:g}"
            hi = "inf" if spec.max is None else f"{spec.max:g}"
            raise SceneError(spec.name, value, f"an integer in [{lo}, {hi}]")
        return value

    def _scene_with(self, overrides: dict[str, Any], name: str, value: Any) -> Scene:
        raw = copy.deepcopy(self._raw)
        for pname, v in overrides.items():
            spec = self._by_name[pname]
            for target in spec.targets:
                node = raw
                for key in target[:-1]:
                    node = node.setdefault(key, {}) if isinstance(key, str) else node[key]
                for key, source in spec.fills:       # the scene's alternatives: the spec says
                    node.setdefault(key, self._values.get(source, 0.0))
                for key in spec.replaces:
                    node.pop(key, None)
                node[target[-1]] = v
        try:
            base = self.base_scene.base_dir
            return scene_from_dict(raw, source=self.base_scene.source,
                                   base_dir=None if base is None else Path(base))
        except SceneError as exc:
            err = SceneError(name, value, exc.accepted,
                             detail=f"scene key {exc.path}" + (f"; {exc.detail}" if exc.detail else ""),
                             cross_field=exc.cross_field)
            err.detail_key = exc.path
            raise err from None

    def _target_keys(self, name: str) -> set[str]:
        keys = set()
        for target in self._by_name[name].targets:
            parts = []
            for k in target:
                if isinstance(k, int):
                    parts[-1] += f"[{k + 1}]"      # scene error paths are 1-based
                else:
                    parts.append(k)
            keys.add(".".join(parts))
        return keys

    # Driven supports, kept by _apply_inputs and advance: (system, largest accepted jump [m],
    # {support index: position [m] at the current communication point}).
    _support_track: tuple | None = None

    def _driven_inputs(self) -> dict[int, tuple[str, np.ndarray, np.ndarray]]:
        """Driven supports: index -> (name, input position [m], input velocity [m/s])."""
        out = {}
        for i, a in enumerate(self.system.supports.sets):
            if a.driven:
                pos = np.array([self._values[f"{a.name}.position[{c + 1}]"] for c in range(3)], float)
                vel = np.array([self._values[f"{a.name}.velocity[{c + 1}]"] for c in range(3)], float)
                out[i] = (a.name, pos, vel)
        return out

    def _apply_inputs(self) -> None:
        sysm = self.system
        sc = self.scene
        if sc.current.input:
            sysm.set_current(self._values["current.speed"], self._values["current.direction"])
        driven = self._driven_inputs()
        for i, (_, pos, vel) in driven.items():   # first-order hold over the step
            sysm.set_driven(i, pos, vel, self.t)
        track = self._support_track
        if driven and (track is None or track[0] is not sysm):
            # a new system: the supports start where the inputs put them now. At every
            # communication point a support continues from its new input position, so a jump
            # of that input is an instantaneous displacement, whatever the step. One longer than
            # all the scene's lines together (unstretched) no mooring can follow: the segment at
            # the support would at once be longer than every line. It is a unit, sign or frame
            # error of the host (mm for m, an absolute position for an offset), not a motion: a
            # vessel moves metres per step. The velocity input is held to the same bound.
            bound = float(np.sum(sysm.structure.seg.L0))
            self._support_track = (sysm, bound, {i: pos.copy() for i, (_, pos, _) in driven.items()})

    def _check_support_jumps(self, t: float, dt: float) -> None:
        """Refuse (``StepFailure``: the host may retry with other inputs) a driven support whose
        position input jumps, or whose velocity input moves it within the step of ``dt`` [s],
        by more than the scene's total line length [m] (see ``_apply_inputs``)."""
        track = self._support_track
        if track is None or track[0] is not self.system:
            return
        _, bound, held = track
        for i, (name, pos, vel) in self._driven_inputs().items():
            for c in range(3):
                jump = pos[c] - held[i][c]
                if abs(jump) > bound:
                    raise StepFailure(t, f"{name}.position[{c + 1}]",
                                      f"the input jumps by {jump:.6g} m (from {held[i][c]:.6g} m to "
                                      f"{pos[c]:.6g} m) at the start of a {dt:.6g} s step; accepted at "
                                      f"most {bound:.6g} m per communication step (the scene's total "
                                      f"line length: no mooring follows a larger jump)")
                if abs(vel[c]) * dt > bound:
                    raise StepFailure(t, f"{name}.velocity[{c + 1}]",
                                      f"the input {vel[c]:.6g} m/s moves the support by {vel[c] * dt:.6g} m "
                                      f"within the {dt:.6g} s step; accepted at most {bound:.6g} m per "
                                      f"communication step (the scene's total line length)")

    # ------------------------------------------------------------------ running
    def initialize(self, t0: float = 0.0) -> None:
        if self._pending is not None:
            try:
                self.scene = self._scene_with(self._overrides, "<parameters>", None)
            except SceneError as exc:
                owner = next((n for n in self._overrides if exc.detail_key in self._target_keys(n)), None)
                if owner is None:   # a rule across fields: name every parameter that was set
                    given = ", ".join(f"{n} = {v!r}" for n, v in self._overrides.items())
                    raise SceneError(exc.detail_key, None, exc.accepted,
                                     detail=f"with the parameters {given}; {exc}") from None
                raise SceneError(owner, self._overrides[owner], exc.accepted,
                                 detail=f"scene key {exc.detail_key}") from None
            self._pending = None
        theory = self.scene.wave.theory
        for name, value in self._overrides.items():
            used_by = self._by_name[name].theories
            if used_by and theory not in used_by:
                raise SceneError(name, value, f"a parameter of wave.theory {' or '.join(map(repr, used_by))} "
                                 f"only; the scene's wave.theory is {theory!r} (set wave.theory too)")
        self.kind = kind_of(self.scene)
        self.system = make_system(self.scene)
        self.t = t0         # before the inputs: a driven support's hold starts at t0
        self._apply_inputs()
        x = self.system.initial_state()
        if self.scene.init_static:
            x, self.static_result = static_equilibrium(self.system, t0, x)
        self._make_solver(x)
        self._outputs = self.kind.compute_outputs(self.system, self.solver.x, self.t)

    def _make_solver(self, x: np.ndarray) -> None:
        s = self.scene.solver
        opts: dict[str, Any] = dict(rtol=s.rtol, atol=s.atol, max_step=s.max_step)
        if s.method == "sdirk":
            opts["newton_refresh"] = s.newton_refresh
            if s.newton_tol > 0:
                opts["newton_tol"] = s.newton_tol
            if s.fixed_step > 0:
                opts["fixed_step"] = s.fixed_step
        self.solver = make_solver(s.method, self.system, self.t, x, **opts)

    def advance(self, t: float, dt: float) -> None:
        if self.system is None:
            self.initialize(t)
        if dt <= 0:
            return
        self._check_support_jumps(t, dt)
        # the outputs reuse an evaluation made during this advance at its final state (a
        # solver that projects the state, e.g. renormalised quaternions, evaluates f there),
        # never one from before it (the inputs were set since)
        self.system.forget_evaluation()
        self._advance_with_retry(t + dt)
        self.t = t + dt
        if self.system.reuse_distance > 0:
            # the outputs from the sea at the final state itself, not one kept from a Newton
            # iterate (``wave.reuse_phase``): as after a restore, which evaluates it afresh
            self.system.forget_evaluation()
        self._outputs = self.kind.compute_outputs(self.system, self.solver.x, self.t)
        track = self._support_track
        if track is not None and track[0] is self.system:   # where the supports are now
            for i, (_, pos, vel) in self._driven_inputs().items():
                track[2][i] = pos + vel * dt          # first-order hold

    def _advance_with_retry(self, t_end: float) -> None:
        """Advance the solver to t_end; on failure retry from the same state with internal steps
        capped at 1/10 and 1/100 of the interval, then give up with where and why.

        Never leaves a NaN state behind: on final failure the solver is put back where it was.
        """
        saved = self.solver.get_state()
        discrete = self.system.discrete_state()
        span = t_end - self.solver.t
        failure: StepFailure | None = None
        for cap in (None, span / 10.0, span / 100.0):
            if cap is not None:
                self.solver.set_state(saved)
                self.system.set_discrete_state(discrete)
                self.solver.max_step = min(self.scene.solver.max_step, cap)
                self.solver.h_abs = min(self.solver.h_abs, cap)
            try:
                self.solver.advance(t_end)
                failure = None
                break
            except StepFailure as exc:
                failure = exc
            except (FloatingPointError, np.linalg.LinAlgError, RuntimeError) as exc:
                failure = StepFailure(self.solver.t, "solver", str(exc))
        self.solver.max_step = self.scene.solver.max_step
        if failure is not None:
            self.solver.set_state(saved)
            self.system.set_discrete_state(discrete)
            raise failure
        x = self.solver.x
        if not np.all(np.isfinite(x)):
            bad = int(np.flatnonzero(~np.isfinite(x))[0])
            self.solver.set_state(saved)
            self.system.set_discrete_state(discrete)
            raise StepFailure(t_end, self.system.component_name(bad), "state is not finite")

    @property
    def x(self) -> np.ndarray:
        return self.solver.x

    def outputs(self) -> dict[str, Any]:
        out = self._outputs
        return out.as_dict() if isinstance(out, OutputValues) else dict(out)

    def output_view(self) -> Mapping[str, Any]:
        """The outputs of the last ``initialize``/``advance``, read-only and not copied (an FMU
        reads hundreds of them per step): an ``OutputValues`` (its ``values`` by position in its
        ``index``, the same index for every step of this system); a later ``advance`` makes a
        new one."""
        out = self._outputs
        return out if isinstance(out, OutputValues) else MappingProxyType(out)

    # ------------------------------------------------------------------ state
    def get_state(self) -> bytes:
        arrays = {"t": np.array(self.t)}
        for k, v in self.system.discrete_state().items():
            arrays[f"discrete.{k}"] = np.asarray(v)
        for k, v in self.solver.get_state().items():
            arrays[f"solver.{k}"] = np.asarray(v)
        meta = json.dumps({"values": self._values, "overrides": self._overrides,
                           "solver_none": [k for k, v in self.solver.get_state().items() if v is None]})
        buf = io.BytesIO()
        np.savez(buf, __meta__=np.frombuffer(meta.encode(), dtype=np.uint8), **{
            k: v for k, v in arrays.items() if v.dtype != object})
        return buf.getvalue()

    def set_state(self, state: bytes) -> None:
        with np.load(io.BytesIO(state), allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        meta = json.loads(bytes(data.pop("__meta__")).decode())
        if self.system is None or meta["overrides"] != self._overrides:
            # rebuild this instance with the state's parameters
            self.system, self.scene, self._overrides, self._pending = None, self.base_scene, {}, None
            for name, v in meta["overrides"].items():
                self.set(name, v)
            self.initialize(float(data["t"]))
        self._values.update(meta["values"])
        self._apply_inputs()
        self.t = float(data["t"])
        self.system.set_discrete_state({k[len("discrete."):]: v for k, v in data.items()
                                        if k.startswith("discrete.")})
        st = {k[len("solver."):]: (v if v.ndim else v[()]) for k, v in data.items() if k.startswith("solver.")}
        for k in meta["solver_none"]:
            st[k] = None
        self.solver.set_state(st)
        self._outputs = self.kind.compute_outputs(self.system, self.solver.x, self.t)
