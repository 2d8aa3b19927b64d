"""``crobots sweep``: one cell's verification over a grid of parameters.

Each case of the grid runs the in-memory job of ``crobots verify`` on one
cell (:func:`run_case`: plan, certified check of the planned motion,
simulation and its check; no report folder) with a few settings changed:

========================  ==================================================
``payload`` (kg)          the robot's payload point mass (a ``spec:`` robot),
                          or with ``payload_name`` (``--payload NAME``) the
                          mass of that one of the cell's ``payloads:`` (any
                          robot; its inertia scaled with the mass)
``speed`` (in (0, 1])     a factor on every instruction's speed override
``tcp_speed_scale`` (>0)  a factor on every move's ``tcp_speed_mm_s``
``wn`` (rad/s, > 0)       the controller's natural frequency, every joint
                          (Kp = wn², Kv = 2 ζ wn; the cell's ki, ζ are kept)
``ki`` (1/s³, >= 0)       the controller's integral gain, every joint
========================  ==================================================

A parameter is ``name=a:b:n`` (n values from a to b, both included, as
``numpy.linspace``) or ``name=v1,v2,...``; the cases are the cartesian
product of every ``--over`` (the first parameter varies slowest).

Cases are independent: a case that fails (a payload the robot cannot hold,
a controller loop that is unstable at that wn, a collision) is a row with
its verdict and one-line reason, never the end of the sweep. Verdicts:
``safe``; ``unsafe`` (a failed check, or a controller setting the stability
check refuses); ``error`` (any other refusal of that case's input).

Backends (:func:`run_sweep`): Ray (``pip install crobots_drake[ray]``) when
importable, on a local Ray started for the sweep (no dashboard, bound to
127.0.0.1) or an existing cluster (``address``); else a process pool
(spawn). Each worker keeps the sessions it built (one Drake scene per cell,
program and payload) and the plans of each speed: a worker never builds the
same plant twice (:data:`_WORKER_CACHE`).
"""

import dataclasses
import itertools
import math
import time
from pathlib import Path

import numpy as np

from crobots_drake.errors import (
    BadInputError, CheckFailedError, ConfigError, CrobotsError)

#: The sweep parameters: name -> (unit, lower bound, lower bound included,
#: upper bound or None).
PARAMETERS = {
    "payload": ("kg", 0.0, True, None),
    "speed": ("fraction", 0.0, False, 1.0),
    "tcp_speed_scale": ("factor", 0.0, False, None),
    "wn": ("rad/s", 0.0, False, None),
    "ki": ("1/s³", 0.0, True, None),
}

#: Largest number of cases of one sweep (a typo like 0:1:10000 in two
#: parameters is refused before any work).
MAX_CASES = 10000

#: The columns of a row, in order, after the parameters.
RESULT_COLUMNS = ("verdict", "reason", "cycle_time_s", "min_clearance_m",
                  "simulated_min_clearance_m", "peak_torque_fraction",
                  "peak_torque_fraction_planned", "peak_torque_fraction_simulated",
                  "max_tracking_error")

BACKENDS = ("ray", "pool")


# -- the grammar -------------------------------------------------------------------


def _number(text, arg):
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"--over {arg}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ConfigError(f"--over {arg}: {text!r} is not a finite number")
    return value


def parse_parameter(arg):
    """One ``--over`` argument: ``(name, values)``.

    ``name=a:b:n`` gives ``numpy.linspace(a, b, n)`` (n >= 1 whole; n = 1
    needs a = b); ``name=v1,v2,...`` the values as written. Each value is
    checked against the parameter's range (:data:`PARAMETERS`).

    Raises
    ------
    ConfigError
        Naming the argument: an unknown name, a malformed range, NaN, n < 1,
        a value out of range, a repeated value.
    """
    name, eq, spec = str(arg).partition("=")
    name = name.strip()
    if not eq or not name or not spec.strip():
        raise ConfigError(f"--over {arg}: expected name=a:b:n or name=v1,v2,... "
                          f"(names: {', '.join(PARAMETERS)})")
    if name not in PARAMETERS:
        raise ConfigError(f"--over {arg}: unknown parameter {name!r} "
                          f"(known: {', '.join(PARAMETERS)})")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise ConfigError(f"--over {arg}: a range is a:b:n (start, stop, count)")
        a, b = _number(parts[0], arg), _number(parts[1], arg)
        try:
            n = int(parts[2])
        except ValueError:
            raise ConfigError(f"--over {arg}: count {parts[2]!r} is not a whole "
                              f"number") from None
        if n < 1:
            raise ConfigError(f"--over {arg}: count {n} must be at least 1")
        if n == 1 and a != b:
            raise ConfigError(f"--over {arg}: a count of 1 needs start = stop")
        if n > MAX_CASES:
            raise ConfigError(f"--over {arg}: count {n} is above {MAX_CASES}")
        values = [float(v) for v in np.linspace(a, b, n)]
    else:
        values = [_number(v.strip(), arg) for v in spec.split(",")]
    if len(set(values)) != len(values):
        raise ConfigError(f"--over {arg}: a value is repeated")
    unit, low, low_in, high = PARAMETERS[name]
    for v in values:
        if v < low or (v == low and not low_in) or (high is not None and v > high):
            span = (f"{'[' if low_in else '('}{low:g}, "
                    f"{'∞)' if high is None else f'{high:g}]'}")
            raise ConfigError(f"--over {arg}: {name}={v:g} is outside {span} ({unit})")
    return name, values


