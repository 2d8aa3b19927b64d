"""Benchmark: our two controllers vs Drake's C++ InverseDynamicsController.

10 s of the demo cell's program (workcells/demo: its ~5.1 s cycle run twice,
or held at its end when it does not return to its start) at 1 kHz sampling
and controller rates, simulated with :func:`crobots_drake.control.simulate`
(the project's SIMULATOR_CONFIG unless ``--integrator``/``--accuracy`` say
otherwise; the 1 ms events bound every step).
The same diagram -- same state sampler, torque hold, saturation, loggers and
integrator settings -- is built three times: with
``implementation="leafsystem"`` (ComputedTorqueController, one Python
LeafSystem), with ``implementation="composite"`` (ComputedTorqueDiagram, C++
blocks) and with Drake's InverseDynamicsController. Runs are interleaved so
that machine load hits all alike. Prints the median wall time (the whole
``simulate`` call), the real-time factor, the CPU time, each ratio to Drake's
C++ controller and the extra CPU time per controller period (µs).

The floor of any Python LeafSystem in this loop is printed too: Drake's
C++ diagram run with and without one extra Python LeafSystem whose periodic
update at 1 kHz only copies the sampled state into its own state (no law;
``python_floor``), both by a bare Simulator with the same settings. That
one Python callback per period is what a Python controller cannot avoid.

Usage: python scripts/bench_controller.py [--repeats 5] [--duration 10]
       [--workcell workcells/demo] [--friction] [--scene-graph]
       [--integrator runge_kutta3 --accuracy 1e-4]
"""

import argparse
import copy
import statistics
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.trajectories import PiecewisePolynomial

from crobots_drake.pipeline import open_session, plan
from crobots_drake.control import (
    ControllerConfig,
    FrictionConfig,
    MakeControlledArm,
    metrics,
    simulate,
)
from crobots_drake.control.simulator import SIMULATOR_CONFIG


def demo_trajectory(cycle, duration, step=1e-2):
    """q_d(t) on [0, duration] (s) as a cubic Hermite PiecewisePolynomial
    through the cycle's samples every ``step`` s ((dof, N) knot columns),
    repeating the cycle when it ends where it starts, else holding its end."""
    period = cycle.duration
    ts = np.arange(0.0, duration + step / 2, step)
    q_end = cycle.sample([period])[0][0]
    periodic = np.allclose(q_end, cycle.q_start, atol=1e-9)
    local = np.mod(ts, period) if periodic else np.minimum(ts, period)
    qs, qds, _ = cycle.sample(local)  # (N, dof) rows
    if periodic:
        qds[(ts > 0) & (np.mod(ts, period) == 0)] = 0.0
    return PiecewisePolynomial.CubicHermite(ts, qs.T, qds.T), periodic


class _PythonNoOp(LeafSystem):
    """One Python periodic update per period that copies its input (the
    sampled [q; v]) into its discrete state: the cost of a Python callback
    per controller period, with no law in it."""

    def __init__(self, size, period):
        super().__init__()
        self._u = self.DeclareVectorInputPort("u", size)
        self.DeclareDiscreteState(size)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._update)

    def _update(self, context, discrete_state):
        discrete_state.set_value(self._u.Eval(context))


