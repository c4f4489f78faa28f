"""A robot's 1 kHz force-control loop around the compiled law, against a hardware-shaped interface.

The controller side is what runs on a real robot's real-time computer: every millisecond it reads the joint
state and the force/torque sensor, measures the time since its last tick, calls the compiled law and sends
the torque (:func:`control_loop`). The law is :class:`defic_arm.native.realtime.CompiledLaw`: its inputs are
``q``, ``v``, the measured wrench and the measured period; its torque limit was fixed when it was built; it
subtracts the tool's weight from the raw reading itself; it keeps its state in its own integrators, never in
Pinocchio's ``Data``.

The robot here is the package's simulator, in another process, stepped at 1 kHz of wall-clock time
(:func:`plant_server`): each millisecond it sends the state and the sensor's raw reading as one UDP datagram on
the loopback interface, applies the last torque it received in time, and advances one control period. The
interface on the controller side (:class:`UdpRobot`: ``read_state``, ``read_wrench``, ``send_torque``) is the
shape of a real robot's driver; swap it for yours.

Run it (the shipped Panda pressing 10 N on a wall, a 0.5 kg tool on its sensor)::

    .venv/bin/python examples/hardware_loop.py --duration 5

It reports the law's compute latency per tick (median, 99th percentile, maximum), the loop's periods and the
force reached.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import socket
import statistics
import time
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

#: The tool on the sensor: its weight loads the raw reading, and the law subtracts its estimate.
TOOL_MASS = 0.5  # [kg]
TOOL_COM = (0.0, 0.0, 0.04)  # [m] in the sensor frame


class RobotInterface(Protocol):
    """What a robot's driver gives a 1 kHz controller."""

    def read_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Block until the robot's next sample; the joint positions (nq,) and velocities (nv,)."""
        ...

    def read_wrench(self) -> np.ndarray:
        """The force/torque sensor's raw reading (6,) of that sample, world-aligned, about the contact frame."""
        ...

    def send_torque(self, tau: np.ndarray) -> None:
        """Command the joint torques (nv,) [N m]."""
        ...


def _scenario_overrides(duration: float) -> list[str]:
    return [
        f"simulation.duration={duration}",
        f"sensor.tool_mass={TOOL_MASS}",
        f"sensor.tool_com=[{TOOL_COM[0]}, {TOOL_COM[1]}, {TOOL_COM[2]}]",
        "sensor.compensate_tool=false",  # the raw reading goes out: the controller compensates
    ]


def _experiment(scenario: str, duration: float) -> Any:
    from defic_arm.experiment import build
    from defic_arm.scenario import load_scenario

    return build(load_scenario(scenario, _scenario_overrides(duration)))


# ------------------------------------------------------------------------------------------- the robot side


def plant_server(scenario: str, duration: float, port_out: Any, ready: Any, report: Any) -> None:
    """The simulated robot at 1 kHz of wall-clock time (run in its own process)."""
    from defic_arm.native.realtime import CompiledPlant

    ex = _experiment(scenario, duration)
    plant = CompiledPlant(ex)
    nv = ex.plant.nv
    dt = plant.dt
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    port_out.send(sock.getsockname()[1])
    controller = port_out.recv()  # the controller's address
    ready.set()
    tau = np.zeros(nv)
    late = 0
    forces = []
    n = round(duration / dt)
    start = time.perf_counter() + 0.05
    for k in range(n):
        tick = start + k * dt
        while time.perf_counter() < tick:  # the hardware's clock
            pass
        obs = plant.observe()
        packet = np.concatenate(([k, tick], obs["q"], obs["v"], obs["f_meas"]))
        sock.sendto(packet.tobytes(), controller)
        forces.append(float(obs["f_ext"][:3] @ obs["normal"]) if np.all(np.isfinite(obs["normal"])) else 0.0)
        deadline = tick + 0.8 * dt  # the torque of this tick must come back within 0.8 ms
        got = False
        while not got:
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                break
            sock.settimeout(remaining)
            try:
                data = sock.recv(65536)
            except TimeoutError:
                break
            values = np.frombuffer(data, dtype=float)
            if int(values[0]) == k:
                tau = values[1 : 1 + nv].copy()
                got = True
        late += not got  # the robot holds the last torque it received
        plant.advance(tau)
    sock.sendto(np.array([-1.0]).tobytes(), controller)  # end of the run
    report.send({"ticks": n, "late": late, "forces": forces})


# ------------------------------------------------------------------------------------------- the controller side