def parse_over(args):
    """Every ``--over`` argument: a dict name -> values, in the order given.

    Raises
    ------
    ConfigError
        A bad argument (see :func:`parse_parameter`), a name given twice,
        no argument, more than :data:`MAX_CASES` cases.
    """
    over = {}
    for arg in args:
        name, values = parse_parameter(arg)
        if name in over:
            raise ConfigError(f"--over {arg}: {name} is given twice")
        over[name] = values
    if not over:
        raise ConfigError("--over: give at least one parameter (name=a:b:n or name=v1,...)")
    count = math.prod(len(v) for v in over.values())
    if count > MAX_CASES:
        raise ConfigError(f"--over: {count} cases, above {MAX_CASES}")
    return over


def grid(over):
    """The cases of ``over``: a list of dicts name -> value (cartesian
    product, the first parameter varying slowest)."""
    names = list(over)
    return [dict(zip(names, combo)) for combo in itertools.product(*over.values())]


# -- one case --------------------------------------------------------------------------

#: Per process: sessions by (workcell, program, payload), the resolved
#: program of each, and plans by (session key, speed, tcp_speed_scale).
_WORKER_CACHE = {"sessions": {}, "plans": {}}
_MAX_PLANS = 64


def clear_worker_cache():
    """Forgets the sessions and plans this process keeps (tests, benchmarks)."""
    _WORKER_CACHE["sessions"].clear()
    _WORKER_CACHE["plans"].clear()


def _with_payload(cell, payload, name=None):
    """The Workcell with a payload mass set (kg); a new value.

    ``name`` None: the spec robot's payload point mass. ``name``: the mass of
    the cell's payload ``name`` (``payloads:``), whose inertia about its
    centre of mass, when given, is scaled by the same factor (the same body
    of another density: I = m ∫ρ̂ r², linear in m), its centre of mass and
    geometry kept.
    """
    robot = cell.config.robot
    payloads = cell.config.payloads
    if name is None:
        if robot.spec is None:
            hint = (f"; or sweep the mass of one of the cell's payloads with --payload NAME "
                    f"({', '.join(payloads)})" if payloads else "")
            raise ConfigError(f"{cell.where('robot')}: payload sweeps need a robot "
                              f"'spec:' (this cell's robot is a "
                              f"{'library model' if robot.model else 'robot file'}){hint}")
        spec = dataclasses.replace(robot.spec, payload=float(payload))
        config = dataclasses.replace(cell.config, robot=dataclasses.replace(robot, spec=spec))
        return dataclasses.replace(cell, config=config)
    if name not in payloads:
        known = ", ".join(payloads) if payloads else "none"
        raise ConfigError(f"{cell.where('payloads')}: --payload {name}: the cell has no "
                          f"payload {name!r} (its payloads: {known})")
    load = payloads[name]
    inertia = load.inertia
    if inertia is not None:
        if not load.mass > 0:
            raise ConfigError(f"{cell.where('payloads', name, 'inertia')}: --payload {name}: "
                              f"an inertia with mass {load.mass:g} kg cannot be scaled to "
                              "the swept masses; give the payload a mass > 0")
        inertia = [float(i) * float(payload) / load.mass for i in inertia]
    payloads = dict(payloads)
    payloads[name] = dataclasses.replace(load, mass=float(payload), inertia=inertia)
    config = dataclasses.replace(cell.config, payloads=payloads)
    return dataclasses.replace(cell, config=config)


def _carries(program, name):
    """True when some instruction of the resolved ``program`` picks up ``name``."""
    return any(getattr(ins, "payload", None) == name for ins in program.instructions)


