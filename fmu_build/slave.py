"""The FMI 2.0 co-simulation slave wrapping ``model.simulator.Simulator`` (pythonfmu 0.7.0).

This file is a *template*: ``fmu_build.builder`` copies its source verbatim into the generated,
uniquely named slave script of each FMU and appends a subclass that sets the class attributes
(``MODEL_PACKAGE``, ``SCENE_FILE``, ``OUTPUTS``, ...). It therefore imports nothing but the
standard library and ``pythonfmu``; the physics package is imported by name at run time from
the FMU's own ``resources/`` folder (the builder vendors ``model`` there under a unique name).

It is also importable as ``fmu_build.slave`` and usable in-process (``MODEL_PACKAGE = "model"``,
an absolute ``SCENE_FILE``), which is how the tests compare the FMU with the plain simulator.

pythonfmu 0.7.0 facts this class works around (see ``pythonfmu-export/src/pythonfmu``):

* Any Python exception raised from a callback becomes ``fmi2Fatal``: the C++ side
  (``handle_py_exception``) logs ``"Fatal py exception encountered: [setReal] ...<repr>"`` and
  throws ``pythonfmu::fatal_error``; a setter's return value is ignored, so a Python setter
  cannot produce ``fmi2Error``. Before raising, the message naming the variable, the value and the
  accepted range is logged with status ``fmi2Error`` (and written to stderr, see the last point).
* ``handle_py_exception`` Py_DECREFs the instance, its class and its log queue without clearing
  the pointers, and ``fmi2FreeInstance`` decrefs them once more: a use-after-free that kills the
  host. ``_compensate_fatal`` adds the missing references just before any exception leaves a
  callback, so after the fatal status the host can free the instance (or even keep using it) and
  instantiate new ones in the same process.
* ``findClass`` re-executes this script on every ``fmi2Instantiate`` and leaks the classes it
  defines (a few kB per instance); it also decrefs the module's borrowed dict, which the leaked
  functions more than make up for. Nothing to do here, but keep module-level code free of side
  effects: it runs once per instance.
* At process exit the binary's static ``std::shared_ptr<PyState>`` is destroyed by the C++ exit
  handlers and then its ``__attribute__((destructor))`` assigns ``nullptr`` to the dead pointer:
  a double free ("free(): corrupted unsorted chunks", exit status 134) whenever the library is
  still loaded at exit. When the host is a Python program (fmpy, libcosimpy), ``_exit_guard``
  calls the binary's exported ``finalizePythonInterpreter()`` from a Python ``atexit`` handler,
  which empties the pointer in time; a C host should ``dlclose`` the FMU library before exiting
  (the unload order is right) -- see tests/fmu/test_fmu_c_host.py.
* Log messages reach the host only when it instantiated with ``loggingOn = fmi2True``
  (``PyLogger::log`` drops every message otherwise, errors included, and so the text of the
  ``fatal_error`` too), although FMI 2.0 has errors and discards reported to the logger whatever
  the debug-logging flag. With ``fmi2SetDebugLogging`` categories, only messages of a listed
  category pass (ours: ``logStatusError``, ``logStatusDiscard``, ``logStatusFatal``; none is
  sent as ``logAll``). ``_report`` therefore also writes every refusal, discard and fatal message
  to stderr, one line ``<instance name>: <status>: <message>``, whenever the slave runs inside
  the wrapper: ``fmpy simulate`` shows it without ``--debug-logging`` (with it, the message
  appears twice: the wrapper does not tell Python whether logging is on).
"""
from __future__ import annotations

import ctypes
import importlib
import operator
import sys
from fnmatch import fnmatchcase
from pathlib import Path

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

_STATE_MAGIC = b"AQSIM-FMU-STATE1"
_FMI_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}


_GUARDED_BINARIES: dict = {}


def _incref(obj) -> None:
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))