class UdpRobot:
    """The robot's driver, over UDP datagrams on the loopback interface (:class:`RobotInterface`)."""

    def __init__(self, server: tuple[str, int], nq: int, nv: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.server = server
        self.nq, self.nv = nq, nv
        self.tick = -1
        self._wrench = np.zeros(6)
        self._out = np.zeros(1 + nv)
        self.finished = False

    def read_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Block until the next state datagram."""
        self.sock.settimeout(1.0)
        values = np.frombuffer(self.sock.recv(65536), dtype=float)
        if values[0] < 0:
            self.finished = True
            return np.zeros(self.nq), np.zeros(self.nv)
        self.tick = int(values[0])
        q = values[2 : 2 + self.nq]
        v = values[2 + self.nq : 2 + self.nq + self.nv]
        self._wrench = values[2 + self.nq + self.nv : 8 + self.nq + self.nv]
        return q, v

    def read_wrench(self) -> np.ndarray:
        """The raw sensor reading of the last state datagram."""
        return self._wrench

    def send_torque(self, tau: np.ndarray) -> None:
        """Send the torque, tagged with the tick it answers."""
        self._out[0] = self.tick
        self._out[1:] = tau
        self.sock.sendto(self._out.tobytes(), self.server)


@dataclass(frozen=True)
class LoopReport:
    """What one run of the loop measured.

    Attributes:
        ticks: Ticks the controller ran.
        latency_us: The law's compute time per tick [us]: median, 99th percentile, maximum.
        period_ms: The measured periods [ms]: median, minimum, maximum (the jitter the law integrated over).
        late: Ticks whose torque did not reach the robot within 0.8 ms (it held the last one).
        final_force: The normal contact force over the last 10 % of the run [N].
        law_time: The law's clock at the end, the sum of the periods it was given [s].
    """

    ticks: int
    latency_us: tuple[float, float, float]
    period_ms: tuple[float, float, float]
    late: int
    final_force: float
    law_time: float

    def text(self) -> str:
        """A readable report."""
        m, p99, mx = self.latency_us
        return (
            f"{self.ticks} ticks at 1 kHz; the law's compute latency per tick: median {m:.1f} us, 99th percentile "
            f"{p99:.1f} us, max {mx:.1f} us; periods median {self.period_ms[0]:.3f} ms (min {self.period_ms[1]:.3f},"
            f" max {self.period_ms[2]:.3f}); torque late at {self.late} ticks; normal force at the end "
            f"{self.final_force:.2f} N; the law's clock {self.law_time:.3f} s"
        )


def control_loop(robot: RobotInterface, law: Any, dt: float) -> tuple[list[int], list[float]]:
    """The 1 kHz loop: read the state and the wrench, measure the period, compute, send. Until the robot stops.

    Returns the law's compute time per tick [ns] and the measured periods [s].
    """
    latencies: list[int] = []
    periods: list[float] = []
    last = None
    while True:
        q, v = robot.read_state()
        if getattr(robot, "finished", False):
            return latencies, periods
        wrench = robot.read_wrench()
        now = time.perf_counter()
        period = dt if last is None else now - last  # the first tick: the nominal period
        last = now
        t0 = time.perf_counter_ns()
        tau = law(q, v, wrench, period)
        latencies.append(time.perf_counter_ns() - t0)
        periods.append(period)
        robot.send_torque(tau)


def run(scenario: str = "panda_wall", duration: float = 3.0) -> LoopReport:
    """Start the simulated robot in another process, run the controller here, and report."""
    from defic_arm.native.realtime import CompiledLaw

    ex = _experiment(scenario, duration)
    law = CompiledLaw.from_experiment(ex, tool_mass=TOOL_MASS, tool_com=np.array(TOOL_COM))
    ctx = mp.get_context("spawn")
    port_parent, port_child = ctx.Pipe()
    report_parent, report_child = ctx.Pipe()
    ready = ctx.Event()
    server = ctx.Process(target=plant_server, args=(scenario, duration, port_child, ready, report_child), daemon=True)
    server.start()
    try:
        if not port_parent.poll(120.0):
            raise RuntimeError(f"the simulated robot did not start (exit code {server.exitcode})")
        port = port_parent.recv()
        robot = UdpRobot(("127.0.0.1", port), ex.plant.nq, ex.plant.nv)
        port_parent.send(robot.sock.getsockname())
        ready.wait(60.0)
        latencies, periods = control_loop(robot, law, ex.simulator.control_dt)
        if not report_parent.poll(30.0):
            raise RuntimeError("the simulated robot did not report")
        result = report_parent.recv()
    finally:
        server.join(10.0)
        if server.is_alive():
            server.terminate()
    lat = np.array(latencies) / 1e3
    per = np.array(periods[1:]) * 1e3
    forces = np.array(result["forces"])
    tail = forces[int(0.9 * len(forces)) :]
    return LoopReport(
        ticks=len(latencies),
        latency_us=(float(np.median(lat)), float(np.percentile(lat, 99)), float(lat.max())),
        period_ms=(float(statistics.median(per)), float(per.min()), float(per.max())),
        late=int(result["late"]),
        final_force=float(tail.mean()),
        law_time=law.time,
    )


def main(argv: list[str] | None = None) -> int:
    """The command line: ``--scenario NAME --duration S``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="panda_wall")
    parser.add_argument("--duration", type=float, default=3.0)
    args = parser.parse_args(argv)
    print(run(args.scenario, args.duration).text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