def _session(workcell, program, payload, payload_name=None):
    """The worker's session of (cell, program, payload), built once."""
    key = (str(workcell), None if program is None else str(program), payload, payload_name)
    cache = _WORKER_CACHE["sessions"]
    if key not in cache:
        from crobots_drake.pipeline.plan import resolve
        from crobots_drake.pipeline.session import open_session
        from crobots_drake.workcell.config import load_workcell
        cell = load_workcell(workcell)
        if payload is not None:
            cell = _with_payload(cell, payload, payload_name)
        session = open_session(workcell=cell, program=program)
        resolved = resolve(session)
        if payload_name is not None and not _carries(resolved, payload_name):
            raise ConfigError(f"{session.program_path}: --payload {payload_name}: the "
                              f"program never picks it up (no 'payload: {payload_name}'): "
                              "its mass would change nothing")
        cache[key] = (session, resolved)
    return key, cache[key]


def _scaled_program(program, speed, tcp_speed_scale):
    """The resolved program with every speed override times ``speed`` and
    every TCP speed limit times ``tcp_speed_scale`` (a new Program)."""
    from crobots_drake.program import MIN_SPEED
    instructions = []
    for ins in program.instructions:
        changes = {}
        if speed != 1.0:
            s = ins.speed * speed
            if s < MIN_SPEED:
                raise ConfigError(f"{ins.where}: speed {ins.speed:g} x {speed:g} = {s:.3g} "
                                  f"is below the smallest override {MIN_SPEED:g}")
            changes["speed"] = s
        if tcp_speed_scale != 1.0 and ins.tcp_speed is not None:
            changes["tcp_speed"] = ins.tcp_speed * tcp_speed_scale
        instructions.append(dataclasses.replace(ins, **changes) if changes else ins)
    return dataclasses.replace(program, instructions=instructions)


def _planned(key, session, program, speed, tcp_speed_scale):
    """(timed, planned check) of the worker's session at this speed, cached."""
    from crobots_drake.pipeline.check import check_planned
    from crobots_drake.pipeline.plan import plan
    plans = _WORKER_CACHE["plans"]
    pkey = (key, speed, tcp_speed_scale)
    if pkey not in plans:
        if len(plans) >= _MAX_PLANS:
            plans.pop(next(iter(plans)))
        timed = plan(session, _scaled_program(program, speed, tcp_speed_scale))
        checked = check_planned(session, timed) if timed.ok else None
        plans[pkey] = (timed, checked)
    return plans[pkey]


def _finite(x):
    return None if x is None or not math.isfinite(x) else float(x)


#: How simulate names the gain flags in a message (replaced by the case's values).
_FLAG_PREFIX = "--wn/--kp/--kv/--ki ("


def _controller(session, values):
    """(config, overridden) with the case's wn / ki, or (None, ()) for the cell's."""
    from crobots_drake.pipeline.simulate import controller_config
    overrides = {k: [values[k]] for k in ("wn", "ki") if k in values}
    if not overrides:
        return None, frozenset()
    return controller_config(session, overrides)