def python_floor(diagram, *, duration, period, simulator_config, repeats):
    """Median wall times (s) of ``diagram`` alone and with a _PythonNoOp fed
    by its exported ``state``, each run by a bare Simulator (interleaved)."""
    builder = DiagramBuilder()
    arm = builder.AddSystem(diagram)
    noop = builder.AddSystem(_PythonNoOp(arm.GetOutputPort("state").size(), period))
    builder.Connect(arm.GetOutputPort("state"), noop.get_input_port())
    with_noop = builder.Build()
    walls = {"alone": [], "noop": []}
    for _ in range(repeats):
        for label, system in (("alone", diagram), ("noop", with_noop)):
            simulator = Simulator(system)
            ApplySimulatorConfig(simulator_config, simulator)
            start = time.perf_counter()
            simulator.AdvanceTo(duration)
            walls[label].append(time.perf_counter() - start)
    return {label: statistics.median(w) for label, w in walls.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5,
                        help="runs of each controller (median reported)")
    parser.add_argument("--duration", type=float, default=10.0,
                        help="simulated time per run (s)")
    parser.add_argument("--workcell", default="workcells/demo")
    parser.add_argument("--scene-graph", action="store_true",
                        help="include a SceneGraph")
    parser.add_argument("--friction", action="store_true",
                        help="plant friction wet 0.5 N·m·s/rad, dry 1 N·m")
    parser.add_argument("--integrator", default=None,
                        help="SimulatorConfig.integration_scheme (default the project's)")
    parser.add_argument("--accuracy", type=float, default=None,
                        help="SimulatorConfig.accuracy (default the project's)")
    args = parser.parse_args()
    simulator_config = copy.copy(SIMULATOR_CONFIG)
    if args.integrator is not None:
        simulator_config.integration_scheme = args.integrator
    if args.accuracy is not None:
        simulator_config.accuracy = args.accuracy

    session = open_session(workcell=args.workcell)
    cycle = plan(session).cycle
    trajectory, periodic = demo_trajectory(cycle, args.duration)
    friction = (FrictionConfig(wet=[0.5], dry=[1.0]) if args.friction
                else FrictionConfig())
    period = 1e-3
    variants = (("leafsystem", "leafsystem", False),
                ("composite", "composite", False),
                ("drake_cpp", "leafsystem", True))
    diagrams = {
        label: MakeControlledArm(
            robot=session.scene.robot_model, config=ControllerConfig(
                sampling_period=period, controller_period=period,
                friction=friction, implementation=implementation),
            trajectory=trajectory, with_scene_graph=args.scene_graph,
            use_drake_inverse_dynamics_controller=drake)
        for label, implementation, drake in variants}
    walls = {label: [] for label in diagrams}
    cpus = {label: [] for label in diagrams}
    results = {}
    for _ in range(args.repeats):
        for label, diagram in diagrams.items():
            cpu, wall = time.process_time(), time.perf_counter()
            results[label] = simulate(diagram=diagram, duration=args.duration,
                                      simulator_config=simulator_config)
            walls[label].append(time.perf_counter() - wall)
            cpus[label].append(time.process_time() - cpu)
    med = {label: statistics.median(w) for label, w in walls.items()}
    med_cpu = {label: statistics.median(w) for label, w in cpus.items()}
    periods = round(args.duration / period)
    how = "twice" if periodic else "then held"
    print(f"{args.workcell}: cycle {cycle.duration:.3f} s ({how}), "
          f"{args.duration:g} s at 1 kHz, scene_graph={args.scene_graph}, "
          f"friction={args.friction}, median of {args.repeats}; integrator "
          f"{simulator_config.integration_scheme}, accuracy {simulator_config.accuracy:g}")
    ref = "drake_cpp"
    for label in diagrams:
        r = results[label]
        m = metrics(r)
        extra = (med_cpu[label] - med_cpu[ref]) / periods * 1e6
        print(f"  {label:10s} wall {med[label]:.3f} s  "
              f"real-time x{args.duration / med[label]:.1f}  "
              f"cpu {med_cpu[label]:.3f} s "
              f"(x{args.duration / med_cpu[label]:.1f}, "
              f"{med_cpu[label] / periods * 1e6:.0f} µs/period, "
              f"{extra:+.0f} vs C++)  "
              f"ratio to C++: wall {med[label] / med[ref]:.2f}, "
              f"cpu {med_cpu[label] / med_cpu[ref]:.2f}")
        print(f"  {'':10s} max |e| {np.max(m.max_error):.2e} rad  "
              f"saturated {np.max(r.saturated_time):.3f} s  "
              f"(runs: {', '.join(f'{w:.3f}' for w in walls[label])})")
    # A second C++ diagram: the first is owned by its results' contexts.
    cpp = MakeControlledArm(
        robot=session.scene.robot_model, config=ControllerConfig(
            sampling_period=period, controller_period=period, friction=friction),
        trajectory=trajectory, with_scene_graph=args.scene_graph,
        use_drake_inverse_dynamics_controller=True)
    floor = python_floor(cpp, duration=args.duration, period=period,
                         simulator_config=simulator_config, repeats=args.repeats)
    print(f"  python_floor: the C++ loop {floor['alone']:.3f} s, with one no-op Python "
          f"periodic update per period {floor['noop']:.3f} s: "
          f"{(floor['noop'] - floor['alone']) / periods * 1e6:+.1f} µs/period, "
          f"ratio {floor['noop'] / floor['alone']:.2f} (what any Python controller adds "
          f"before its law)")
    for label in ("leafsystem", "composite"):
        diff = np.max(np.abs(results[label].q - results[ref].q))
        print(f"  max |q_{label} - q_drake_cpp| = {diff:.2e} rad")
    diff = np.max(np.abs(results["leafsystem"].q - results["composite"].q))
    print(f"  max |q_leafsystem - q_composite| = {diff:.2e} rad")


if __name__ == "__main__":
    main()