def _exit_guard(resources) -> None:
    """Empty the binary's static PyState pointer at Python exit (pythonfmu 0.7.0 double free)."""
    if not resources or not getattr(sys, "orig_argv", None):
        return  # no Python host: the interpreter belongs to the binary, which finalizes it
    import atexit
    import glob

    here = Path(resources).resolve().parent / "binaries"
    for lib in glob.glob(str(here / "linux64" / "*.so")) + glob.glob(str(here / "darwin64" / "*.dylib")):
        if lib in _GUARDED_BINARIES:
            continue
        try:
            handle = ctypes.CDLL(lib)  # also keeps the library loaded until exit
            handle.finalizePythonInterpreter.restype = None
        except (OSError, AttributeError):
            continue
        _GUARDED_BINARIES[lib] = handle
        atexit.register(handle.finalizePythonInterpreter)


_LOADS = ["anchor[[]*", "mainline.*", "edge.*", "net.*"]
# output groups of --outputs: fnmatch patterns on the structured names
OUTPUT_GROUPS = {"all": ["*"], "anchors": _LOADS, "knots": ["node[[]*", "knot[[]*"] + _LOADS}


def select_outputs(names, patterns) -> set:
    """Names of the outputs kept by ``patterns`` (None: all). Groups: ``all``, ``anchors``
    (``anchor[*]``, ``mainline.*``; for a net ``edge.*``, ``net.*``), ``knots`` (``node[*]`` or a
    net's ``knot[*]`` plus the anchors group); anything else is an fnmatch pattern on the
    structured name (``"node[*].position[3]"``)."""
    if not patterns:
        return set(names)
    globs = []
    for p in patterns:
        globs.extend(OUTPUT_GROUPS.get(p, [p.replace("[", "[[]")]))
    return {n for n in names if any(fnmatchcase(n, g) for g in globs)}