def run_case(*, workcell, program=None, values, payload_name=None):
    """Runs one case: the in-memory ``crobots verify`` of a cell with ``values``.

    Parameters
    ----------
    workcell : path
        The work cell folder (or its workcell.yaml).
    program : path, optional
        Default: the cell's program.yaml.
    values : dict of str to float
        The case's parameters (:data:`PARAMETERS`); missing ones keep the cell's.
    payload_name : str, optional
        The cell's payload whose mass ``values["payload"]`` is (default: the
        spec robot's payload point mass).

    Returns
    -------
    dict
        The row: the parameter values, then :data:`RESULT_COLUMNS`: verdict
        (``safe``/``unsafe``/``error``), reason (one line, "" when safe),
        cycle time (s), minimum clearance planned and simulated (m), peak
        torque fraction (max over joints of planned and simulated, and each),
        maximum tracking error (max over joints, rad or m). Values that were
        not reached are None.
    """
    from crobots_drake.pipeline.simulate import resolve_controller, simulate_program
    row = dict(values)
    row.update({c: None for c in RESULT_COLUMNS})
    row["reason"] = ""
    unknown = sorted(set(values) - set(PARAMETERS))
    if unknown:
        raise ValueError(f"unknown sweep parameters {unknown}; known: {list(PARAMETERS)}")
    try:
        payload = values.get("payload")
        key, (session, program_resolved) = _session(
            Path(workcell), program, None if payload is None else float(payload),
            payload_name)
        config, overridden = _controller(session, values)
        try:
            if config is not None:
                resolve_controller(session=session, config=config, overridden=overridden)
        except ConfigError as e:   # e.g. a loop the stability check refuses
            text = str(e)
            if text.startswith(_FLAG_PREFIX):   # the flags are the sweep's values here
                text = text.split("): ", 1)[-1]
            gains = ", ".join(f"{k}={values[k]:g}" for k in ("wn", "ki") if k in values)
            row.update(verdict="unsafe", reason=_line(f"controller at {gains}: {text}"))
            return row
        timed, checked = _planned(key, session, program_resolved,
                                  float(values.get("speed", 1.0)),
                                  float(values.get("tcp_speed_scale", 1.0)))
        if not timed.ok:
            row.update(verdict="unsafe", reason=_line(timed.failure))
            return row
        robot = session.scene.robot
        planned_fraction = max(
            (max(i.peak_torque) for i in checked.instructions if i.peak_torque), default=0.0)
        row.update(cycle_time_s=float(checked.cycle_time),
                   min_clearance_m=_finite(checked.min_clearance),
                   peak_torque_fraction_planned=float(planned_fraction))
        sim = simulate_program(session=session, cycle=timed.cycle, config=config,
                               planned=checked, overridden=overridden)
        if sim.metrics:
            names = list(robot.joint_names)
            row["peak_torque_fraction_simulated"] = float(max(
                sim.metrics[n]["peak_torque_fraction"] for n in names))
            row["max_tracking_error"] = float(max(sim.metrics[n]["max_error"] for n in names))
        if sim.check is not None:
            row["simulated_min_clearance_m"] = _finite(sim.check.min_clearance)
        fractions = [f for f in (row["peak_torque_fraction_planned"],
                                 row["peak_torque_fraction_simulated"]) if f is not None]
        row["peak_torque_fraction"] = max(fractions)
        problem = _problem(checked, sim)
        row.update(verdict="safe" if problem is None else "unsafe", reason=problem or "")
    except CheckFailedError as e:
        row.update(verdict="unsafe", reason=_line(e))
    except BadInputError as e:
        row.update(verdict="error", reason=_line(e))
    except CrobotsError as e:
        row.update(verdict="error", reason=_line(e))
    return row


def _line(text):
    return " ".join(str(text).split())


def _problem(checked, sim):
    """The first failed criterion of the planned and simulated motion, or None."""
    if not checked.ok:
        if checked.collisions:
            c = checked.collisions[0]
            return (f"planned contact at t={c.time:.3f} s in {c.instruction}: "
                    f"{c.bodies[0]} vs {c.bodies[1]}")
        return _line(checked.errors[0] if checked.errors else checked.summary_line())
    if not sim.ok:
        return _line(sim.first_problem() or sim.summary_line())
    return None


# -- the backends ----------------------------------------------------------------------


def _task(args):
    """A worker's job: one case (picklable, module level)."""
    workcell, program, values, payload_name = args
    return run_case(workcell=workcell, program=program, values=values,
                    payload_name=payload_name)


def ray_available():
    """True when ``import ray`` works."""
    import importlib.util
    return importlib.util.find_spec("ray") is not None


def _run_pool(jobs, workers):
    if workers <= 1:
        return [_task(j) for j in jobs]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    context = multiprocessing.get_context("spawn")
    chunk = _chunk_size(jobs, workers)
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)),
                             mp_context=context) as pool:
        return list(pool.map(_task, jobs, chunksize=chunk))


def _ray_init(address, workers):
    """Connects to ``address`` or starts a local Ray (no dashboard, 127.0.0.1);
    returns True when this call started it (and must shut it down)."""
    import os
    import ray
    if ray.is_initialized():
        return False
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    if address:
        ray.init(address=address, log_to_driver=False)
    else:
        # The workers import crobots_drake as this process does (a source
        # tree on PYTHONPATH is passed on).
        path = os.environ.get("PYTHONPATH")
        ray.init(num_cpus=workers, include_dashboard=False, dashboard_host="127.0.0.1",
                 _node_ip_address="127.0.0.1", log_to_driver=False,
                 runtime_env={"env_vars": {"PYTHONPATH": path}} if path else None)
    return True


def run_on_ray(function, jobs, *, workers=2, address=None):
    """``[function(j) for j in jobs]`` as Ray tasks (one CPU each), in order.

    Connects to ``address`` or starts a local Ray of ``workers`` CPUs (no
    dashboard, 127.0.0.1) that is shut down at the end. ``function`` must be
    importable by the workers (a module-level function).
    """
    import ray
    started = _ray_init(address, workers)
    try:
        task = ray.remote(num_cpus=1)(function)
        return ray.get([task.remote(j) for j in jobs])
    finally:
        if started:
            ray.shutdown()