class AquamoorSlave(Fmi2Slave):
    """Generic slave; an FMU's generated subclass fills these in."""

    MODEL_PACKAGE = "model"       # import name of the (vendored) model package
    SCENE_FILE = "scene.toml"     # relative to resources/, or absolute
    OUTPUTS = None                # list of output patterns (see select_outputs) or None = all
    MODEL_NAME = None             # modelName shown by tools (modelIdentifier = class name)
    DESCRIPTION = "Lumped-mass mussel longline / fish net (aquamoor)"

    author = "aquamoor"
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # Created by the C++ wrapper (it passes `logger`), not by the builder or a Python test.
        self._embedded = "logger" in kwargs
        if self._embedded:
            _exit_guard(self.resources)
        try:
            self._set_up()
        except Exception as e:
            # fmi2Instantiate then returns NULL; the wrapper logs why only with logging on
            missing = (getattr(e, "name", None) or "").split(".")[0]
            hint = f" (the FMU runs in the host's Python, which needs {missing})" \
                if isinstance(e, ImportError) and missing in ("numpy", "scipy") else ""
            self._stderr(f"cannot instantiate: {type(e).__name__}: {e}{hint}", Fmi2Status.fatal)
            raise

    def _set_up(self) -> None:
        self.description = self.DESCRIPTION
        self._pkg = self._import_model()
        errors = importlib.import_module(self._pkg.__name__ + ".errors")
        self._SceneError, self._StepFailure = errors.SceneError, errors.StepFailure
        scene_mod = importlib.import_module(self._pkg.__name__ + ".scene")
        sim_mod = importlib.import_module(self._pkg.__name__ + ".simulator")
        scene_path = Path(self.SCENE_FILE)
        if not scene_path.is_absolute():
            scene_path = Path(self.resources or ".") / scene_path
        self.sim = sim_mod.Simulator(scene_mod.load_scene(scene_path))
        self._initialized = False
        self._start_time = 0.0
        self._values = {}
        self.specs = []
        specs = list(self.sim.variables())
        keep = select_outputs([s.name for s in specs if s.causality == "output"], self.OUTPUTS)
        for spec in specs:
            if spec.causality == "output" and spec.name not in keep:
                continue
            self._register(spec)
        # value reference -> name of each Real / Boolean output, for the getters' fast path,
        # and per type the plan of the last request (value references, index, their getter)
        self._output_names = {kind: {vr: v.name for vr, v in self.vars.items()
                                     if isinstance(v, kind) and v.causality == Fmi2Causality.output}
                              for kind in (Real, Boolean)}
        self._get_plans: dict[type, tuple] = {}
        start, stop, step = self.sim.default_experiment
        self.default_experiment = DefaultExperiment(start_time=start, stop_time=stop, step_size=step)

    # ------------------------------------------------------------------ set-up
    def _import_model(self):
        res = self.resources
        if res and Path(res, self.MODEL_PACKAGE.split(".")[0]).is_dir() and res not in sys.path:
            sys.path.insert(0, res)
        return importlib.import_module(self.MODEL_PACKAGE)

    def _register(self, spec):
        if spec.type not in _FMI_TYPES:
            raise TypeError(f"{spec.name}: unsupported type {spec.type!r}")
        causality = Fmi2Causality[spec.causality]
        if spec.causality == "parameter":
            variability = Fmi2Variability[spec.variability if spec.variability in ("fixed", "tunable") else "fixed"]
        elif spec.type == "Real" and spec.variability != "discrete":
            variability = Fmi2Variability.continuous
        else:
            variability = Fmi2Variability.discrete
        name = spec.name
        self.specs.append(spec)
        self._values[name] = spec.start
        if spec.causality == "output":
            getter, setter = (lambda: self._get_output(name)), None
        else:
            getter, setter = (lambda: self._get_known(name)), (lambda v: self._set(name, v))
        var = _FMI_TYPES[spec.type](name, causality=causality, variability=variability,
                                    description=spec.description, getter=getter, setter=setter)
        self.register_variable(var, nested=False)

    # ------------------------------------------------------- error reporting
    def _compensate_fatal(self) -> None:
        """Add the references pythonfmu's C++ side drops twice on a Python exception."""
        if self._embedded:
            _incref(self)
            _incref(type(self))
            _incref(self.log_queue)

    def _stderr(self, message: str, status: Fmi2Status) -> None:
        """One line ``<instance>: <status>: <message>`` on stderr, inside the wrapper only."""
        if not self._embedded:
            return
        line = "; ".join(part.strip() for part in message.splitlines() if part.strip())
        try:
            print(f"{self.instance_name}: {status.name}: {line}", file=sys.stderr, flush=True)
        except (AttributeError, OSError, ValueError):   # no usable stderr in this host
            pass

    def _report(self, message: str, status: Fmi2Status) -> None:
        """``message`` to the FMI log with ``status`` (category ``logStatus<Status>``) and, for a
        discard, an error or a fatal error, to stderr (pythonfmu drops it when logging is off)."""
        self.log(message, status)
        if status in (Fmi2Status.discard, Fmi2Status.error, Fmi2Status.fatal):
            self._stderr(message, status)

    def _fail(self, message: str, exc: BaseException, status=Fmi2Status.error):
        """Report ``message`` with ``status``, then let ``exc`` leave the callback (-> fmi2Fatal)."""
        if not getattr(exc, "_aquamoor_reported", False):
            self._report(message, status)
            self._compensate_fatal()
            try:
                exc._aquamoor_reported = True
            except AttributeError:
                pass
        raise exc

    def _guarded(self, what: str, func, *args):
        try:
            return func(*args)
        except self._SceneError as e:
            self._fail(f"{what}: {e}", e)
        except Exception as e:
            self._fail(f"{what}: unexpected {type(e).__name__}: {e}", e, Fmi2Status.fatal)

    # ------------------------------------------------------------ variables
    def _set(self, name, value):
        try:
            self.sim.set(name, value)
        except self._SceneError as e:
            self._fail(f"cannot set {name} = {value!r}: {e}", e)
        self._values[name] = value

    def _get_known(self, name):
        try:
            return self.sim.get(name)
        except Exception:
            return self._values[name]

    def _get_output(self, name):
        if not self._initialized:
            return self._values[name]
        return self.sim.get(name)

    def _check_setter_type(self, fmi_type: str, vrs, values) -> None:
        """A setter of the wrong FMI type names the variable, the value and its type."""
        for vr, v in zip(vrs, values):
            var = self.vars.get(vr)
            if var is not None and type(var).__name__ != fmi_type:
                spec_type = type(var).__name__
                err = TypeError(f"{var.name} = {v!r} is refused: accepted a {spec_type.lower()} value "
                                f"(fmi2Set{fmi_type} called on a {spec_type} variable)")
                self._fail(f"cannot set {var.name}: {err}", err)

    def set_real(self, vrs, values):
        self._check_setter_type("Real", vrs, values)
        return self._guarded("fmi2SetReal", super().set_real, vrs, values)

    def get_real(self, vrs):
        got = self._outputs_by_position(Real, vrs) if self._initialized else None
        return got if got is not None else self._guarded("fmi2GetReal", super().get_real, vrs)

    def _outputs_by_position(self, kind: type, vrs) -> list | None:
        """The values of outputs ``vrs`` of FMI type ``kind``, or None for the general path.

        Outputs only (fmpy records every output every step: 1197 on Cascapedia): one C call
        reads them all (an itemgetter of their positions in the outputs' values, kept while a
        host asks for the same value references, as recorders do every step, and the outputs
        keep their index) instead of pythonfmu's getter chain (0.5 us a variable); the values
        are Python floats and bools already (the outputs')."""
        view = self.sim.output_view()           # a model.variables.OutputValues
        plan = self._get_plans.get(kind)
        if plan is None or plan[1] is not view.index or plan[0] != vrs:
            names = self._output_names[kind]
            if not vrs or any(vr not in names or names[vr] not in view.index for vr in vrs):
                # a parameter or an input among them, an output this scene did not compute
                # (or nothing asked): the general path
                return None
            plan = self._get_plans[kind] = (list(vrs), view.index,
                                            operator.itemgetter(*(view.index[names[vr]] for vr in vrs)))
        got = plan[2](view.values)
        return list(got) if len(vrs) > 1 else [got]

    def set_integer(self, vrs, values):
        self._check_setter_type("Integer", vrs, values)
        return self._guarded("fmi2SetInteger", super().set_integer, vrs, values)

    def get_integer(self, vrs):
        return self._guarded("fmi2GetInteger", super().get_integer, vrs)

    def set_boolean(self, vrs, values):
        self._check_setter_type("Boolean", vrs, values)
        return self._guarded("fmi2SetBoolean", super().set_boolean, vrs, values)

    def get_boolean(self, vrs):
        got = self._outputs_by_position(Boolean, vrs) if self._initialized else None
        return got if got is not None else self._guarded("fmi2GetBoolean", super().get_boolean, vrs)

    def set_string(self, vrs, values):
        self._check_setter_type("String", vrs, values)
        return self._guarded("fmi2SetString", super().set_string, vrs, values)

    def get_string(self, vrs):
        return self._guarded("fmi2GetString", super().get_string, vrs)

    # ------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = float(start_time)

    def exit_initialization_mode(self):
        def init():
            self.sim.initialize(self._start_time)
            self._initialized = True
        try:
            init()
        except self._StepFailure as e:
            self._fail(f"initialization failed: {e}", e)
        except self._SceneError as e:
            self._fail(f"initialization refused: {e}", e)
        except Exception as e:
            self._fail(f"initialization: unexpected {type(e).__name__}: {e}", e, Fmi2Status.fatal)

    def do_step(self, current_time, step_size):
        try:
            self.sim.advance(current_time, step_size)
        except self._StepFailure as e:
            self._report(f"doStep({current_time:.9g}, {step_size:.9g}) discarded: {e}", Fmi2Status.discard)
            return False
        except Exception as e:
            self._fail(f"doStep: unexpected {type(e).__name__}: {e}", e, Fmi2Status.fatal)
        return True

    # -------------------------------------------------------------- FMU state
    def _get_fmu_state(self):
        def get():
            flags = b"\x01" if self._initialized else b"\x00"
            body = self.sim.get_state() if self._initialized else b""
            return _STATE_MAGIC + flags + bytes(body)
        return self._guarded("fmi2GetFMUstate", get)

    def _set_fmu_state(self, state):
        def put():
            state_ = bytes(state)
            if not state_.startswith(_STATE_MAGIC):
                raise ValueError("not an aquamoor FMU state")
            initialized = state_[len(_STATE_MAGIC)] == 1
            if initialized:
                self.sim.set_state(state_[len(_STATE_MAGIC) + 1:])
            self._initialized = initialized
        return self._guarded("fmi2SetFMUstate", put)

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return bytes(state)