def _chunk_task(jobs):
    """A worker's job: a run of consecutive cases (one or few payloads)."""
    return [_task(j) for j in jobs]


def _chunk_size(jobs, workers):
    # Cases of one payload are contiguous (the first parameter varies
    # slowest), so chunks keep each worker on few scenes and plans.
    return max(1, len(jobs) // (4 * workers))


def _run_ray(jobs, workers, address):
    n = _chunk_size(jobs, workers)
    chunks = [jobs[k:k + n] for k in range(0, len(jobs), n)]
    return [row for rows in run_on_ray(_chunk_task, chunks, workers=workers,
                                       address=address) for row in rows]


def choose_backend(backend=None, address=None):
    """The backend a sweep runs on: ``backend`` if given, else Ray when
    importable, else the pool.

    Raises
    ------
    ConfigError
        Ray asked for (by ``backend`` or ``address``) but not installed; an
        address with the pool; an unknown backend.
    """
    if backend is not None and backend not in BACKENDS:
        raise ConfigError(f"--backend {backend}: expected one of {', '.join(BACKENDS)}")
    if backend == "pool" and address:
        raise ConfigError("--address is a Ray cluster's: not with --backend pool")
    if backend == "ray" or address:
        if not ray_available():
            raise ConfigError("--backend ray / --address: ray is not installed "
                              "(pip install 'crobots_drake[ray]')")
        return "ray"
    if backend == "pool":
        return "pool"
    return "ray" if ray_available() else "pool"


@dataclasses.dataclass
class SweepResult:
    """The rows of a sweep and how they were computed."""
    rows: list            # of dict (run_case's rows, in grid order)
    parameters: list      # parameter names, in --over order
    backend: str
    workers: int
    wall_time: float      # s

    @property
    def exit_status(self):
        """0 when every case is safe, 1 when any is unsafe, else 2 (a case's
        input refused: an ``error`` row, and none unsafe)."""
        verdicts = {r["verdict"] for r in self.rows}
        if "unsafe" in verdicts:
            return 1
        return 2 if "error" in verdicts else 0


def run_sweep(*, workcell, program=None, over, workers=2, backend=None, address=None,
              payload_name=None):
    """Runs every case of ``over`` (:func:`parse_over`'s dict) on a backend.

    Parameters
    ----------
    workcell, program : path
        As :func:`run_case`.
    over : dict of str to list of float
    workers : int
        Processes of the pool / CPUs of a local Ray (>= 1).
    backend : {"ray", "pool"}, optional
        Default: Ray when importable, else the pool (:func:`choose_backend`).
    address : str, optional
        An existing Ray cluster (``auto``, ``ray://host:10001``).
    payload_name : str, optional
        ``--payload NAME``: ``payload`` is the mass of the cell's payload
        NAME (any robot), not the spec robot's payload.

    Returns
    -------
    SweepResult

    Raises
    ------
    BadInputError
        A cell that cannot be read, a payload sweep of a robot without
        ``spec:`` (and no ``payload_name``), an unknown ``payload_name`` or
        one without a payload sweep, a Ray backend that is not installed.
    """
    from crobots_drake.workcell.config import load_workcell
    if int(workers) < 1:
        raise ValueError(f"workers={workers!r} must be >= 1")
    backend = choose_backend(backend, address)
    workcell = Path(workcell).resolve()
    cell = load_workcell(workcell)   # bad input here, before any worker starts
    if payload_name is not None and "payload" not in over:
        raise ConfigError(f"--payload {payload_name}: names the payload whose mass "
                          "--over payload=... sweeps; there is no payload parameter")
    if "payload" in over:
        _with_payload(cell, 0.0, payload_name)
    if program is not None:
        program = Path(program).resolve()
        if not program.exists():
            from crobots_drake.errors import ProgramError
            raise ProgramError(f"{program}: no such program file")
        program = str(program)
    jobs = [(str(workcell), program, values, payload_name) for values in grid(over)]
    t = time.perf_counter()
    if backend == "ray":
        rows = _run_ray(jobs, int(workers), address)
    else:
        rows = _run_pool(jobs, int(workers))
    for k, row in enumerate(rows):
        row["case"] = k
    return SweepResult(rows=rows, parameters=list(over), backend=backend,
                       workers=int(workers), wall_time=time.perf_counter() - t)


__all__ = ["PARAMETERS", "RESULT_COLUMNS", "parse_parameter", "parse_over", "grid",
           "run_case", "run_sweep", "run_on_ray", "choose_backend", "ray_available", "SweepResult",
           "clear_worker_cache"]
